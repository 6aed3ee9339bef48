#include "calib/detect.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/dlt.h"
#include "calib/dot_model.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::calib {
namespace {

cv::Mat ToGrey(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat grey;
  cv::cvtColor(image, grey, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return grey;
}

bool ParseView(const std::string& s, View& v) {
  if (s == "front") {
    v = View::kFront;
    return true;
  }
  if (s == "profile") {
    v = View::kProfile;
    return true;
  }
  return false;
}

double Bilinear(const cv::Mat& g, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= g.cols || y0 + 1 >= g.rows) return -1;
  const double fx = x - x0, fy = y - y0;
  const uint8_t* r0 = g.ptr<uint8_t>(y0);
  const uint8_t* r1 = g.ptr<uint8_t>(y0 + 1);
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) +
         fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

/// An edge of a marker as a curve: a + t d + s(t) n with s(t) = c0 + c1 t + c2 t^2 (the
/// quadratic term follows the curvature that lens distortion gives a straight edge).
struct EdgeCurve {
  Eigen::Vector2d a, d, n;
  Eigen::Vector3d c;
  Eigen::Vector2d At(double t) const { return a + t * d + (c(0) + t * (c(1) + t * c(2))) * n; }
  Eigen::Vector2d Tangent(double t) const { return d + (c(1) + 2 * t * c(2)) * n; }
};

/// Refines a marker's four corners as the intersections of curves fitted to its four outer
/// edges. Along each edge the image is sampled across it, and the edge point is where the
/// profile crosses halfway between the black border and the white margin: unbiased for a
/// straight edge, unlike corner detectors on an L-shaped corner. Returns false (corners
/// unchanged) if an edge has too few clear samples.
/// Maps between the pixels of a (possibly flipped) view region and the sensor's, and
/// removes lens distortion when the lens is known.
struct RegionMap {
  const ViewRegion* region = nullptr;
  bool mirrored = false;
  const Intrinsics* lens = nullptr;
  Eigen::Vector2d ToSensor(const Eigen::Vector2d& p) const {
    return {mirrored ? region->x + (region->width - 1) - p.x() : region->x + p.x(),
            region->y + p.y()};
  }
  Eigen::Vector2d FromSensor(const Eigen::Vector2d& p) const {
    return {mirrored ? region->x + (region->width - 1) - p.x() : p.x() - region->x,
            p.y() - region->y};
  }
  /// Into the space where edges are straight (the undistorted image, in pixels).
  Eigen::Vector2d Straighten(const Eigen::Vector2d& roi_px) const {
    if (!lens) return roi_px;
    const Eigen::Vector2d n = UndistortToNormalised(*lens, ToSensor(roi_px));
    return {lens->fx_px * n.x() + lens->cx_px, lens->fy_px * n.y() + lens->cy_px};
  }
  Eigen::Vector2d Unstraighten(const Eigen::Vector2d& p) const {
    if (!lens) return p;
    const Eigen::Vector2d n((p.x() - lens->cx_px) / lens->fx_px,
                            (p.y() - lens->cy_px) / lens->fy_px);
    return FromSensor(DistortAndMap(*lens, n));
  }
};

bool RefineMarkerCorners(const cv::Mat& grey, std::vector<cv::Point2f>& corners,
                         const RegionMap& map) {
  std::array<Eigen::Vector2d, 4> c;
  for (int i = 0; i < 4; ++i) c[i] = Eigen::Vector2d(corners[i].x, corners[i].y);
  const Eigen::Vector2d centre = 0.25 * (c[0] + c[1] + c[2] + c[3]);
  for (int pass = 0; pass < 2; ++pass) {
    std::array<EdgeCurve, 4> edges;
    std::array<double, 4> lengths{};
    for (int e = 0; e < 4; ++e) {
      const Eigen::Vector2d a = c[e], b = c[(e + 1) % 4];
      const double len = (b - a).norm();
      if (len < 8) return false;
      lengths[e] = len;
      const Eigen::Vector2d d = (b - a) / len;
      Eigen::Vector2d nrm(-d.y(), d.x());
      if (nrm.dot(0.5 * (a + b) - centre) < 0) nrm = -nrm;  // outwards
      std::vector<Eigen::Vector2d> ts;                      // (t, s) samples
      // Sample across the edge no farther than the black border's width (a sixth of the
      // marker's extent across this edge), else an inner white bit spoils the black level.
      const Eigen::Vector2d opposite = 0.5 * (c[(e + 2) % 4] + c[(e + 3) % 4]);
      const double cell = std::abs((opposite - a).dot(nrm)) / 6.0;
      const double reach = std::clamp(0.75 * cell, 1.5, 5.0);
      for (double t = 0.15 * len; t <= 0.85 * len; t += 0.5) {
        const Eigen::Vector2d base = a + t * d;
        // The profile across the edge, every 1/8 px.
        constexpr double kStep = 0.125;
        constexpr int kMaxSteps = 81;
        const int steps = std::min(kMaxSteps, 1 + 2 * static_cast<int>(reach / kStep));
        const double s0 = -kStep * (steps - 1) / 2;
        double prof[kMaxSteps];
        bool ok = true;
        for (int k = 0; k < steps; ++k) {
          const Eigen::Vector2d q = base + (s0 + k * kStep) * nrm;
          prof[k] = Bilinear(grey, q.x(), q.y());
          if (prof[k] < 0) ok = false;
        }
        if (!ok) continue;
        // A first estimate where the profile crosses halfway between its ends; it must
        // cross once.
        const double end_black = 0.5 * (prof[0] + prof[1]);
        const double end_white = 0.5 * (prof[steps - 1] + prof[steps - 2]);
        if (end_white - end_black < 50) continue;
        const double mid = 0.5 * (end_black + end_white);
        int crossings = 0;
        double s_cross = 0;
        for (int k = 0; k + 1 < steps; ++k) {
          if ((prof[k] - mid) * (prof[k + 1] - mid) <= 0 && prof[k] != prof[k + 1]) {
            const double f = (mid - prof[k]) / (prof[k + 1] - prof[k]);
            s_cross = s0 + (k + f) * kStep;
            ++crossings;
            while (k + 1 < steps && (prof[k + 1] - mid) * (prof[k] - mid) <= 0) ++k;
          }
        }
        if (crossings != 1) continue;
        // The edge by its area: with u the profile scaled from 0 (black) to 1 (white), a
        // straight edge at s_e gives integral(u, lo, hi) = hi - s_e for any window [lo, hi]
        // whose ends lie in the flat parts. This holds for the pixel-integrated (box-filtered)
        // image and its bilinear interpolation, where the halfway crossing is biased by up to
        // a tenth of a pixel depending on the edge's sub-pixel phase. The levels are the
        // means of the profile outside the window.
        const double half = std::min(2.0, -s0 - 0.25);
        const int klo = std::max(0, static_cast<int>(std::ceil((s_cross - half - s0) / kStep)));
        const int khi =
            std::min(steps - 1, static_cast<int>(std::floor((s_cross + half - s0) / kStep)));
        if (khi - klo < 8) continue;
        double black = 0, white = 0;
        int nblack = 0, nwhite = 0;
        for (int k = 0; k < klo; ++k, ++nblack) black += prof[k];
        for (int k = khi + 1; k < steps; ++k, ++nwhite) white += prof[k];
        black = nblack > 0 ? black / nblack : prof[0];
        white = nwhite > 0 ? white / nwhite : prof[steps - 1];
        if (white - black < 50) continue;
        double area = 0;
        for (int k = klo; k < khi; ++k) area += 0.5 * (prof[k] + prof[k + 1]);
        area = (area * kStep - black * (khi - klo) * kStep) / (white - black);
        const double s_edge = s0 + khi * kStep - area;
        if (std::abs(s_edge - s_cross) > 0.75) continue;
        s_cross = s_edge;
        // The edge point, in the space where edges are straight, in the edge's frame.
        const Eigen::Vector2d q = map.Straighten(base + s_cross * nrm) - map.Straighten(a);
        ts.emplace_back(q.dot(d), q.dot(nrm));
      }
      if (ts.size() < 12) return false;
      // Least squares line s = c0 + c1 t (t scaled by the length for conditioning). A
      // quadratic term for the lens's curvature was tried: its extrapolation to the corners
      // costs more in noise than the curvature (about 0.05 px here) it removes.
      Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
      Eigen::Vector2d atb = Eigen::Vector2d::Zero();
      for (const auto& p : ts) {
        const Eigen::Vector2d row(1, p.x() / len);
        ata += row * row.transpose();
        atb += row * p.y();
      }
      const Eigen::Vector2d k = ata.ldlt().solve(atb);
      edges[e] = EdgeCurve{map.Straighten(a), d, nrm, Eigen::Vector3d(k(0), k(1) / len, 0)};
    }
    std::array<Eigen::Vector2d, 4> refined;
    for (int i = 0; i < 4; ++i) {
      const EdgeCurve& e0 = edges[(i + 3) % 4];  // edge ending at corner i
      const EdgeCurve& e1 = edges[i];            // edge starting at corner i
      double t0 = lengths[(i + 3) % 4], t1 = 0;
      for (int it = 0; it < 10; ++it) {  // Newton on e0(t0) = e1(t1)
        const Eigen::Vector2d r = e0.At(t0) - e1.At(t1);
        Eigen::Matrix2d j;
        j.col(0) = e0.Tangent(t0);
        j.col(1) = -e1.Tangent(t1);
        if (std::abs(j.determinant()) < 1e-3) return false;
        const Eigen::Vector2d step = -j.inverse() * r;
        t0 += step(0);
        t1 += step(1);
        if (step.norm() < 1e-9) break;
      }
      refined[i] = map.Unstraighten(0.5 * (e0.At(t0) + e1.At(t1)));
      if (!refined[i].allFinite() || (refined[i] - c[i]).norm() > 4) return false;
    }
    c = refined;
  }
  for (int i = 0; i < 4; ++i) {
    corners[i] = cv::Point2f(static_cast<float>(c[i].x()), static_cast<float>(c[i].y()));
  }
  return true;
}

}  // namespace

FrameDetection DetectArucoFrame(const cv::Mat& image, const MirrorRig& rig,
                                const CalibObject& object, int frame_index,
                                const Intrinsics* lens) {
  ARTIFACE_CHECK(object.detection == DetectionKind::kAruco);
  const cv::Mat grey = ToGrey(image);
  if (grey.cols < rig.camera.width_px || grey.rows < rig.camera.height_px) {
    throw InputError("frame " + std::to_string(frame_index) + ": image is " +
                     std::to_string(grey.cols) + "x" + std::to_string(grey.rows) +
                     ", the rig's sensor " + std::to_string(rig.camera.width_px) + "x" +
                     std::to_string(rig.camera.height_px));
  }
  const cv::Ptr<cv::aruco::Dictionary> dict =
      cv::aruco::getPredefinedDictionary(object.dictionary_id);
  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;  // refined below
  std::map<int, const ObjectMarker*> by_id;
  for (const auto& m : object.markers) by_id[m.marker_id] = &m;

  FrameDetection out;
  out.observations.frame_index = frame_index;
  for (View v : {View::kFront, View::kProfile}) {
    const ViewRegion& r = rig.Region(v);
    const bool mirrored = v == View::kProfile;
    cv::Mat roi = grey(cv::Rect(r.x, r.y, r.width, r.height)).clone();
    if (mirrored) cv::flip(roi, roi, 1);
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(roi, dict, corners, ids, params);
    for (size_t i = 0; i < ids.size(); ++i) {
      auto it = by_id.find(ids[i]);
      if (it == by_id.end()) continue;  // a marker of the dictionary not on this object
      double shortest = 1e300, longest = 0;
      for (int c = 0; c < 4; ++c) {
        const double len = cv::norm(corners[i][static_cast<size_t>(c)] -
                                    corners[i][static_cast<size_t>((c + 1) % 4)]);
        shortest = std::min(shortest, len);
        longest = std::max(longest, len);
      }
      // A marker seen very obliquely has edges a few pixels apart: its corners are poorly
      // located; drop it rather than bias the fit.
      if (shortest < 0.6 * longest || shortest < 16) {
        for (int c = 0; c < 4; ++c) {
          out.rejected.push_back({frame_index, v,
                                  it->second->corner_point_ids[static_cast<size_t>(c)],
                                  "marker " + std::to_string(ids[i]) + ": seen too obliquely"});
        }
        continue;
      }
      RegionMap map;
      map.region = &r;
      map.mirrored = mirrored;
      map.lens = lens;
      if (!RefineMarkerCorners(roi, corners[i], map)) {
        for (int c = 0; c < 4; ++c) {
          out.rejected.push_back({frame_index, v,
                                  it->second->corner_point_ids[static_cast<size_t>(c)],
                                  "marker " + std::to_string(ids[i]) +
                                      ": its edges are too short or unclear to refine"});
        }
        continue;
      }
      out.markers_found[static_cast<int>(v)].push_back(ids[i]);
      for (int c = 0; c < 4; ++c) {
        const cv::Point2f& p = corners[i][static_cast<size_t>(c)];
        Eigen::Vector2d px(mirrored ? r.x + (r.width - 1) - p.x : r.x + p.x, r.y + p.y);
        out.observations.views[static_cast<int>(v)].push_back(
            {it->second->corner_point_ids[static_cast<size_t>(c)], px});
      }
    }
  }
  return out;
}

std::vector<Seed> LoadSeeds(const std::filesystem::path& path, const CalibObject& object) {
  const std::string text = ReadFile(path);
  std::istringstream in(text);
  std::string raw;
  int line = 0;
  std::vector<Seed> out;
  while (std::getline(in, raw)) {
    ++line;
    const std::string s = raw.substr(0, raw.find('#'));
    std::istringstream ls(s);
    std::string key, view;
    if (!(ls >> key)) continue;
    Seed seed;
    double x = 0, y = 0;
    const std::string where = path.string() + ":" + std::to_string(line) + ": ";
    if (key != "seed" || !(ls >> seed.frame_index >> view >> seed.point_id >> x >> y)) {
      throw InputError(where + "expected 'seed <frame> <front|profile> <point_id> <x> <y>'");
    }
    if (!ParseView(view, seed.view)) {
      throw InputError(where + "unknown view '" + view + "' (front or profile)");
    }
    if (!object.points_mm.count(seed.point_id)) {
      throw InputError(where + "point " + std::to_string(seed.point_id) +
                       " is not in the calibration object");
    }
    seed.pixel_px = Eigen::Vector2d(x, y);
    out.push_back(seed);
  }
  return out;
}

std::optional<Eigen::Vector2d> DotCentroid(const cv::Mat& grey, const Eigen::Vector2d& guess,
                                           int radius_px, double expected_radius_px,
                                           const ViewRegion& region, std::string* why) {
  auto fail = [&](const std::string& w) -> std::optional<Eigen::Vector2d> {
    if (why) *why = w;
    return std::nullopt;
  };
  const int cx = static_cast<int>(std::lround(guess.x())),
            cy = static_cast<int>(std::lround(guess.y()));
  const int x0 = cx - radius_px, y0 = cy - radius_px, size = 2 * radius_px + 1;
  if (x0 < region.x || y0 < region.y || x0 + size > region.x + region.width ||
      y0 + size > region.y + region.height) {
    return fail("too close to the edge of the view");
  }
  cv::Mat win;
  grey(cv::Rect(x0, y0, size, size)).convertTo(win, CV_64F);
  double lo = 0, hi = 0;
  cv::minMaxLoc(win, &lo, &hi);
  // Background: the median of the window's border.
  std::vector<double> border;
  for (int i = 0; i < size; ++i) {
    border.push_back(win.at<double>(0, i));
    border.push_back(win.at<double>(size - 1, i));
    border.push_back(win.at<double>(i, 0));
    border.push_back(win.at<double>(i, size - 1));
  }
  std::nth_element(border.begin(), border.begin() + border.size() / 2, border.end());
  const double bg = border[border.size() / 2];
  if (bg - lo < 40) return fail("no dark dot near the prediction");
  const double thr = 0.5 * (bg + lo);
  cv::Mat mask = win < thr;
  cv::Mat labels;
  const int n = cv::connectedComponents(mask, labels, 8, CV_32S);
  // The component nearest the centre of the window.
  int best = -1;
  double best_d = 1e300;
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const int l = labels.at<int>(y, x);
      if (l == 0) continue;
      const double d = std::hypot(x - radius_px, y - radius_px);
      if (d < best_d) {
        best_d = d;
        best = l;
      }
    }
  }
  if (best < 1 || n < 2) return fail("no dark dot near the prediction");
  // The blob grown by 2 px (to include its anti-aliased edge), weights bg - I.
  cv::Mat blob = labels == best;
  cv::Mat grown;
  cv::dilate(blob, grown, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  double sw = 0, sx = 0, sy = 0;
  int area = 0;
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      if (blob.at<uint8_t>(y, x)) ++area;
      if (!grown.at<uint8_t>(y, x)) continue;
      if (x == 0 || y == 0 || x == size - 1 || y == size - 1) {
        return fail("the dot touches the search window (not isolated)");
      }
      if (labels.at<int>(y, x) != 0 && labels.at<int>(y, x) != best) {
        return fail("another dark blob touches the dot (ambiguous)");
      }
      const double w = std::max(0.0, bg - win.at<double>(y, x));
      sw += w;
      sx += w * x;
      sy += w * y;
    }
  }
  const double expected_area = 3.14159 * expected_radius_px * expected_radius_px;
  if (area < 0.25 * expected_area || area > 3.0 * expected_area) {
    return fail("blob of " + std::to_string(area) + " px, expected about " +
                std::to_string(static_cast<int>(expected_area)));
  }
  if (sw <= 0) return fail("no contrast");
  return Eigen::Vector2d(x0 + sx / sw, y0 + sy / sw);
}

FrameDetection DetectDotsFrame(
    const cv::Mat& image, const MirrorRig& rig, const CalibObject& object, int frame_index,
    const std::vector<Seed>& seeds,
    const std::array<std::optional<Eigen::Matrix<double, 3, 4>>, 2>& previous,
    const DotOptions& options) {
  ARTIFACE_CHECK(object.detection == DetectionKind::kDots);
  const cv::Mat grey = ToGrey(image);
  FrameDetection out;
  out.observations.frame_index = frame_index;
  for (View v : {View::kFront, View::kProfile}) {
    const int vi = static_cast<int>(v);
    const ViewRegion& region = rig.Region(v);
    const std::string what =
        std::string(ViewName(v)) + " view, frame " + std::to_string(frame_index);
    // 1. Seeds, snapped to their dots.
    std::vector<Eigen::Vector3d> pts;
    std::vector<Eigen::Vector2d> px;
    std::vector<int> ids;
    for (const Seed& s : seeds) {
      if (s.frame_index != frame_index || s.view != v) continue;
      const auto c = DotCentroid(grey, s.pixel_px, 12, 4, region);
      pts.push_back(object.Point(s.point_id));
      px.push_back(c ? *c : s.pixel_px);
      ids.push_back(s.point_id);
    }
    std::optional<Eigen::Matrix<double, 3, 4>> p;
    if (pts.size() >= 6) {
      p = SolveDlt(pts, px, what + " (seeds)").projection;
    } else if (previous[vi]) {
      p = previous[vi];
    } else {
      out.rejected.push_back({frame_index, v, -1,
                              "only " + std::to_string(pts.size()) +
                                  " seeds and no previous frame: at least 6 seeds are needed"});
      continue;
    }
    // 2. Predict, snap, refit.
    std::map<int, Eigen::Vector2d> found;
    std::map<int, std::string> why_not;
    for (int round = 0; round < options.rounds; ++round) {
      found.clear();
      why_not.clear();
      for (const auto& [id, x] : object.points_mm) {
        const Eigen::Vector3d q = *p * x.homogeneous();
        if (q.z() <= 0) continue;
        const Eigen::Vector2d pred = q.hnormalized();
        if (!region.Contains(pred)) continue;
        // Expected radius of the dot's image: the DLT's local scale.
        double scale = 0;
        for (int a = 0; a < 3; ++a) {
          Eigen::Vector3d dx = Eigen::Vector3d::Zero();
          dx(a) = 0.5 * object.dot_diameter_mm;
          scale = std::max(scale, (((*p) * (x + dx).homogeneous()).hnormalized() - pred).norm());
        }
        const int win = std::max(5, static_cast<int>(std::ceil(2.2 * scale)) + 3);
        std::string why;
        const auto c = DotCentroid(grey, pred, win, 0.8 * scale, region, &why);
        if (c) {
          found[id] = *c;
        } else {
          why_not[id] = why;
        }
      }
      std::vector<Eigen::Vector3d> fp;
      std::vector<Eigen::Vector2d> fx;
      for (const auto& [id, c] : found) {
        fp.push_back(object.Point(id));
        fx.push_back(c);
      }
      if (fp.size() < 6) break;
      try {
        p = SolveDlt(fp, fx, what).projection;
      } catch (const InputError&) {
        break;
      }
    }
    // 3. Reject dots far from the refitted DLT (wrong blob, damaged dot). The DLT has no
    //    distortion, so the tolerance is loose; the calibration rejects finer outliers.
    for (const auto& [id, c] : found) {
      const Eigen::Vector2d pred = (*p * object.Point(id).homogeneous()).hnormalized();
      if ((pred - c).norm() > options.max_residual_px) {
        char buf[96];
        std::snprintf(buf, sizeof buf, "%.2f px from the DLT prediction", (pred - c).norm());
        out.rejected.push_back({frame_index, v, id, buf});
        continue;
      }
      out.observations.views[vi].push_back({id, c});
    }
    for (const auto& [id, w] : why_not) out.rejected.push_back({frame_index, v, id, w});
    out.dlt[vi] = p;
  }
  return out;
}

SequenceDetector::SequenceDetector(const MirrorRig& rig, const CalibObject& object,
                                   std::vector<Seed> seeds)
    : rig_(rig), object_(object), seeds_(std::move(seeds)) {}

void SequenceDetector::Add(const cv::Mat& image, int frame_index) {
  ++frames_added_;
  FrameDetection d;
  if (object_.detection == DetectionKind::kAruco) {
    d = DetectArucoFrame(image, rig_, object_, frame_index);
    images_.emplace_back(frame_index, ToGrey(image).clone());
  } else {
    std::vector<Seed> mine;
    for (const Seed& s : seeds_) {
      if (s.frame_index == frame_index) mine.push_back(s);
    }
    d = DetectDotsFrame(image, rig_, object_, frame_index, mine, previous_);
    for (int v = 0; v < 2; ++v) {
      if (d.dlt[v]) previous_[v] = d.dlt[v];
    }
  }
  for (int v = 0; v < 2; ++v) {
    markers_seen_[v].insert(markers_seen_[v].end(), d.markers_found[v].begin(),
                            d.markers_found[v].end());
  }
  rejected_.insert(rejected_.end(), d.rejected.begin(), d.rejected.end());
  frames_.push_back(std::move(d.observations));
}

void SequenceDetector::RedetectWithLens(const Intrinsics& lens) {
  if (object_.detection != DetectionKind::kAruco) return;
  frames_.clear();
  rejected_.clear();
  markers_seen_ = {};
  for (const auto& [index, grey] : images_) {
    FrameDetection d = DetectArucoFrame(grey, rig_, object_, index, &lens);
    for (int v = 0; v < 2; ++v) {
      markers_seen_[v].insert(markers_seen_[v].end(), d.markers_found[v].begin(),
                              d.markers_found[v].end());
    }
    rejected_.insert(rejected_.end(), d.rejected.begin(), d.rejected.end());
    frames_.push_back(std::move(d.observations));
  }
}

int SequenceDetector::CorrectDotsWithModel(const CalibrationResult& calibration) {
  if (object_.detection != DetectionKind::kDots) return 0;
  if (first_pass_.empty()) first_pass_ = frames_;
  frames_ = first_pass_;
  const ModelFit& fit = calibration.Used();
  std::map<int, size_t> pose_of;
  for (size_t i = 0; i < fit.frame_indices.size(); ++i) pose_of[fit.frame_indices[i]] = i;
  const std::map<int, Eigen::Vector3d> normals = DotNormals(object_);
  const double radius = 0.5 * object_.dot_diameter_mm;
  int corrected = 0;
  for (FrameObservations& f : frames_) {
    auto pose = pose_of.find(f.frame_index);
    if (pose == pose_of.end()) continue;
    const Rigid3& cam_from_object = fit.cam_from_object[pose->second];
    for (int v = 0; v < 2; ++v) {
      for (PointObservation& o : f.views[v]) {
        const Eigen::Vector3d centre = cam_from_object * object_.Point(o.point_id);
        auto n = normals.find(o.point_id);
        const Eigen::Vector3d normal = n == normals.end()
                                           ? Eigen::Vector3d::Zero()  // facing the camera
                                           : Eigen::Vector3d(cam_from_object.rotation * n->second);
        const auto bias = DotCentroidBias(fit.cameras[v], centre, normal, radius);
        if (!bias) continue;
        o.pixel_px -= *bias;
        ++corrected;
      }
    }
  }
  return corrected;
}

CalibrationResult CalibrateSequence(SequenceDetector& detector, const CalibObject& object,
                                    const Intrinsics& sensor, const CalibrationOptions& options,
                                    std::vector<FrameObservations>* frames_used,
                                    const std::function<void(const std::string&)>& stage) {
  auto tell = [&](const std::string& what) {
    if (stage) stage(what);
  };
  tell("calibrate");
  CalibrationResult result = Calibrate(object, sensor, detector.Finish(), options);
  if (object.detection == DetectionKind::kAruco) {
    tell("second pass: markers detected again with the calibrated lens");
    detector.RedetectWithLens(result.camera);
  } else {
    const int n = detector.CorrectDotsWithModel(result);
    tell("second pass: " + std::to_string(n) +
         " dot centroids corrected by their predicted images");
  }
  std::vector<FrameObservations> frames = detector.Finish();
  result = Calibrate(object, sensor, frames, options);
  if (frames_used) *frames_used = std::move(frames);
  return result;
}

std::vector<int> SequenceDetector::MarkersNeverFound(View view) const {
  std::vector<int> out;
  const auto& seen = markers_seen_[static_cast<int>(view)];
  for (const auto& m : object_.markers) {
    if (std::find(seen.begin(), seen.end(), m.marker_id) == seen.end()) out.push_back(m.marker_id);
  }
  return out;
}

std::vector<FrameObservations> SequenceDetector::Finish() const {
  if (frames_added_ == 0) throw InputError("no frames to calibrate from");
  for (View v : {View::kFront, View::kProfile}) {
    size_t best = 0;
    for (const auto& f : frames_) best = std::max(best, f.views[static_cast<int>(v)].size());
    if (best >= 6) continue;
    std::string msg = std::string(ViewName(v)) + " view: ";
    if (object_.detection == DetectionKind::kAruco) {
      const std::vector<int> missing = MarkersNeverFound(v);
      msg += "markers not found: ";
      if (missing.size() == object_.markers.size()) {
        msg += "none of the object's " + std::to_string(object_.markers.size()) + " markers (" +
               object_.dictionary_name + " ids";
      } else {
        msg += "markers never found (" + object_.dictionary_name + " ids";
      }
      for (int id : missing) msg += " " + std::to_string(id);
      msg += ") in any of " + std::to_string(frames_added_) +
             " frames; no frame has the 6 points a view needs (is the dictionary right, the "
             "view region right, the object in view and in focus?)";
    } else {
      msg += "at most " + std::to_string(best) + " dots found in any of " +
             std::to_string(frames_added_) +
             " frames; a view needs 6 (give at least 6 seeds per view in the first frame)";
      for (const auto& r : rejected_) {
        if (r.view == v && r.point_id < 0) {
          msg += "; frame " + std::to_string(r.frame_index) + ": " + r.reason;
          break;
        }
      }
    }
    throw InputError(msg);
  }
  return frames_;
}

}  // namespace artiface::calib
