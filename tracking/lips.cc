#include "tracking/lips.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "calib/triangulate.h"
#include "util/error.h"

namespace artiface::tracking {
namespace {

// The bounding box of connected component `l` (cv::connectedComponentsWithStats' stats).
cv::Rect ComponentBox(const cv::Mat& stats, int l) {
  return cv::Rect(stats.at<int>(l, cv::CC_STAT_LEFT), stats.at<int>(l, cv::CC_STAT_TOP),
                  stats.at<int>(l, cv::CC_STAT_WIDTH), stats.at<int>(l, cv::CC_STAT_HEIGHT));
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// --- The chroma key --------------------------------------------------------------------

struct Key {
  double r0 = 0, g0 = 0, radius2 = 0, min_sum = 0;
  double wb = 0, wg = 0, wr = 0;  // unit chroma direction of the key colour (BGR)
  // Per level v: wb v, wg v, wr v (the products the level along the chroma direction sums).
  std::array<double, 256> wb_v{}, wg_v{}, wr_v{};
  // Per brightness s = B+G+R: r0 s, g0 s and radius2 s^2 (IsKey without dividing).
  std::array<double, 766> r0_s{}, g0_s{}, radius2_s2{};
};

Key MakeKey(const LipOptions& o) {
  const double b = o.key_bgr[0], g = o.key_bgr[1], r = o.key_bgr[2];
  const double sum = b + g + r;
  if (!(b >= 0 && g >= 0 && r >= 0 && sum > 30)) {
    throw InputError("lip key colour: key_bgr must be three non-negative levels, not black");
  }
  const double mean = sum / 3;
  const double cb = b - mean, cg = g - mean, cr = r - mean;
  const double norm = std::sqrt(cb * cb + cg * cg + cr * cr);
  if (norm < 0.08 * sum) {
    throw InputError("lip key colour: key_bgr is nearly grey (no chroma to key on)");
  }
  if (!(o.key_chroma_radius > 0 && o.key_chroma_radius < 0.5)) {
    throw InputError("lip key: key_chroma_radius must be in (0, 0.5)");
  }
  Key k;
  k.r0 = r / sum;
  k.g0 = g / sum;
  k.radius2 = o.key_chroma_radius * o.key_chroma_radius;
  k.min_sum = o.key_min_brightness * sum;
  k.wb = cb / norm;
  k.wg = cg / norm;
  k.wr = cr / norm;
  for (int v = 0; v < 256; ++v) {
    k.wb_v[static_cast<size_t>(v)] = k.wb * v;
    k.wg_v[static_cast<size_t>(v)] = k.wg * v;
    k.wr_v[static_cast<size_t>(v)] = k.wr * v;
  }
  for (int v = 0; v < 766; ++v) {
    k.r0_s[static_cast<size_t>(v)] = k.r0 * v;
    k.g0_s[static_cast<size_t>(v)] = k.g0 * v;
    k.radius2_s2[static_cast<size_t>(v)] = k.radius2 * v * v;
  }
  return k;
}

// The key test as computed (chromaticity by division, in double).
inline bool IsKeyExact(const Key& k, const uchar* p) {
  const double s = p[0] + p[1] + p[2];
  if (s < k.min_sum) return false;
  const double dr = p[2] / s - k.r0, dg = p[1] / s - k.g0;
  return dr * dr + dg * dg < k.radius2;
}

// The same decision, mostly without dividing: q = s^2 (dr^2 + dg^2 - radius2), with the
// chromaticity differences scaled by s, is off by less than 1e-8 from its exact value (its
// terms are below 765^2), and the exact test's own rounding moves dr^2 + dg^2 by less than
// 1e-14, i.e. q by less than 1e-8. Where |q| < 1e-6 the exact test decides.
inline bool IsKey(const Key& k, const uchar* p) {
  const int si = p[0] + p[1] + p[2];
  const double s = si;
  if (s < k.min_sum) return false;
  const double a = p[2] - k.r0_s[static_cast<size_t>(si)];
  const double b = p[1] - k.g0_s[static_cast<size_t>(si)];
  const double q = a * a + b * b - k.radius2_s2[static_cast<size_t>(si)];
  if (q < -1e-6) return true;
  if (q > 1e-6) return false;
  return IsKeyExact(k, p);
}

// The level along the key's chroma direction: wb B + wg G + wr R.
inline float ChromaLevel(const Key& k, const uchar* p) {
  return static_cast<float>(k.wb_v[p[0]] + k.wg_v[p[1]] + k.wr_v[p[2]]);
}

// --- Rays and the head frame ----------------------------------------------------------

struct Ray {
  Eigen::Vector3d o, d;  // head frame
};

Ray RayOf(const calib::ViewCamera& cam, const calib::Rigid3& head_from_world,
          const Eigen::Vector2d& px) {
  const Eigen::Vector2d n = calib::NormalisedFromPixel(cam, px);
  const Eigen::Matrix3d r = cam.cam_from_world.leftCols<3>();
  const Eigen::Vector3d d_world = r.transpose() * Eigen::Vector3d(n.x(), n.y(), 1);
  return {head_from_world * cam.Centre(), (head_from_world.rotation * d_world).normalized()};
}

// The point of `ray` whose head coordinate `axis` equals `value`.
std::optional<Eigen::Vector3d> OnPlane(const Ray& ray, int axis, double value) {
  if (std::abs(ray.d(axis)) < 1e-9) return std::nullopt;
  const double t = (value - ray.o(axis)) / ray.d(axis);
  if (t <= 0) return std::nullopt;
  return ray.o + t * ray.d;
}

std::optional<Eigen::Vector2d> ProjectHead(const calib::ViewCamera& cam,
                                           const calib::Rigid3& world_from_head,
                                           const Eigen::Vector3d& p_head) {
  return cam.Project(world_from_head * p_head);
}

// --- Small fits ------------------------------------------------------------------------

// Least-squares polynomial y = c0 + c1 x + ... of `degree` (x centred at x0).
std::optional<Eigen::VectorXd> FitPoly(const std::vector<double>& x, const std::vector<double>& y,
                                       int degree, double x0) {
  const int n = static_cast<int>(x.size());
  if (n < degree + 2) return std::nullopt;
  Eigen::MatrixXd a(n, degree + 1);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) {
    double p = 1;
    for (int k = 0; k <= degree; ++k, p *= x[i] - x0) a(i, k) = p;
    b(i) = y[i];
  }
  return Eigen::VectorXd(a.colPivHouseholderQr().solve(b));
}

double EvalPoly(const Eigen::VectorXd& c, double x, double x0) {
  double v = 0, p = 1;
  for (int k = 0; k < c.size(); ++k, p *= x - x0) v += c(k) * p;
  return v;
}

// --- One view: key, region, contour ---------------------------------------------------

// Grey-level dilation (kDilate) or erosion of an 8-bit image by the 5 px disc,
// cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}): rows -1..1 of the element are 5 px
// wide, rows -2 and 2 the centre pixel only. Pixels outside the image are neutral (0 for a
// dilation, 255 for an erosion), as cv::dilate and cv::erode take them by default. As a
// maximum (minimum) over a 5x3 box and a 1x5 column; `src` may be `dst`.
template <bool kDilate>
void MorphDisc5(const cv::Mat& src, cv::Mat& dst) {
  const int w = src.cols, h = src.rows;
  const uchar neutral = kDilate ? 0 : 255;
  auto op = [](uchar a, uchar b) { return kDilate ? std::max(a, b) : std::min(a, b); };
  // The image with a 2 px neutral frame, and each row's 5 px horizontal extreme (rows -1..h).
  const int pw = w + 4;
  std::vector<uchar> pad(static_cast<size_t>(pw) * static_cast<size_t>(h + 4), neutral);
  for (int j = 0; j < h; ++j)
    std::copy_n(src.ptr<uchar>(j), w, &pad[static_cast<size_t>(j + 2) * pw + 2]);
  std::vector<uchar> hor(static_cast<size_t>(w) * static_cast<size_t>(h + 2));
  for (int j = 0; j < h + 2; ++j) {
    const uchar* p = &pad[static_cast<size_t>(j + 1) * pw];
    uchar* o = &hor[static_cast<size_t>(j) * w];
    for (int i = 0; i < w; ++i) o[i] = op(op(op(p[i], p[i + 1]), op(p[i + 2], p[i + 3])), p[i + 4]);
  }
  dst.create(h, w, CV_8U);
  for (int j = 0; j < h; ++j) {
    const uchar* a = &hor[static_cast<size_t>(j) * w];  // row j - 1
    const uchar* b = a + w;
    const uchar* c = b + w;                                      // row j + 1
    const uchar* t = &pad[static_cast<size_t>(j) * pw + 2];      // row j - 2
    const uchar* d = &pad[static_cast<size_t>(j + 4) * pw + 2];  // row j + 2
    uchar* o = dst.ptr<uchar>(j);
    for (int i = 0; i < w; ++i) o[i] = op(op(op(a[i], b[i]), op(c[i], t[i])), d[i]);
  }
}

// cv::morphologyEx(src, dst, cv::MORPH_CLOSE, the 5 px disc) with its default border.
void CloseDisc5(const cv::Mat& src, cv::Mat& dst) {
  cv::Mat dilated;
  MorphDisc5<true>(src, dilated);
  MorphDisc5<false>(dilated, dst);
}

struct ViewWork {
  cv::Rect region, roi;
  cv::Mat f;                 // CV_32F, the level along the key's chroma direction, over the roi
  cv::Mat lips;              // CV_8U, 255 on the lip region (lips and opening), over the roi
  cv::Mat dark;              // CV_8U, 255 on opening pixels of the lip region
  cv::Mat lip_map;           // CV_32F, the lips' local level (RefineContour), near the contour
  cv::Point lip_map_origin;  // lip_map's (0, 0) in roi coordinates
  std::vector<cv::Point> pixel_contour;  // roi coordinates
  std::vector<Eigen::Vector2d> outer;    // sub-pixel, image coordinates
  double lip_level = 0, mouth_level = 0;
  bool mouth_measured = false;
  int dark_px = 0;
};

double BilinearF(const cv::Mat& f, double x, double y) {
  x = std::clamp(x, 0.0, f.cols - 1.001);
  y = std::clamp(y, 0.0, f.rows - 1.001);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double ax = x - x0, ay = y - y0;
  const float* r0 = f.ptr<float>(y0);
  const float* r1 = f.ptr<float>(y0 + 1);
  return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) +
         ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]);
}

// Coarse scan of a whole region: the bounding box of the largest key blob.
LipStatus CoarseScan(const cv::Mat& bgr, const Key& key, const LipOptions& o,
                     const cv::Rect& region, cv::Rect* box, int* key_area, std::string* why) {
  const int step = std::max(1, o.coarse_step_px);
  const int rows = region.height / step, cols = region.width / step;
  cv::Mat m(rows, cols, CV_8U);
  int count = 0;
  for (int j = 0; j < rows; ++j) {
    const uchar* src = bgr.ptr<uchar>(region.y + j * step);
    uchar* dst = m.ptr<uchar>(j);
    for (int i = 0; i < cols; ++i) {
      dst[i] = IsKey(key, src + 3 * (region.x + i * step)) ? 255 : 0;
      count += dst[i] != 0;
    }
  }
  *key_area = count * step * step;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(m, labels, stats, centroids, 8, CV_32S);
  int best = -1;
  for (int l = 1; l < n; ++l)
    if (best < 0 || stats.at<int>(l, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA))
      best = l;
  const double region_area = static_cast<double>(region.area());
  if (*key_area > o.max_area_fraction * region_area ||
      (best > 0 &&
       stats.at<int>(best, cv::CC_STAT_WIDTH) * step > o.max_width_fraction * region.width)) {
    *why = "the key takes " + std::to_string(*key_area) + " px (" +
           std::to_string(static_cast<int>(100 * *key_area / region_area)) +
           " % of the view): far more than lips";
    return LipStatus::kMaskCoversFace;
  }
  if (best < 0 || stats.at<int>(best, cv::CC_STAT_AREA) * step * step < o.min_area_px) {
    *why = "the key finds " + std::to_string(*key_area) + " px: no lips";
    return LipStatus::kMaskEmpty;
  }
  // With the other lip when the opening parts them: blobs of similar size above or below.
  auto box_of = [&](int l) { return ComponentBox(stats, l); };
  const cv::Rect main_box = box_of(best);
  const int reach = std::max(main_box.height, main_box.width / 2);
  const cv::Rect near(main_box.x, main_box.y - reach, main_box.width, main_box.height + 2 * reach);
  cv::Rect u = main_box;
  for (int l = 1; l < n; ++l)
    if (l != best &&
        stats.at<int>(l, cv::CC_STAT_AREA) >= 0.15 * stats.at<int>(best, cv::CC_STAT_AREA) &&
        (box_of(l) & near).area() > 0)
      u |= box_of(l);
  *box = cv::Rect(region.x + u.x * step, region.y + u.y * step, u.width * step, u.height * step);
  return LipStatus::kOk;
}

// The lip region in `w.roi`: key pixels and the dark opening they enclose; its contour.
// Sets `touches` if the region reaches the roi's border.
LipStatus SegmentRoi(const cv::Mat& bgr, const Key& key, const LipOptions& o,
                     const LipViewResult* previous, ViewWork& w, bool* touches, int* key_area,
                     std::string* why) {
  const cv::Rect& roi = w.roi;
  cv::Mat keym(roi.size(), CV_8U);
  w.f.create(roi.size(), CV_32F);
  cv::Mat sum(roi.size(), CV_32F);
  // The key pixels' levels and brightnesses are collected for their medians.
  std::vector<float> fv, sv;
  fv.reserve(static_cast<size_t>(roi.area()));
  sv.reserve(static_cast<size_t>(roi.area()));
  int kx0 = roi.width, kx1 = -1, ky0 = roi.height, ky1 = -1;  // the key pixels' box
  for (int j = 0; j < roi.height; ++j) {
    const uchar* src = bgr.ptr<uchar>(roi.y + j) + 3 * roi.x;
    uchar* km = keym.ptr<uchar>(j);
    float* fr = w.f.ptr<float>(j);
    float* sr = sum.ptr<float>(j);
    for (int i = 0; i < roi.width; ++i, src += 3) {
      fr[i] = ChromaLevel(key, src);
      sr[i] = static_cast<float>(src[0] + src[1] + src[2]);
      if (IsKey(key, src)) {
        km[i] = 255;
        fv.push_back(fr[i]);
        sv.push_back(sr[i]);
        kx0 = std::min(kx0, i);
        kx1 = std::max(kx1, i);
        ky0 = std::min(ky0, j);
        ky1 = j;
      } else {
        km[i] = 0;
      }
    }
  }
  const int count = static_cast<int>(fv.size());
  *key_area = count;
  if (count < o.min_area_px) {
    *why = "the key finds " + std::to_string(count) + " px near the lips: no lips";
    return LipStatus::kMaskEmpty;
  }
  // Lip level and brightness: medians over key pixels.
  auto median = [](std::vector<float>& v) {
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return static_cast<double>(v[v.size() / 2]);
  };
  w.lip_level = median(fv);
  const double lip_sum = median(sv);
  if (w.lip_level <= 0) {
    *why = "the key pixels have no chroma along the key colour";
    return LipStatus::kFitFailed;
  }
  // The lips: key pixels above half the lip level, closed by a 5 px disc; the largest such
  // region and those of similar size beside it (the two lips, when the opening parts them);
  // with the dark pixels within their convex hull (the opening), closed again (across the
  // opening's thin tips at the commissures) and filled.
  // (All 0 outside the key pixels' box, the closing beyond 2 px of it: computed within it
  // alone, grown by 4 px for the closing, as for the closing of the lips and opening below.)
  const float half = static_cast<float>(0.5 * w.lip_level);
  const cv::Rect kbox(kx0, ky0, kx1 - kx0 + 1, ky1 - ky0 + 1);
  cv::Mat lipm = cv::Mat::zeros(roi.size(), CV_8U);
  for (int j = kbox.y; j < kbox.br().y; ++j) {
    const uchar* km = keym.ptr<uchar>(j);
    const float* fr = w.f.ptr<float>(j);
    uchar* lr = lipm.ptr<uchar>(j);
    for (int i = kbox.x; i < kbox.br().x; ++i) lr[i] = km[i] && fr[i] > half ? 255 : 0;
  }
  cv::Mat closed = cv::Mat::zeros(roi.size(), CV_8U);
  if (!kbox.empty()) {
    const cv::Rect grown = cv::Rect(kbox.x - 4, kbox.y - 4, kbox.width + 8, kbox.height + 8) &
                           cv::Rect(0, 0, roi.width, roi.height);
    cv::Mat closed_box;
    CloseDisc5(lipm(grown), closed_box);
    closed_box.copyTo(closed(grown));
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(closed, labels, stats, centroids, 8, CV_32S);
  int best = -1;
  for (int l = 1; l < n; ++l)
    if (best < 0 || stats.at<int>(l, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA))
      best = l;
  if (best < 0 || stats.at<int>(best, cv::CC_STAT_AREA) < o.min_area_px) {
    *why = "no lip region of at least " + std::to_string(o.min_area_px) + " px";
    return LipStatus::kMaskEmpty;
  }
  auto box_of = [&](int l) { return ComponentBox(stats, l); };
  const cv::Rect main_box = box_of(best);
  const int reach = std::max(main_box.height, main_box.width / 2);
  const cv::Rect near(main_box.x, main_box.y - reach, main_box.width, main_box.height + 2 * reach);
  std::vector<uchar> selected(static_cast<size_t>(n), 0);
  for (int l = 1; l < n; ++l)
    selected[static_cast<size_t>(l)] =
        l == best ||
        (stats.at<int>(l, cv::CC_STAT_AREA) >= 0.15 * stats.at<int>(best, cv::CC_STAT_AREA) &&
         (box_of(l) & near).area() > 0);
  // The selected regions lie within the union of their boxes, and so do their convex hull,
  // the opening found within it, and both together: outside it all three masks are 0.
  cv::Rect sbox;
  for (int l = 1; l < n; ++l)
    if (selected[static_cast<size_t>(l)]) sbox |= box_of(l);
  cv::Mat sel = cv::Mat::zeros(roi.size(), CV_8U);
  std::vector<cv::Point> sel_pts;
  for (int j = sbox.y; j < sbox.br().y; ++j) {
    const int* lr = labels.ptr<int>(j);
    uchar* sr = sel.ptr<uchar>(j);
    for (int i = sbox.x; i < sbox.br().x; ++i) {
      sr[i] = selected[static_cast<size_t>(lr[i])] ? 255 : 0;
      if (sr[i] && (i == 0 || !selected[static_cast<size_t>(lr[i - 1])] || i + 1 == roi.width ||
                    !selected[static_cast<size_t>(lr[i + 1])]))
        sel_pts.emplace_back(i, j);
    }
  }
  std::vector<cv::Point> hull;
  cv::convexHull(sel_pts, hull);
  cv::Mat hull_mask = cv::Mat::zeros(roi.size(), CV_8U);
  cv::fillConvexPoly(hull_mask, hull, cv::Scalar(255));
  const float dark_max = static_cast<float>(o.dark_fraction * lip_sum);
  w.dark = cv::Mat::zeros(roi.size(), CV_8U);
  cv::Mat u = cv::Mat::zeros(roi.size(), CV_8U);
  for (int j = sbox.y; j < sbox.br().y; ++j) {
    const uchar* lr = lipm.ptr<uchar>(j);
    const uchar* hr = hull_mask.ptr<uchar>(j);
    const uchar* sr = sel.ptr<uchar>(j);
    const float* br = sum.ptr<float>(j);
    uchar* dr = w.dark.ptr<uchar>(j);
    uchar* ur = u.ptr<uchar>(j);
    for (int i = sbox.x; i < sbox.br().x; ++i) {
      dr[i] = hr[i] && !lr[i] && br[i] < dark_max ? 255 : 0;
      ur[i] = sr[i] || dr[i] ? 255 : 0;
    }
  }
  // Closed: 0 beyond 2 px of the box (the dilation's reach), and within it computed from the
  // box grown by 4 px alone: what lies further is 0 before and after the dilation, and the
  // erosion near the grown box's edge keeps those 0 pixels 0.
  {
    const cv::Rect grown = cv::Rect(sbox.x - 4, sbox.y - 4, sbox.width + 8, sbox.height + 8) &
                           cv::Rect(0, 0, roi.width, roi.height);
    cv::Mat closed_u;
    CloseDisc5(u(grown), closed_u);
    closed_u.copyTo(u(grown));
  }
  {
    std::vector<std::vector<cv::Point>> outer;
    cv::findContours(u, outer, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    size_t big = 0;
    for (size_t c = 1; c < outer.size(); ++c)
      if (cv::contourArea(outer[c]) > cv::contourArea(outer[big])) big = c;
    w.lips = cv::Mat::zeros(roi.size(), CV_8U);
    if (!outer.empty())
      cv::drawContours(w.lips, outer, static_cast<int>(big), cv::Scalar(255), cv::FILLED);
  }
  w.dark &= w.lips;
  const cv::Rect ub = cv::boundingRect(w.lips);
  *touches = ub.x <= 0 || ub.y <= 0 || ub.br().x >= roi.width || ub.br().y >= roi.height;
  const int u_area = cv::countNonZero(w.lips);
  if (u_area > o.max_area_fraction * w.region.area() ||
      ub.width > o.max_width_fraction * w.region.width) {
    *why = "the lip region takes " + std::to_string(u_area) + " px, " + std::to_string(ub.width) +
           " px wide: far more than lips";
    return LipStatus::kMaskCoversFace;
  }
  // The opening's level: median over dark pixels whose 4 neighbours are dark too.
  std::vector<float> mv;
  w.dark_px = 0;  // (the opening lies within the selected regions' box)
  for (int j = std::max(1, sbox.y); j + 1 < roi.height && j < sbox.br().y; ++j) {
    const uchar* d0 = w.dark.ptr<uchar>(j - 1);
    const uchar* d1 = w.dark.ptr<uchar>(j);
    const uchar* d2 = w.dark.ptr<uchar>(j + 1);
    for (int i = std::max(1, sbox.x); i + 1 < roi.width && i < sbox.br().x; ++i) {
      if (!d1[i]) continue;
      ++w.dark_px;
      if (d0[i] && d2[i] && d1[i - 1] && d1[i + 1]) mv.push_back(w.f.at<float>(j, i));
    }
  }
  if (mv.size() >= 12) {
    w.mouth_level = median(mv);
    w.mouth_measured = true;
  } else if (previous != nullptr && previous->status == LipStatus::kOk && previous->lip_level > 0) {
    w.mouth_level = previous->mouth_level / previous->lip_level * w.lip_level;
  } else {
    w.mouth_level = o.mouth_level_fraction * w.lip_level;
  }
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(w.lips, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  size_t longest = 0;
  for (size_t c = 1; c < contours.size(); ++c)
    if (contours[c].size() > contours[longest].size()) longest = c;
  if (contours.empty() || contours[longest].size() < 12) {
    *why = "the lip region has no usable contour";
    return LipStatus::kFitFailed;
  }
  w.pixel_contour = std::move(contours[longest]);
  return LipStatus::kOk;
}

// Sub-pixel outer contour: along each contour pixel's outward normal, the crossing of the
// level halfway between the local inside and outside levels (a blurred step's crossing at
// its midpoint does not depend on the blur or the contrast).
void RefineContour(ViewWork& w) {
  const auto& c = w.pixel_contour;
  const int n = static_cast<int>(c.size());
  w.outer.clear();
  w.outer.reserve(c.size());
  const double min_contrast = 0.25 * (w.lip_level - w.mouth_level);
  // The lips' own level near each point: the level of the lips' core pixels (well inside,
  // unblurred), averaged with a Gaussian weight of 4 px (normalised convolution). The paint's
  // shading varies across the lips (a lamp at one side), and a global level would put the
  // halfway crossing inside the lips where they are darker. Near a thin corner the nearest
  // core pixels, further in, give the level.
  // Only the level near the contour is read (at the inward probe, within 2 px of a contour
  // pixel), so it is computed over the contour's box with a 3 px margin, its rows only, and
  // its columns from a multiple of 32 to the roi's right edge: each filtered pixel is then
  // computed from the same inputs as over the whole roi, by the same code path (the filter's
  // vector loops run from the row's start in steps that divide 32). Its inputs are needed
  // within the filter's radius (16 px at sigma 4) of those pixels, plus 1 px for the erosion.
  {
    const cv::Rect all(0, 0, w.f.cols, w.f.rows);
    const cv::Rect box = cv::boundingRect(c);
    const cv::Rect need = cv::Rect(box.x - 3, box.y - 3, box.width + 6, box.height + 6) & all;
    const int x0 = need.x / 32 * 32;
    const cv::Rect crop(x0, need.y, all.width - x0, need.height);
    constexpr int kReach = 20;
    const cv::Rect band = cv::Rect(crop.x - kReach, crop.y - kReach, crop.width + 2 * kReach,
                                   crop.height + 2 * kReach) &
                          all;
    const cv::Mat f_band = w.f(band);
    cv::Mat core(band.size(), CV_32F);
    const float strong = static_cast<float>(0.75 * w.lip_level);
    cv::Mat eroded;
    cv::erode(w.lips(band) & ~w.dark(band), eroded,
              cv::getStructuringElement(cv::MORPH_ELLIPSE, {3, 3}));
    for (int j = 0; j < band.height; ++j) {
      const float* fr = f_band.ptr<float>(j);
      const uchar* er = eroded.ptr<uchar>(j);
      float* cr = core.ptr<float>(j);
      for (int i = 0; i < band.width; ++i) cr[i] = er[i] && fr[i] > strong ? 1.0f : 0.0f;
    }
    const cv::Mat num = f_band.mul(core);
    const cv::Rect inner = crop - band.tl();
    cv::Mat num_blur, den_blur;
    cv::GaussianBlur(num(inner), num_blur, cv::Size(0, 0), 4.0);
    cv::GaussianBlur(core(inner), den_blur, cv::Size(0, 0), 4.0);
    w.lip_map.create(crop.size(), CV_32F);
    w.lip_map_origin = crop.tl();
    for (int j = 0; j < crop.height; ++j) {
      const float* nr = num_blur.ptr<float>(j);
      const float* dr = den_blur.ptr<float>(j);
      float* lr = w.lip_map.ptr<float>(j);
      for (int i = 0; i < crop.width; ++i)
        lr[i] = dr[i] > 1e-3f ? nr[i] / dr[i] : static_cast<float>(w.lip_level);
    }
  }
  constexpr int kSamples = 29;  // t = -3.5 .. 3.5 step 0.25
  for (int i = 0; i < n; ++i) {
    const cv::Point& a = c[static_cast<size_t>((i + n - 3) % n)];
    const cv::Point& b = c[static_cast<size_t>((i + 3) % n)];
    Eigen::Vector2d t(b.x - a.x, b.y - a.y);
    if (t.norm() < 1e-9) continue;
    t.normalize();
    Eigen::Vector2d nrm(t.y(), -t.x());
    const Eigen::Vector2d p(c[static_cast<size_t>(i)].x, c[static_cast<size_t>(i)].y);
    const Eigen::Vector2d probe = p + 2.0 * nrm;
    const int px = static_cast<int>(std::lround(probe.x())),
              py = static_cast<int>(std::lround(probe.y()));
    if (px >= 0 && py >= 0 && px < w.lips.cols && py < w.lips.rows && w.lips.at<uchar>(py, px))
      nrm = -nrm;  // point outward
    double prof[kSamples];
    for (int k = 0; k < kSamples; ++k) {
      const Eigen::Vector2d q = p + (-3.5 + 0.25 * k) * nrm;
      prof[k] = BilinearF(w.f, q.x(), q.y());
    }
    // Inside: the lips' level, or the opening's where the inside is the opening (at the
    // commissures). Not the local samples: across a thin part of the lips (a sharp corner)
    // they would fall beyond it.
    const Eigen::Vector2d in_probe = p - 2.0 * nrm;
    const int ix = std::clamp(static_cast<int>(std::lround(in_probe.x())), 0, w.dark.cols - 1),
              iy = std::clamp(static_cast<int>(std::lround(in_probe.y())), 0, w.dark.rows - 1);
    const double inside = w.dark.at<uchar>(iy, ix) ? (prof[0] + prof[1] + prof[2]) / 3
                                                   : w.lip_map.at<float>(iy - w.lip_map_origin.y,
                                                                         ix - w.lip_map_origin.x);
    const double outside = (prof[kSamples - 1] + prof[kSamples - 2] + prof[kSamples - 3]) / 3;
    if (inside - outside < min_contrast) continue;
    const double level = 0.5 * (inside + outside);
    double best_t = kNaN;
    for (int k = 0; k + 1 < kSamples; ++k) {
      if (prof[k] >= level && prof[k + 1] < level) {
        const double t0 = -3.5 + 0.25 * k + 0.25 * (prof[k] - level) / (prof[k] - prof[k + 1]);
        if (std::isnan(best_t) || std::abs(t0) < std::abs(best_t)) best_t = t0;
      }
    }
    if (std::isnan(best_t)) continue;
    const Eigen::Vector2d e = p + best_t * nrm;
    w.outer.emplace_back(e.x() + w.roi.x, e.y() + w.roi.y);
  }
}

// The dark band between the lips along image column `u` (image coordinates), between rows
// v_lo_limit and v_hi_limit: its top and bottom edges from the band's integral (its width,
// exact under any symmetric blur) and its centroid. False if there is no band.
bool BandInColumn(const ViewWork& w, int u, double v_from, double v_to, double* top,
                  double* bottom) {
  const int i = u - w.roi.x;
  if (i < 0 || i >= w.f.cols) return false;
  const int j0 = std::max(0, static_cast<int>(std::ceil(v_from)) - w.roi.y);
  const int j1 = std::min(w.f.rows - 1, static_cast<int>(std::floor(v_to)) - w.roi.y);
  if (j1 - j0 < 3) return false;
  const double contrast = w.lip_level - w.mouth_level;
  int jmin = -1;
  double fmin = 1e30;
  for (int j = j0; j <= j1; ++j) {
    const double v = w.f.at<float>(j, i);
    if (v < fmin) {
      fmin = v;
      jmin = j;
    }
  }
  if (fmin > w.lip_level - 0.15 * contrast) return false;
  const double lip_ish = w.lip_level - 0.1 * contrast;
  int a = jmin, b = jmin;
  while (a > j0 && w.f.at<float>(a, i) < lip_ish) --a;
  while (b < j1 && w.f.at<float>(b, i) < lip_ish) ++b;
  a = std::max(j0, a - 2);
  b = std::min(j1, b + 2);
  double s = 0, sv = 0;
  for (int j = a; j <= b; ++j) {
    const double d = (w.lip_level - w.f.at<float>(j, i)) / contrast;
    s += d;
    sv += d * j;
  }
  if (s <= 0.05) return false;
  const double centre = sv / s + w.roi.y;
  *top = centre - 0.5 * s;
  *bottom = centre + 0.5 * s;
  return true;
}

struct Branch {
  std::vector<Eigen::Vector2d> px;  // image points
};

// Indices of the loop from i to j going forward (inclusive).
std::vector<int> Arc(int i, int j, int n) {
  std::vector<int> out;
  for (int k = i;; k = (k + 1) % n) {
    out.push_back(k);
    if (k == j) break;
  }
  return out;
}

// +1 if the head's +x runs toward larger image columns in `cam`, else -1.
int AnteriorDirection(const calib::ViewCamera& cam, const calib::Rigid3& world_from_head) {
  const auto pa = cam.Project(world_from_head * Eigen::Vector3d(10, 0, 0));
  const auto p0 = cam.Project(world_from_head * Eigen::Vector3d(0, 0, 0));
  return !pa || !p0 || pa->x() >= p0->x() ? 1 : -1;
}

// The column (roi) of row j's most anterior opening pixel (toward `dir`), or -1.
int MostAnteriorDark(const ViewWork& w, int j, int dir) {
  const uchar* d = w.dark.ptr<uchar>(j);
  for (int step = 0; step < w.dark.cols; ++step) {
    const int i = dir > 0 ? w.dark.cols - 1 - step : step;
    if (d[i]) return i;
  }
  return -1;
}

// The corner of a contour (points (x, z) on a plane, a closed loop; NaN where unknown) whose
// most posterior point is `tip`: lines z = a + b x fitted to each branch from 1.5 to 6 mm
// from that point, intersected. Nothing if a branch has too few points, if the branches do
// not make a corner of at least 15 degrees, or if the corner lies more than 2 mm behind the tip.
std::optional<Eigen::Vector2d> CornerOfBranches(const std::vector<Eigen::Vector2d>& xz, int tip) {
  const int n = static_cast<int>(xz.size());
  const Eigen::Vector2d t = xz[static_cast<size_t>(tip)];
  std::array<Eigen::VectorXd, 2> lines;
  for (int side = 0; side < 2; ++side) {
    std::vector<double> xs, zs;
    for (int s = 1; s < n / 2; ++s) {
      const Eigen::Vector2d& q = xz[static_cast<size_t>(((tip + (side ? s : -s)) % n + n) % n)];
      if (!q.allFinite()) continue;
      const double d = (q - t).norm();
      if (d > 7.0) break;
      if (d < 1.5 || d > 6.0) continue;
      xs.push_back(q.x());
      zs.push_back(q.y());
    }
    const auto c = FitPoly(xs, zs, 1, t.x());
    if (!c || xs.size() < 4) return std::nullopt;
    lines[static_cast<size_t>(side)] = *c;
  }
  const double b0 = lines[0](1), b1 = lines[1](1);
  const double angle = std::abs(std::atan(b0) - std::atan(b1));
  if (angle < 15.0 * M_PI / 180 || std::abs(b0 - b1) < 1e-6) return std::nullopt;
  const double dx = (lines[1](0) - lines[0](0)) / (b0 - b1);  // from t.x()
  if (!(dx <= 0.2 && dx > -2.0)) return std::nullopt;
  return Eigen::Vector2d(t.x() + dx, lines[0](0) + b0 * dx);
}

// The opening's front edge in the profile view: along each row of the opening, the crossing
// from the opening's level up to the lips' (halfway), toward the head's +x, mapped onto the
// midline plane y = 0; a line x = c0 + c1 z fitted to the crossings with z in (z_lo, z_hi),
// away from both ends by a margin (the ends are tips of the opening, where the level does not
// reach the opening's). With too few rows for a slope, a constant. Nothing if no row crosses.
std::optional<Eigen::VectorXd> OpeningFrontEdge(const ViewWork& w, const calib::ViewCamera& cam,
                                                const calib::Rigid3& head_from_world,
                                                const calib::Rigid3& world_from_head, double z_lo,
                                                double z_hi) {
  if (!(z_hi > z_lo) || w.dark_px < 3) return std::nullopt;
  const int dir = AnteriorDirection(cam, world_from_head);
  const double level = 0.5 * (w.lip_level + w.mouth_level);
  const double margin = std::min(1.0, 0.2 * (z_hi - z_lo));
  std::vector<double> zs, xs;
  for (int j = 0; j < w.dark.rows; ++j) {
    const float* f = w.f.ptr<float>(j);
    const int last = MostAnteriorDark(w, j, dir);
    if (last < 0) continue;
    // From two pixels inside the opening, forward to the first upward crossing of the level;
    // the lips must then reach their level within four pixels.
    double crossing = kNaN;
    for (int k = -2; k < 5 && std::isnan(crossing); ++k) {
      const int a = last + dir * k, b = a + dir;
      if (a < 0 || b < 0 || a >= w.f.cols || b >= w.f.cols) break;
      if (f[a] < level && f[b] >= level) crossing = a + dir * (level - f[a]) / (f[b] - f[a]);
    }
    if (std::isnan(crossing)) continue;
    double beyond = -1e30;
    for (int k = 1; k <= 4; ++k) {
      const int c = static_cast<int>(std::lround(crossing)) + dir * k;
      if (c >= 0 && c < w.f.cols) beyond = std::max(beyond, static_cast<double>(f[c]));
    }
    if (beyond < w.lip_level - 0.25 * (w.lip_level - w.mouth_level)) continue;
    const auto q = OnPlane(
        RayOf(cam, head_from_world, Eigen::Vector2d(crossing + w.roi.x, j + w.roi.y)), 1, 0.0);
    if (!q || q->z() <= z_lo + margin || q->z() >= z_hi - margin) continue;
    zs.push_back(q->z());
    xs.push_back(q->x());
  }
  if (zs.empty()) return std::nullopt;
  const double z_span =
      *std::max_element(zs.begin(), zs.end()) - *std::min_element(zs.begin(), zs.end());
  if (zs.size() >= 4 && z_span >= 1.0) return FitPoly(zs, xs, 1, 0.0);
  std::vector<double> sorted = xs;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                   sorted.end());
  Eigen::VectorXd c(1);
  c(0) = sorted[sorted.size() / 2];
  return c;
}

}  // namespace

const char* LipStatusName(LipStatus status) {
  switch (status) {
    case LipStatus::kOk:
      return "ok";
    case LipStatus::kMaskEmpty:
      return "mask empty";
    case LipStatus::kMaskCoversFace:
      return "mask covers the face";
    case LipStatus::kContourNotClosed:
      return "contour not closed";
    case LipStatus::kFitFailed:
      return "fit failed";
  }
  return "?";
}

LipResult MeasureLips(const cv::Mat& bgr, const std::array<calib::ViewCamera, 2>& cameras,
                      const std::array<cv::Rect, 2>& regions, const calib::Rigid3& world_from_head,
                      const LipOptions& options, const LipResult* previous) {
  ARTIFACE_CHECK(bgr.type() == CV_8UC3);
  const Key key = MakeKey(options);
  LipResult result;
  std::array<ViewWork, 2> work;
  const cv::Rect image(0, 0, bgr.cols, bgr.rows);
  static const char* kViewNames[2] = {"front", "profile"};

  // 1. Segmentation and sub-pixel contours in each view.
  for (int v = 0; v < 2; ++v) {
    ViewWork& w = work[static_cast<size_t>(v)];
    LipViewResult& vr = result.views[static_cast<size_t>(v)];
    w.region = regions[static_cast<size_t>(v)] & image;
    const LipViewResult* prev = previous != nullptr && previous->status == LipStatus::kOk
                                    ? &previous->views[static_cast<size_t>(v)]
                                    : nullptr;
    std::string why;
    LipStatus st = LipStatus::kOk;
    bool touches = false;
    for (int attempt = 0; attempt < 2; ++attempt) {
      const bool cold = prev == nullptr || attempt == 1;
      cv::Rect box;
      if (cold) {
        st = CoarseScan(bgr, key, options, w.region, &box, &vr.key_area_px, &why);
        if (st != LipStatus::kOk) break;
        box.x -= options.coarse_step_px;
        box.y -= options.coarse_step_px;
        box.width += 2 * options.coarse_step_px;
        box.height += 2 * options.coarse_step_px;
      } else {
        box = prev->lips_box;
      }
      const int m = options.roi_margin_px;
      // Vertically, room for the jaw to open or close by half the lips' height.
      const int mv = cold ? m : std::max(m, box.height / 2);
      w.roi = cv::Rect(box.x - m, box.y - mv, box.width + 2 * m, box.height + 2 * mv) & w.region;
      int key_area = 0;
      st = SegmentRoi(bgr, key, options, prev, w, &touches, &key_area, &why);
      if (!cold) {
        vr.key_area_px = key_area;
        // Half the lips lost from the window (a lip left it): scan the region.
        if (st == LipStatus::kOk && key_area < prev->key_area_px / 2) continue;
      }
      const bool at_region_border = w.roi == w.region;
      if (st == LipStatus::kOk && touches && !at_region_border) {
        // The lips moved out of the window (or it was too small): scan the region.
        if (cold) {
          // Grow the window once around the same box.
          w.roi = cv::Rect(box.x - 3 * m, box.y - 3 * m, box.width + 6 * m, box.height + 6 * m) &
                  w.region;
          st = SegmentRoi(bgr, key, options, prev, w, &touches, &key_area, &why);
        } else {
          continue;
        }
      }
      if (st == LipStatus::kOk && touches) {
        const cv::Rect b = cv::boundingRect(w.pixel_contour) + w.roi.tl();
        if (b.x <= w.region.x || b.y <= w.region.y || b.br().x >= w.region.br().x ||
            b.br().y >= w.region.br().y) {
          st = LipStatus::kContourNotClosed;
          why = "the lip region reaches the view's border";
        }
      }
      if (st == LipStatus::kOk || cold) break;
    }
    vr.status = st;
    vr.roi = w.roi;
    if (st != LipStatus::kOk) {
      result.status = st;
      result.message = std::string(kViewNames[v]) + " view: " + why;
      return result;
    }
    RefineContour(w);
    vr.lips_box = cv::boundingRect(w.pixel_contour) + w.roi.tl();
    vr.outer = w.outer;
    vr.open = w.dark_px >= 3;
    vr.lip_level = w.lip_level;
    vr.mouth_level = w.mouth_level;
    if (w.outer.size() < 24) {
      result.status = LipStatus::kFitFailed;
      result.message = std::string(kViewNames[v]) + " view: too few contour edge points";
      return result;
    }
  }

  // 2. Geometry.
  const calib::Rigid3 head_from_world = world_from_head.Inverse();
  const calib::ViewCamera& front_cam = cameras[0];
  const calib::ViewCamera& prof_cam = cameras[1];
  auto fail = [&](const std::string& msg) {
    result.status = LipStatus::kFitFailed;
    result.message = msg;
    return result;
  };

  // 2a. Profile: the outer contour on the midline plane y = 0.
  const ViewWork& pw = work[1];
  const int pn = static_cast<int>(pw.outer.size());
  std::vector<Ray> prays;
  std::vector<Eigen::Vector2d> pxz(static_cast<size_t>(pn));  // (x, z) on y = 0
  prays.reserve(static_cast<size_t>(pn));
  for (int i = 0; i < pn; ++i) {
    prays.push_back(RayOf(prof_cam, head_from_world, pw.outer[static_cast<size_t>(i)]));
    const auto p = OnPlane(prays.back(), 1, 0.0);
    if (!p) return fail("profile view: a contour ray misses the midline plane");
    pxz[static_cast<size_t>(i)] = Eigen::Vector2d(p->x(), p->z());
  }
  int i05 = 0, i13 = 0;
  for (int i = 0; i < pn; ++i) {
    const auto& q = pxz[static_cast<size_t>(i)];
    if (q.x() + q.y() > pxz[static_cast<size_t>(i05)].x() + pxz[static_cast<size_t>(i05)].y())
      i05 = i;
    if (q.x() - q.y() > pxz[static_cast<size_t>(i13)].x() - pxz[static_cast<size_t>(i13)].y())
      i13 = i;
  }
  // The front segment (lip13 to lip05) is the shorter arc between them.
  std::vector<int> arc_a = Arc(i05, i13, pn), arc_b = Arc(i13, i05, pn);
  const bool front_is_a = arc_a.size() <= arc_b.size();
  const std::vector<int>& front_arc = front_is_a ? arc_a : arc_b;
  const std::vector<int>& back_arc = front_is_a ? arc_b : arc_a;  // i13 .. corner .. i05 or reverse
  constexpr double kCornerSkipMm = 3.0;
  // Refines a profile vertex: the front segment's line x = a + b z and the adjacent branch's
  // quadratic z = c(x), intersected.
  auto refine_vertex = [&](int iv, int sign_back) -> std::optional<Eigen::Vector2d> {
    const Eigen::Vector2d v0 = pxz[static_cast<size_t>(iv)];
    std::vector<double> fz, fx, bx, bz;
    for (int k : front_arc) {
      const Eigen::Vector2d& q = pxz[static_cast<size_t>(k)];
      const double d = (q - v0).norm();
      const double d_other = (q - pxz[static_cast<size_t>(iv == i05 ? i13 : i05)]).norm();
      if (d > kCornerSkipMm && d < 9.0 && d_other > kCornerSkipMm) {
        fz.push_back(q.y());
        fx.push_back(q.x());
      }
    }
    // Walk the back arc from the vertex.
    const int nb = static_cast<int>(back_arc.size());
    for (int s = 0; s < nb; ++s) {
      const int k = back_arc[static_cast<size_t>(sign_back > 0 ? s : nb - 1 - s)];
      const Eigen::Vector2d& q = pxz[static_cast<size_t>(k)];
      const double d = (q - v0).norm();
      if (d > 10.0) break;
      if (d > kCornerSkipMm) {
        bx.push_back(q.x());
        bz.push_back(q.y());
      }
    }
    const auto line = FitPoly(fz, fx, 1, v0.y());
    const auto curve = FitPoly(bx, bz, bx.size() >= 8 ? 2 : 1, v0.x());
    if (!line || !curve) return std::nullopt;
    Eigen::Vector2d p = v0;
    for (int it = 0; it < 20; ++it) {
      p.x() = EvalPoly(*line, p.y(), v0.y());
      p.y() = EvalPoly(*curve, p.x(), v0.x());
    }
    if ((p - v0).norm() > 4.0) return std::nullopt;
    return p;
  };
  // back_arc starts at i13 when front_is_a (arc_b = i13 -> i05), so from i05 we walk it
  // backward, and from i13 forward; the reverse otherwise.
  const auto v05 = refine_vertex(i05, front_is_a ? -1 : 1);
  const auto v13 = refine_vertex(i13, front_is_a ? 1 : -1);
  if (!v05 || !v13) return fail("profile view: the lips' front corners could not be fitted");
  double x05 = v05->x(), x13 = v13->x();
  // The opening's front edge (rough: its most anterior pixels), for the inner points' depth.
  double x_open = kNaN;
  if (pw.dark_px >= 3) {
    // The last dark pixel of each row in the direction of the head's +x.
    const int dir = AnteriorDirection(prof_cam, world_from_head);
    for (int j = 0; j < pw.dark.rows; ++j) {
      const int i = MostAnteriorDark(pw, j, dir);
      if (i < 0) continue;
      const auto p = OnPlane(
          RayOf(prof_cam, head_from_world, Eigen::Vector2d(i + pw.roi.x, j + pw.roi.y)), 1, 0.0);
      if (p && (std::isnan(x_open) || p->x() > x_open)) x_open = p->x();
    }
  }

  // 2b. Front: the commissures. Map the contour onto a plane x = const.
  const ViewWork& fw = work[0];
  const int fn = static_cast<int>(fw.outer.size());
  std::vector<Ray> frays;
  frays.reserve(static_cast<size_t>(fn));
  for (const auto& q : fw.outer) frays.push_back(RayOf(front_cam, head_from_world, q));
  auto front_yz = [&](int i, double x) -> Eigen::Vector2d {
    const auto p = OnPlane(frays[static_cast<size_t>(i)], 0, x);
    return p ? Eigen::Vector2d(p->y(), p->z()) : Eigen::Vector2d(kNaN, kNaN);
  };
  double x_corner = x05 - 15;
  int i01 = 0, i09 = 0;
  Eigen::Vector2d c01, c09;
  double half_w = 0;
  for (int iter = 0; iter < 3; ++iter) {
    std::vector<Eigen::Vector2d> yz(static_cast<size_t>(fn));
    for (int i = 0; i < fn; ++i) yz[static_cast<size_t>(i)] = front_yz(i, x_corner);
    i01 = 0;
    i09 = 0;
    for (int i = 0; i < fn; ++i) {
      if (yz[static_cast<size_t>(i)].x() < yz[static_cast<size_t>(i01)].x()) i01 = i;
      if (yz[static_cast<size_t>(i)].x() > yz[static_cast<size_t>(i09)].x()) i09 = i;
    }
    auto tip = [&](int ic, double sign) -> Eigen::Vector2d {
      const double y_ext = yz[static_cast<size_t>(ic)].x();
      std::vector<double> zs, ys;
      for (const auto& q : yz)
        if (sign * (y_ext - q.x()) < 1.5) {
          zs.push_back(q.y());
          ys.push_back(q.x());
        }
      const double z0 = yz[static_cast<size_t>(ic)].y();
      const auto c = FitPoly(zs, ys, 2, z0);
      if (!c || sign * (*c)(2) > 0) return yz[static_cast<size_t>(ic)];
      const double dz = -(*c)(1) / (2 * (*c)(2));
      if (std::abs(dz) > 2) return yz[static_cast<size_t>(ic)];
      return {EvalPoly(*c, z0 + dz, z0), z0 + dz};
    };
    c01 = tip(i01, -1);
    c09 = tip(i09, 1);
    half_w = 0.5 * (c09.x() - c01.x());
    if (!(half_w > 3)) return fail("front view: the lips are narrower than 6 mm");
    // Profile: the commissure is the lips' posterior tip on the plane y = half width: the
    // intersection of lines fitted to the two branches next to it, or, where they do not
    // make a clear corner, the most posterior contour point. (The contour itself falls short
    // of a corner's tip: the blurred wedge reaches the halfway level only inside it, by
    // about 0.67 sigma / tan(half angle), some 0.8 mm here.)
    std::vector<Eigen::Vector2d> cxz(static_cast<size_t>(pn), Eigen::Vector2d(kNaN, kNaN));
    int imin = -1;
    for (int i = 0; i < pn; ++i) {
      const auto p = OnPlane(prays[static_cast<size_t>(i)], 1, c09.x());
      if (!p) continue;
      cxz[static_cast<size_t>(i)] = Eigen::Vector2d(p->x(), p->z());
      if (imin < 0 || p->x() < cxz[static_cast<size_t>(imin)].x()) imin = i;
    }
    if (imin < 0) return fail("profile view: no commissure");
    x_corner = cxz[static_cast<size_t>(imin)].x();
    if (const auto corner = CornerOfBranches(cxz, imin)) x_corner = corner->x();
  }

  // 2c. Front branches: the arcs between the commissures; the upper one is higher.
  std::vector<int> fa = Arc(i01, i09, fn), fb = Arc(i09, i01, fn);
  double za = 0, zb = 0;
  for (int k : fa) za += front_yz(k, x05).y();
  for (int k : fb) zb += front_yz(k, x05).y();
  za /= static_cast<double>(fa.size());
  zb /= static_cast<double>(fb.size());
  const std::vector<int>& f_upper = za > zb ? fa : fb;
  const std::vector<int>& f_lower = za > zb ? fb : fa;
  // Profile branches: from lip05 back to the commissure and from the commissure to lip13.
  int ic_prof = 0;
  {
    double xmin = 1e30;
    for (int k : back_arc) {
      const auto p = OnPlane(prays[static_cast<size_t>(k)], 1, c09.x());
      if (p && p->x() < xmin) {
        xmin = p->x();
        ic_prof = k;
      }
    }
  }
  std::vector<int> p_upper, p_lower;  // profile indices on each branch
  {
    bool before_corner = true;
    // back_arc runs i13 -> ... -> i05 (front_is_a) or i05 -> ... -> i13.
    for (int k : back_arc) {
      const bool upper_side = front_is_a ? !before_corner : before_corner;
      (upper_side ? p_upper : p_lower).push_back(k);
      if (k == ic_prof) before_corner = false;
    }
  }

  // Depth along a branch, x(s), s = y / half width in [0, 1]: triangulated from the profile
  // branch's rays and the front branch's curve z(y), anchored at the midline vertex.
  struct Depth {
    std::vector<double> s, x;  // triangulated samples
    double x_mid = 0, x_end = 0;
    std::vector<double> table;  // x at s = 0, 0.05, .., 1
    void Finalize() {
      table.assign(21, kNaN);
      // (s = 0 is the midline vertex, x_mid.)
      std::vector<double> ss, xs;
      ss.reserve(s.size());
      xs.reserve(s.size());
      for (int g = 1; g <= 20; ++g) {
        const double sq = 0.05 * g;
        ss.clear();
        xs.clear();
        for (size_t k = 0; k < s.size(); ++k)
          if (std::abs(s[k] - sq) < 0.12) {
            ss.push_back(s[k]);
            xs.push_back(x[k]);
          }
        const auto c = ss.size() >= 4 ? FitPoly(ss, xs, 1, sq) : std::nullopt;
        table[static_cast<size_t>(g)] =
            c ? (*c)(0) : x_end + (x_mid - x_end) * std::sqrt(std::max(0.0, 1 - sq * sq));
      }
      table[0] = x_mid;
    }
    double At(double sq) const {
      sq = std::clamp(std::abs(sq), 0.0, 1.0);
      if (table.empty()) return x_end + (x_mid - x_end) * std::sqrt(std::max(0.0, 1 - sq * sq));
      const double g = sq * 20;
      const int g0 = std::min(19, static_cast<int>(g));
      return table[static_cast<size_t>(g0)] +
             (g - g0) * (table[static_cast<size_t>(g0 + 1)] - table[static_cast<size_t>(g0)]);
    }
  };
  // z(y) along a front branch mapped with a depth model.
  auto branch_curve = [&](const std::vector<int>& idx, const Depth& depth, std::vector<double>* ys,
                          std::vector<double>* zs) {
    ys->clear();
    zs->clear();
    for (int k : idx) {
      Eigen::Vector2d q = front_yz(k, depth.x_mid);
      for (int it = 0; it < 2; ++it) q = front_yz(k, depth.At(q.x() / half_w));
      if (std::isnan(q.x())) continue;
      ys->push_back(q.x());
      zs->push_back(q.y());
    }
  };
  // The branch's z at y: a local quadratic fit over the contour points within 2 mm.
  std::vector<double> z_at_y, z_at_z;  // z_at's samples (kept for their capacity)
  auto z_at = [&](const std::vector<double>& ys, const std::vector<double>& zs,
                  double y) -> double {
    std::vector<double>& a = z_at_y;
    std::vector<double>& b = z_at_z;
    a.clear();
    b.clear();
    for (size_t k = 0; k < ys.size(); ++k)
      if (std::abs(ys[k] - y) < 2.0) {
        a.push_back(ys[k]);
        b.push_back(zs[k]);
      }
    const auto c = FitPoly(a, b, 2, y);
    return c ? (*c)(0) : kNaN;
  };
  // The same on a grid of 0.25 mm, linearly interpolated (for the searches).
  // 1 / step exactly: (y - y0) * 4 == (y - y0) / 0.25.
  constexpr double kGridStep = 0.25, kPerGridStep = 4;
  struct Grid {
    double y0 = 0;
    std::vector<double> z;
    double At(double y) const {
      const double g = (y - y0) * kPerGridStep;
      const int g0 = static_cast<int>(std::floor(g));
      if (g0 < 0 || g0 + 1 >= static_cast<int>(z.size())) return kNaN;
      return z[static_cast<size_t>(g0)] +
             (g - g0) * (z[static_cast<size_t>(g0 + 1)] - z[static_cast<size_t>(g0)]);
    }
  };
  auto make_grid = [&](const std::vector<double>& ys, const std::vector<double>& zs) {
    // Local straight-line fits over +-1 mm, from prefix sums of the points sorted by y.
    std::vector<size_t> order(ys.size());
    for (size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return ys[a] < ys[b]; });
    const size_t m = order.size();
    std::vector<double> sy(m + 1, 0), sz(m + 1, 0), syy(m + 1, 0), syz(m + 1, 0), yv(m);
    for (size_t k = 0; k < m; ++k) {
      const double y = ys[order[k]], z = zs[order[k]];
      yv[k] = y;
      sy[k + 1] = sy[k] + y;
      sz[k + 1] = sz[k] + z;
      syy[k + 1] = syy[k] + y * y;
      syz[k + 1] = syz[k] + y * z;
    }
    Grid g;
    g.y0 = -1.05 * half_w;
    const int count = static_cast<int>(2.1 * half_w / kGridStep) + 1;
    g.z.assign(static_cast<size_t>(count), kNaN);
    for (int k = 0; k < count; ++k) {
      const double y = g.y0 + k * kGridStep;
      const size_t a =
          static_cast<size_t>(std::lower_bound(yv.begin(), yv.end(), y - 1.0) - yv.begin());
      const size_t b =
          static_cast<size_t>(std::upper_bound(yv.begin(), yv.end(), y + 1.0) - yv.begin());
      if (b < a + 3) continue;
      const double nn = static_cast<double>(b - a);
      const double my = (sy[b] - sy[a]) / nn, mz = (sz[b] - sz[a]) / nn;
      const double vyy = (syy[b] - syy[a]) / nn - my * my;
      const double vyz = (syz[b] - syz[a]) / nn - my * mz;
      g.z[static_cast<size_t>(k)] = vyy > 1e-12 ? mz + vyz / vyy * (y - my) : mz;
    }
    return g;
  };

  auto triangulate_branch = [&](const std::vector<int>& f_idx, const std::vector<int>& p_idx,
                                double x_mid) {
    Depth depth;
    depth.x_mid = x_mid;
    depth.x_end = x_corner;
    std::vector<double> ys, zs;
    for (int pass = 0; pass < 2; ++pass) {
      branch_curve(f_idx, depth, &ys, &zs);
      const Grid grid = make_grid(ys, zs);
      Depth next = depth;
      next.s.clear();
      next.x.clear();
      for (int k : p_idx) {
        const Ray& r = prays[static_cast<size_t>(k)];
        // Along the ray y falls from the camera's side; find where z(ray) = z_front(y(ray)).
        double lo = 0.1 * half_w, hi = 0.97 * half_w;
        // OnPlane(r, 1, y)->z() - grid.At(y), NaN where the ray does not reach y.
        const bool parallel = std::abs(r.d(1)) < 1e-9;
        auto g = [&](double y) {
          if (parallel) return kNaN;
          const double t = (y - r.o(1)) / r.d(1);
          if (t <= 0) return kNaN;
          return (r.o(2) + t * r.d(2)) - grid.At(y);
        };
        double glo = g(lo), ghi = g(hi);
        if (std::isnan(glo) || std::isnan(ghi) || glo * ghi > 0) continue;
        // Bisection; once the bracket lies within one cell of the grid, where both the ray's
        // depth and the grid's are linear in y, the root is where the line through the two
        // ends crosses zero (where the bisection's 30 halvings would end, within 2e-8 of the
        // range).
        auto cell = [&](double y) { return std::floor((y - grid.y0) * kPerGridStep); };
        double y = kNaN;
        for (int it = 0; it < 30; ++it) {
          if (cell(lo) == cell(hi) && glo != ghi) {
            y = lo - glo * (hi - lo) / (ghi - glo);
            break;
          }
          const double mid = 0.5 * (lo + hi);
          const double gm = g(mid);
          if (std::isnan(gm)) break;
          if ((gm > 0) == (glo > 0)) {
            lo = mid;
            glo = gm;
          } else {
            hi = mid;
            ghi = gm;
          }
        }
        if (std::isnan(y)) y = 0.5 * (lo + hi);
        const auto p = OnPlane(r, 1, y);
        if (!p) continue;
        next.s.push_back(y / half_w);
        next.x.push_back(p->x());
      }
      next.Finalize();
      depth = next;
    }
    return depth;
  };
  // The profile's front edge (the midline, lip13 to lip05) as a line x = a + b z on the
  // plane y = 0, away from its corners.
  std::optional<Eigen::VectorXd> front_line;
  {
    std::vector<double> fz, fx;
    for (int k : front_arc) {
      const Eigen::Vector2d& q = pxz[static_cast<size_t>(k)];
      if ((q - *v05).norm() > kCornerSkipMm && (q - *v13).norm() > kCornerSkipMm) {
        fz.push_back(q.y());
        fx.push_back(q.x());
      }
    }
    front_line = FitPoly(fz, fx, 1, v05->y());
  }
  Depth d_upper, d_lower;
  std::vector<double> uy, uz, ly, lz;
  for (int pass = 0; pass < 2; ++pass) {
    d_upper = triangulate_branch(f_upper, p_upper, x05);
    d_lower = triangulate_branch(f_lower, p_lower, x13);
    branch_curve(f_upper, d_upper, &uy, &uz);
    branch_curve(f_lower, d_lower, &ly, &lz);
    // lip05 and lip13: the front view's midline heights on the profile's front edge.
    if (pass == 0 && front_line) {
      const double z05 = z_at(uy, uz, 0), z13 = z_at(ly, lz, 0);
      if (std::isnan(z05) || std::isnan(z13)) return fail("front view: no midline contour");
      x05 = EvalPoly(*front_line, z05, v05->y());
      x13 = EvalPoly(*front_line, z13, v05->y());
    }
  }

  // 3. The 30 points.
  auto& P = result.points_head;
  P[0] = Eigen::Vector3d(x_corner, c01.x(), c01.y());
  P[8] = Eigen::Vector3d(x_corner, c09.x(), c09.y());
  static const double kOuter[7] = {-0.75, -0.5, -0.25, 0, 0.25, 0.5, 0.75};
  static const double kInner[7] = {-0.7, -0.45, -0.2, 0, 0.2, 0.45, 0.7};
  for (int k = 0; k < 7; ++k) {
    const double su = kOuter[k], sl = -kOuter[k];
    const double yu = su * half_w, yl = sl * half_w;
    P[static_cast<size_t>(1 + k)] =
        Eigen::Vector3d(k == 3 ? x05 : d_upper.At(su), yu, z_at(uy, uz, yu));
    P[static_cast<size_t>(9 + k)] =
        Eigen::Vector3d(k == 3 ? x13 : d_lower.At(sl), yl, z_at(ly, lz, yl));
  }
  // Inner contours: depth scaled from the outer one toward the opening's front edge.
  // (An opening seen far behind the lips' front edge is not its front edge: the profile
  // shows only a sliver of it.)
  const bool open_ok = !std::isnan(x_open) && x_open > x05 - 6.0;
  const double x_in_u = open_ok ? std::min(x_open, x05) : x05 - 2.0;
  const double x_in_l = open_ok ? std::min(x_open, x13) : x13 - 1.5;
  auto inner_depth = [&](const Depth& d, double x_mid_outer, double x_mid_inner, double s) {
    const double span = x_mid_outer - x_corner;
    if (std::abs(span) < 1e-6) return x_mid_inner;
    return x_corner + (x_mid_inner - x_corner) * (d.At(s) - x_corner) / span;
  };
  // The branches' heights at the inner points' columns (kInner[3] is the midline, y = 0).
  std::array<double, 7> z_in_u, z_in_l;
  for (int k = 0; k < 7; ++k) {
    z_in_u[static_cast<size_t>(k)] = z_at(uy, uz, kInner[k] * half_w);
    z_in_l[static_cast<size_t>(k)] = z_at(ly, lz, kInner[k] * half_w);
  }
  const double z_mid_guess = 0.5 * (z_in_u[3] + z_in_l[3]);
  int open_points = 0;
  bool mid_open = false;
  // Front view: the opening band at the column of (x, y, z), solved for z; z_u and z_l are the
  // upper and lower branches' heights at y.
  auto inner_pair = [&](double x_u, double x_l, double y, double z_u, double z_l, double z_guess,
                        Eigen::Vector3d* up, Eigen::Vector3d* lo) -> bool {
    // Column of the point; band edges over 9 columns around it, fitted by quadratics.
    const auto c = ProjectHead(front_cam, world_from_head, Eigen::Vector3d(x_u, y, z_guess));
    if (!c) return false;
    const int u0 = static_cast<int>(std::lround(c->x()));
    std::vector<double> us, tops, bots;
    const auto a = ProjectHead(front_cam, world_from_head, Eigen::Vector3d(x_u, y, z_u));
    const auto b = ProjectHead(front_cam, world_from_head, Eigen::Vector3d(x_l, y, z_l));
    if (!a || !b) return false;
    for (int du = -4; du <= 4; ++du) {
      double t = 0, bt = 0;
      if (BandInColumn(fw, u0 + du, a->y() + 2.0, b->y() - 2.0, &t, &bt)) {
        us.push_back(u0 + du);
        tops.push_back(t);
        bots.push_back(bt);
      }
    }
    if (us.size() < 5) return false;
    const auto ct = FitPoly(us, tops, 2, u0), cb = FitPoly(us, bots, 2, u0);
    if (!ct || !cb) return false;
    auto solve = [&](double x, const Eigen::VectorXd& curve, double z0) -> std::optional<double> {
      double z = z0;
      for (int it = 0; it < 6; ++it) {
        const auto p0 = ProjectHead(front_cam, world_from_head, Eigen::Vector3d(x, y, z));
        const auto p1 = ProjectHead(front_cam, world_from_head, Eigen::Vector3d(x, y, z + 0.1));
        if (!p0 || !p1) return std::nullopt;
        const double r0 = p0->y() - EvalPoly(curve, p0->x(), u0);
        const double r1 = p1->y() - EvalPoly(curve, p1->x(), u0);
        if (std::abs(r1 - r0) < 1e-9) return std::nullopt;
        z -= 0.1 * r0 / (r1 - r0);
      }
      return z;
    };
    const auto zt = solve(x_u, *ct, z_guess), zl = solve(x_l, *cb, z_guess);
    if (!zt || !zl) return false;
    *up = Eigen::Vector3d(x_u, y, *zt);
    *lo = Eigen::Vector3d(x_l, y, std::min(*zl, *zt));
    return true;
  };
  // Places the 14 inner points for the midline depths x_u (lip20) and x_l (lip27); the
  // midline pair's heights are returned in z_mid (NaN where closed there).
  auto place_inner = [&](double x_mid_u, double x_mid_l, Eigen::Vector2d* z_mid) {
    open_points = 0;
    mid_open = false;
    *z_mid = Eigen::Vector2d(kNaN, kNaN);
    for (int k = 0; k < 7; ++k) {
      const double s = kInner[k];
      const double y = s * half_w;
      const double xu = k == 3 ? x_mid_u : inner_depth(d_upper, x05, x_mid_u, s);
      const double xl = k == 3 ? x_mid_l : inner_depth(d_lower, x13, x_mid_l, -s);
      Eigen::Vector3d up = Eigen::Vector3d::Zero(), lo = Eigen::Vector3d::Zero();
      const double zu = z_in_u[static_cast<size_t>(k)], zl = z_in_l[static_cast<size_t>(k)];
      const double zg = 0.5 * (zu + zl);
      const bool ok = inner_pair(xu, xl, y, zu, zl, std::isnan(zg) ? z_mid_guess : zg, &up, &lo);
      if (ok) {
        ++open_points;
        if (k == 3) {
          mid_open = true;
          *z_mid = Eigen::Vector2d(up.z(), lo.z());
        }
      } else {
        // Closed here: both inner contours on the line between the commissures.
        const double t = (y - c01.x()) / (c09.x() - c01.x());
        const double z = c01.y() + t * (c09.y() - c01.y());
        up = Eigen::Vector3d(xu, y, z);
        lo = Eigen::Vector3d(xl, y, z);
      }
      P[static_cast<size_t>(16 + k)] = up;
      P[static_cast<size_t>(29 - k)] = lo;  // lip24..30 run left to right
    }
  };
  Eigen::Vector2d z_mid;
  place_inner(x_in_u, x_in_l, &z_mid);
  // Open at the midline: the opening's front edge in the profile (the upper and lower inner
  // contours' midline points are its ends), as a line x = a + b z on the plane y = 0 from the
  // rows between the front view's midline heights, evaluated at those heights.
  if (mid_open && z_mid.allFinite()) {
    if (const auto edge = OpeningFrontEdge(pw, prof_cam, head_from_world, world_from_head,
                                           z_mid.y(), z_mid.x())) {
      const double xu = std::min(EvalPoly(*edge, z_mid.x(), 0.0), x05);
      const double xl = std::min(EvalPoly(*edge, z_mid.y(), 0.0), x13);
      if (xu > x05 - 8.0 && xl > x13 - 8.0) {
        place_inner(xu, xl, &z_mid);
        result.inner_depth_measured = mid_open;
      }
    }
  }
  result.open = mid_open;
  result.inner_observed = open_points == 7;
  for (const auto& p : P)
    if (!p.allFinite()) return fail("the control points could not all be placed");
  result.pro_top = P[4].x();
  result.lip_hei = P[19].z() - P[26].z();
  result.lip_top = P[19].z();
  result.lip_wid = P[8].y() - P[0].y();
  result.status = LipStatus::kOk;
  return result;
}

}  // namespace artiface::tracking
