#include "tracking/beads.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <type_traits>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "tracking/normal.h"
#include "tracking/sphere_table.h"
#include "util/error.h"

namespace artiface::tracking {
namespace {

// An orthonormal basis of the plane orthogonal to the bead's colour direction.
struct ChromaBasis {
  Eigen::Vector3d e1, e2;
};

ChromaBasis BasisOrthogonalTo(const cv::Vec3d& colour) {
  Eigen::Vector3d w(colour[0], colour[1], colour[2]);
  ARTIFACE_CHECK(w.norm() > 1e-9);
  w.normalize();
  Eigen::Vector3d a = Eigen::Vector3d::UnitX();
  if (std::abs(w.x()) > 0.6) a = Eigen::Vector3d::UnitY();
  ChromaBasis b;
  b.e1 = (a - a.dot(w) * w).normalized();
  b.e2 = w.cross(b.e1);
  return b;
}

// The search window around the prediction, or an empty rectangle if it leaves the region.
cv::Rect SearchWindow(const cv::Mat& bgr, const BeadPrior& prior, double half_px) {
  const int x0 = static_cast<int>(std::floor(prior.predicted_px.x() - half_px));
  const int y0 = static_cast<int>(std::floor(prior.predicted_px.y() - half_px));
  const int x1 = static_cast<int>(std::ceil(prior.predicted_px.x() + half_px));
  const int y1 = static_cast<int>(std::ceil(prior.predicted_px.y() + half_px));
  const cv::Rect w(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
  cv::Rect region = prior.region.area() > 0 ? prior.region : cv::Rect(0, 0, bgr.cols, bgr.rows);
  region &= cv::Rect(0, 0, bgr.cols, bgr.rows);
  if ((w & region) != w) return {};
  return w;
}

double Median(std::vector<double>& v) {
  ARTIFACE_CHECK(!v.empty());
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// A pixel's chroma `q` against the segment from the bead's chroma (none) to a background's
// `bg`: how far along it and how far off it (grey levels; both 0 for a background without
// chroma). A pixel of the bead's edge mixes the two, so it lies on the segment.
struct SegmentPosition {
  double along = 0, across = 0;
};
SegmentPosition AgainstChromaSegment(const Eigen::Vector2d& q, const Eigen::Vector2d& bg) {
  const double level = bg.norm();
  if (!(level > 1e-6)) return {};
  return {q.dot(bg) / level, std::abs(q.x() * bg.y() - q.y() * bg.x()) / level};
}
// Within `gate` of the segment of length `level`: bead, background or a mix, not another
// object (the painted lips, another bead's highlight).
bool OnChromaSegment(const SegmentPosition& s, double level, double gate) {
  return s.across <= gate && s.along <= level + gate && s.along >= -gate;
}

// The window's pixels projected on the chroma basis: two channels, row-major.
struct ChromaPatch {
  cv::Rect window;
  std::vector<float> q1, q2;
  float At1(int x, int y) const { return q1[static_cast<size_t>(y * window.width + x)]; }
  float At2(int x, int y) const { return q2[static_cast<size_t>(y * window.width + x)]; }
};

ChromaPatch ProjectPatch(const cv::Mat& bgr, const cv::Rect& window, const ChromaBasis& basis) {
  ChromaPatch p;
  p.window = window;
  const size_t n = static_cast<size_t>(window.area());
  p.q1.resize(n);
  p.q2.resize(n);
  const float a0 = static_cast<float>(basis.e1.x()), a1 = static_cast<float>(basis.e1.y()),
              a2 = static_cast<float>(basis.e1.z());
  const float b0 = static_cast<float>(basis.e2.x()), b1 = static_cast<float>(basis.e2.y()),
              b2 = static_cast<float>(basis.e2.z());
  for (int y = 0; y < window.height; ++y) {
    const uchar* row = bgr.ptr<uchar>(window.y + y) + 3 * window.x;
    float* o1 = p.q1.data() + static_cast<size_t>(y * window.width);
    float* o2 = p.q2.data() + static_cast<size_t>(y * window.width);
    for (int x = 0; x < window.width; ++x) {
      const float c0 = row[3 * x], c1 = row[3 * x + 1], c2 = row[3 * x + 2];
      o1[x] = a0 * c0 + a1 * c1 + a2 * c2;
      o2[x] = b0 * c0 + b1 * c1 + b2 * c2;
    }
  }
  return p;
}

// The local background's brightness under and around a bead, in the search window's
// coordinates: a quadratic surface about `origin` (curvature zero: a plane), plus the level of
// the splint's bars where they cover it.
struct BrightnessBackground {
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  double level = 0;
  Eigen::Vector2d gradient = Eigen::Vector2d::Zero();
  Eigen::Vector3d curvature = Eigen::Vector3d::Zero();  // the xx, xy and yy terms
  double bar_level = 0;
  double At(const Eigen::Vector2d& p) const {
    const Eigen::Vector2d d = p - origin;
    return level + gradient.dot(d) + curvature.x() * d.x() * d.x() + curvature.y() * d.x() * d.y() +
           curvature.z() * d.y() * d.y();
  }
};

// The brightness of a Lambertian sphere with ambient light seen over the local background
// (BrightnessBackground), rendered per pixel by supersampling the silhouette and blurred by the
// optics: the fallback where the background has too little chroma (dark skin, the dark backdrop at
// the face's outline). Fitted by Levenberg-Marquardt for the centre, the radius, the ambient level,
// the light vector and the highlight's strength (Blinn-Phong, a fixed exponent).
struct SphereFit {
  bool ok = false;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // window coordinates
  bool front_lit = false;     // the fitted light is on the camera's side of the bead
  ShadedSphereParams params;  // its radius, levels, light and RMS residual
};

SphereFit FitShadedSphere(const cv::Mat& bgr, const cv::Rect& window, const Eigen::Vector3d& wdir,
                          const BrightnessBackground& background, const Eigen::Vector2d& start,
                          double r0, double blur_sigma_px, double specular_exponent, int iterations,
                          const std::optional<Eigen::Vector3d>& known_light = std::nullopt,
                          const std::optional<ShadedSphereParams>& warm = std::nullopt,
                          double warm_rms_ratio = 1.25,
                          const std::optional<Eigen::Vector2d>& warm_centre = std::nullopt,
                          double second_start_rms = 0.02,
                          const std::vector<float>* bar_cover = nullptr) {
  SphereFit fit;
  const int half = static_cast<int>(std::ceil(r0 + 3));
  const int bx0 = static_cast<int>(std::lround(start.x())) - half;
  const int by0 = static_cast<int>(std::lround(start.y())) - half;
  const int side = 2 * half + 1;
  if (bx0 < 0 || by0 < 0 || bx0 + side > window.width || by0 + side > window.height) return fit;
  const size_t area = static_cast<size_t>(side * side);
  auto at = [side](int y, int x) { return static_cast<size_t>(y * side + x); };
  // The fit's planes, kept per thread from one fit to the next: sized, not cleared (every value
  // read is written first in each fit), which saves their allocation and zeroing, some 50 KB a
  // fit.
  struct Scratch {
    std::vector<double> data, bg, sharp, tmp, model_cur, model_try, model_fd;
    std::vector<size_t> pix;
  };
  thread_local Scratch scratch;
  std::vector<double>& data = scratch.data;
  std::vector<double>& bg = scratch.bg;
  data.resize(area);
  bg.resize(area);
  for (int y = 0; y < side; ++y) {
    const uchar* row = bgr.ptr<uchar>(window.y + by0 + y) + 3 * (window.x + bx0);
    for (int x = 0; x < side; ++x) {
      data[at(y, x)] =
          wdir.x() * row[3 * x] + wdir.y() * row[3 * x + 1] + wdir.z() * row[3 * x + 2];
      bg[at(y, x)] = background.At(Eigen::Vector2d(bx0 + x, by0 + y));
      if (bar_cover)
        bg[at(y, x)] += background.bar_level *
                        (*bar_cover)[static_cast<size_t>((by0 + y) * window.width + bx0 + x)];
    }
  }
  // The blur kernel (separable, radius 2).
  double kernel[5];
  double ksum = 0;
  for (int k = -2; k <= 2; ++k) {
    kernel[k + 2] =
        blur_sigma_px > 0 ? std::exp(-0.5 * k * k / (blur_sigma_px * blur_sigma_px)) : (k == 0);
    ksum += kernel[k + 2];
  }
  for (double& k : kernel) k /= ksum;
  constexpr int kSs = 4;
  const double saturation = 255.0 * wdir.sum();
  // Parameters: cx, cy (box coordinates), r, f0, Lx, Ly, Lz, the highlight's strength.
  using Vec8 = Eigen::Matrix<double, 8, 1>;
  using Mat8 = Eigen::Matrix<double, 8, 8>;
  constexpr int kParams = 8;
  // With a known lamp direction, p(4) is the light's strength along it; the radius, p(5) and
  // p(6) are held.
  bool active[kParams];
  for (int k = 0; k < kParams; ++k) active[k] = !(known_light && (k == 2 || k == 5 || k == 6));
  // The model is linear in the ambient level, the highlight's strength and, with a known lamp,
  // the light's strength (below saturation): their Jacobian columns are rendered in the same
  // pass as the model, as planes beside it. Only the centre, the radius and a free light's
  // direction need a render each (forward differences): with a known lamp, 2 renders per
  // iteration instead of 5. A model is box-sized planes: the blurred value (plane 0), then
  // the derivatives in f0, the light's strength and the highlight's (planes 1-3).
  // With a known lamp (and a positive strength along it), the model comes from the pixel
  // integrals tabulated for that lamp and the held radius (ShadedSphereTable), which give its
  // derivatives in the centre too: planes 4 and 5, so that no column needs a render of its own.
  constexpr int kPlanes = 6;
  constexpr int kPlaneOf[kParams] = {4, 5, 0, 1, 2, 0, 0, 3};  // 0: not a plane
  const ShadedSphereTable* table =
      known_light ? &CachedShadedSphereTable(*known_light, r0, specular_exponent) : nullptr;
  // The table's radius is within 0.25 % of r0: its offsets are scaled by their ratio, so that
  // the sphere rendered has the radius r0 (the shading scales with the offset exactly, the
  // silhouette's ramp and the pixel's footprint to first order). Unscaled, the 0.25 % moved the
  // five measures of the 34-item session systematically (LipTop 0.043 -> 0.052 mm RMS).
  const double table_scale = table ? table->radius_px() / r0 : 1.0;
  auto tabulated = [&](const Vec8& p) { return table != nullptr && p(4) > 0; };
  std::vector<double>& sharp = scratch.sharp;
  std::vector<double>& tmp = scratch.tmp;
  std::vector<double>& model_cur = scratch.model_cur;
  std::vector<double>& model_try = scratch.model_try;
  std::vector<double>& model_fd = scratch.model_fd;
  for (std::vector<double>* v : {&sharp, &tmp, &model_cur, &model_try})
    v->resize(static_cast<size_t>(kPlanes) * area);
  model_fd.resize(area);
  // Whether column k is rendered as a plane at p (else differenced). (A negative strength
  // would turn the light, and the highlight with it.)
  auto linear = [&](int k, const Vec8& p) {
    return k == 3 || k == 7 || (known_light && k == 4 && p(4) > 0) || (k < 2 && tabulated(p));
  };
  // The residual pixels: the edge band, without the highlight's core or the box's border.
  std::vector<size_t>& pix = scratch.pix;
  pix.clear();
  const Eigen::Vector2d c0 = start - Eigen::Vector2d(bx0, by0);
  for (int y = 2; y < side - 2; ++y)
    for (int x = 2; x < side - 2; ++x) {
      const double ddx = x - c0.x(), ddy = y - c0.y();
      if (std::sqrt(ddx * ddx + ddy * ddy) <= r0 + 1.8) pix.push_back(at(y, x));
    }
  // The shading of one render: the light, its Blinn-Phong half vector, the ambient level and
  // the highlight's strength.
  struct Shading {
    Eigen::Vector3d light, half_vec;
    double f0 = 0, ks = 0;
  };
  auto shading_of = [&](const Vec8& p) {
    Shading sh;
    sh.light =
        known_light ? Eigen::Vector3d(p(4) * *known_light) : Eigen::Vector3d(p(4), p(5), p(6));
    sh.half_vec = (sh.light.normalized() + Eigen::Vector3d(0, 0, -1)).normalized();
    sh.f0 = p(3);
    sh.ks = p(7);
    return sh;
  };
  // Renders the sharp (unblurred) model for one outline (centre, radius) and `num` shadings
  // in one pass (the outline's coverage and normals are shared): shading s's value in plane
  // s; with `kWithPlanes` (one shading), the derivative planes 1-3 beside it.
  auto render_sharp = [&](double cx, double cy, double r, const Shading* shadings, int num,
                          auto with_planes) {
    constexpr bool kWithPlanes = decltype(with_planes)::value;
    constexpr int kMaxShadings = 3;
    using A4 = Eigen::Array4d;
    static_assert(kSs == 4);
    const A4 kSubOffsets = A4(0.5, 1.5, 2.5, 3.5) / kSs;  // (i + 0.5) / kSs
    const double r_out2 = (r + 0.5 / kSs) * (r + 0.5 / kSs);
    // (With a margin, so that the ramp gives exactly 1 inside it.)
    const double r_in = std::max(0.0, r - 0.5 / kSs - 1e-9), r_in2 = r_in * r_in;
    const double inv_r = 1.0 / r, inv_r2 = inv_r * inv_r;
    for (int y = 0; y < side; ++y)
      for (int x = 0; x < side; ++x) {
        const size_t o = at(y, x);
        // A pixel whose sub-samples are all beyond the silhouette's ramp is background.
        const double gx = std::max(0.0, std::abs(x - cx) - 0.5 + 0.5 / kSs);
        const double gy = std::max(0.0, std::abs(y - cy) - 0.5 + 0.5 / kSs);
        if (gx * gx + gy * gy >= r_out2) {
          for (int s = 0; s < num; ++s) sharp[s * area + o] = std::min(saturation, bg[o]);
          if constexpr (kWithPlanes) {
            for (int k = 1; k < kPlanes; ++k) sharp[k * area + o] = 0;
          }
          continue;
        }
        // Per lane, summed over the rows of sub-samples (then across the lanes): the shares,
        // the shaded shares and the light's and the highlight's derivative terms.
        A4 cover_v = A4::Zero(), acc_v[kMaxShadings] = {A4::Zero(), A4::Zero(), A4::Zero()};
        A4 light_v = A4::Zero(), spec_v = A4::Zero();
        // A row of sub-samples at a time (kSs = 4 lanes). Each sub-sample covers a cell of
        // side 1/kSs: its share inside the silhouette is ramped linearly across the cell, so
        // that the model is continuous in the centre and the radius (a binary test would make
        // it piecewise constant, and its numeric derivatives zero or spikes). A sub-sample
        // beyond the ramp has no share (it adds zero), one inside its inner edge a share of
        // 1.
        const A4 dx = ((x - 0.5) + kSubOffsets) - cx;
        const A4 dx2 = dx.square(), nx = dx * inv_r;
        // A pixel whose sub-samples are all inside the ramp's inner edge has shares of 1 (as
        // the ramp gives them there: the inner edge's margin), without the ramp's square roots.
        const double hx = std::abs(x - cx) + 0.5 - 0.5 / kSs,
                     hy = std::abs(y - cy) + 0.5 - 0.5 / kSs;
        const bool inside = hx * hx + hy * hy <= r_in2;
        for (int j = 0; j < kSs; ++j) {
          const double dy = y - 0.5 + (j + 0.5) / kSs - cy;
          const A4 dist2 = dx2 + dy * dy;
          // (The ramp is 0 beyond r_out and 1 within r_in by itself.)
          const A4 w = inside ? A4::Ones() : SilhouetteShare(dist2, r, kSs);
          const A4 nz = SphereNormalZ(dist2, inv_r2);
          const double ny = dy * inv_r;
          for (int s = 0; s < num; ++s) {
            const Shading& sh = shadings[s];
            const A4 lambert = (sh.light.x() * nx + sh.light.y() * ny) + sh.light.z() * nz;
            const A4 spec =
                Highlight((sh.half_vec.x() * nx + sh.half_vec.y() * ny) + sh.half_vec.z() * nz,
                          specular_exponent);
            acc_v[s] += w * ((sh.f0 + lambert.max(0.0)) + sh.ks * spec);
            if constexpr (kWithPlanes) {
              if (known_light) {
                const A4 lit =
                    (known_light->x() * nx + known_light->y() * ny) + known_light->z() * nz;
                // (Where this plane is used the light's strength is positive, so that the
                // Lambertian term is lit exactly where `lit` is: no select, see above.)
                light_v += w * lit.max(0.0);
              }
              spec_v += w * spec;
            }
          }
          cover_v += w;
        }
        const double cover = cover_v.sum();
        const double a = cover / (kSs * kSs);
        for (int s = 0; s < num; ++s) {
          // The sensor saturates (a white highlight clips at 255 in every channel).
          const double acc = acc_v[s].sum();
          const double v = (1 - a) * bg[o] + (cover > 0 ? a * acc / cover : 0.0);
          const bool clipped = v > saturation;
          sharp[s * area + o] = clipped ? saturation : v;
          if constexpr (kWithPlanes) {
            sharp[1 * area + o] = clipped ? 0.0 : a;
            sharp[2 * area + o] = clipped ? 0.0 : light_v.sum() / (kSs * kSs);
            sharp[3 * area + o] = clipped ? 0.0 : spec_v.sum() / (kSs * kSs);
          }
        }
      }
  };
  // Blurs sharp plane k into out (a box-sized plane), at the residual pixels only (the only
  // ones read): the horizontal pass on the columns they need, the vertical at them. (They
  // are 2 px inside the box, so neither pass reaches past its border.)
  auto blur_plane = [&](int k, double* out) {
    const double* sp = sharp.data() + k * area;
    double* tp = tmp.data() + k * area;
    for (int y = 0; y < side; ++y)
      for (int x = 2; x < side - 2; ++x) {
        const double* q = sp + at(y, x);
        tp[at(y, x)] = kernel[0] * q[-2] + kernel[1] * q[-1] + kernel[2] * q[0] + kernel[3] * q[1] +
                       kernel[4] * q[2];
      }
    for (const size_t o : pix) {
      const double* q = tp + o;
      const ptrdiff_t st = side;
      out[o] = kernel[0] * q[-2 * st] + kernel[1] * q[-st] + kernel[2] * q[0] + kernel[3] * q[st] +
               kernel[4] * q[2 * st];
    }
  };
  // The model from the table: per pixel, (1 - covered) of the background, the ambient level on
  // the covered share, the lamp's strength on the lit share and the highlight's on its share;
  // with `kWithPlanes`, those shares and the model's derivatives in the centre (planes 1-5).
  auto render_table = [&](const Vec8& p, std::vector<double>& model, auto with_planes) {
    constexpr bool kWithPlanes = decltype(with_planes)::value;
    const double f0 = p(3), strength = p(4), ks = p(7);
    const double extent = table->extent_px();
    for (int y = 0; y < side; ++y)
      for (int x = 0; x < side; ++x) {
        const size_t o = at(y, x);
        const double ux = (x - p(0)) * table_scale, uy = (y - p(1)) * table_scale;
        if (!(std::abs(ux) < extent && std::abs(uy) < extent)) {
          // Beyond the table (all its integrals zero): the background alone.
          sharp[o] = std::min(saturation, bg[o]);
          if constexpr (kWithPlanes) {
            for (int k = 1; k < kPlanes; ++k) sharp[k * area + o] = 0;
          }
          continue;
        }
        double t[3], tx[3], ty[3];
        table->Sample(ux, uy, t, tx, ty);
        const double v = (1 - t[0]) * bg[o] + f0 * t[0] + strength * t[1] + ks * t[2];
        const bool clipped = v > saturation;
        sharp[o] = clipped ? saturation : v;
        if constexpr (kWithPlanes) {
          const double k = clipped ? 0.0 : 1.0;
          sharp[1 * area + o] = k * t[0];
          sharp[2 * area + o] = k * t[1];
          sharp[3 * area + o] = k * t[2];
          // d/dcx = -table_scale d/dux.
          const double kd = k * table_scale;
          sharp[4 * area + o] = -kd * ((f0 - bg[o]) * tx[0] + strength * tx[1] + ks * tx[2]);
          sharp[5 * area + o] = -kd * ((f0 - bg[o]) * ty[0] + strength * ty[1] + ks * ty[2]);
        }
      }
    for (int k = 0; k < (kWithPlanes ? kPlanes : 1); ++k) blur_plane(k, model.data() + k * area);
  };
  auto render = [&](const Vec8& p, std::vector<double>& model, auto with_planes) {
    constexpr bool kWithPlanes = decltype(with_planes)::value;
    if (tabulated(p)) {
      render_table(p, model, with_planes);
      return;
    }
    const Shading sh = shading_of(p);
    render_sharp(p(0), p(1), std::max(0.3, p(2)), &sh, 1, with_planes);
    for (int k = 0; k < (kWithPlanes ? 4 : 1); ++k) {
      if (k == 2 && !linear(4, p)) continue;  // no plane for the light's strength
      blur_plane(k, model.data() + k * area);
    }
  };
  const int n = static_cast<int>(pix.size());
  if (n < 12) return fit;
  auto residuals = [&](const std::vector<double>& model, Eigen::VectorXd& res) {
    res.resize(n);
    for (int i = 0; i < n; ++i) res(i) = data[pix[i]] - model[pix[i]];
  };
  // Start: the ambient level at a third of the core's brightness above zero, the light
  // toward the camera.
  double core = 0;
  int n_core = 0;
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x)
      if (std::sqrt((x - c0.x()) * (x - c0.x()) + (y - c0.y()) * (y - c0.y())) < 0.6 * r0) {
        core += data[at(y, x)];
        ++n_core;
      }
  core = n_core > 0 ? core / n_core : background.At(start) + 60;
  // Two starts for the light's direction (the fit has local minima in it); the best wins.
  // (Only views lit from the camera's side come here: the light starts toward the camera.)
  const Eigen::Vector3d starts[] = {{0, 0, -0.65}, {-0.35, -0.35, -0.5}};
  Vec8 best_p = Vec8::Zero();
  double best_cost = std::numeric_limits<double>::infinity();
  const int num_starts = known_light ? 1 : 2;
  Eigen::Matrix<double, Eigen::Dynamic, kParams> jac(n, kParams);
  Eigen::VectorXd res0(n), res1(n);
  // One Levenberg-Marquardt run from `p`; the best run so far is kept.
  auto run = [&](Vec8 p) {
    render(p, model_cur, std::true_type{});
    residuals(model_cur, res0);
    double cost = res0.squaredNorm(), lambda = 1e-2;
    for (int it = 0; it < iterations; ++it) {
      for (int k = 0; k < kParams; ++k) {
        if (!active[k]) {
          jac.col(k).setZero();
        } else if (linear(k, p)) {
          const double* dp = model_cur.data() + kPlaneOf[k] * area;
          for (int i = 0; i < n; ++i) jac(i, k) = -dp[pix[i]];
        } else if (!known_light && k == 4) {
          // The free light's three components: one outline, three shadings in one pass.
          Shading sh[3];
          double hk[3];
          for (int m = 0; m < 3; ++m) {
            Vec8 q = p;
            hk[m] = 1e-2 * std::max(1.0, std::abs(p(4 + m)));
            q(4 + m) += hk[m];
            sh[m] = shading_of(q);
          }
          render_sharp(p(0), p(1), std::max(0.3, p(2)), sh, 3, std::false_type{});
          for (int m = 0; m < 3; ++m) {
            blur_plane(m, model_fd.data());
            residuals(model_fd, res1);
            jac.col(4 + m) = (res1 - res0) / hk[m];
          }
          k = 6;
        } else {
          Vec8 q = p;
          const double h = k < 3 ? 1e-3 : 1e-2 * std::max(1.0, std::abs(p(k)));
          q(k) += h;
          render(q, model_fd, std::false_type{});
          residuals(model_fd, res1);
          jac.col(k) = (res1 - res0) / h;
        }
      }
      // (Column by column, the held parameters' rows and columns left at zero: Eigen's general
      // product of a matrix of dynamic height with itself cost a few times these dot products.)
      Mat8 jtj = Mat8::Zero();
      Vec8 g = Vec8::Zero();
      for (int a = 0; a < kParams; ++a) {
        if (!active[a]) continue;
        g(a) = jac.col(a).dot(res0);
        for (int b = 0; b <= a; ++b)
          if (active[b]) jtj(a, b) = jtj(b, a) = jac.col(a).dot(jac.col(b));
      }
      bool improved = false;
      for (int tries = 0; tries < 8 && !improved; ++tries) {
        Mat8 a = jtj;
        a.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-9);
        if (known_light) a(5, 5) = a(6, 6) = 1;  // unused: a zero step
        if (known_light) a(2, 2) = 1;
        const Vec8 step = -a.ldlt().solve(g);
        if (!step.allFinite()) break;
        const Vec8 q = p + step;
        render(q, model_try, std::true_type{});
        residuals(model_try, res1);
        const double c1 = res1.squaredNorm();
        if (c1 < cost) {
          p = q;
          res0.swap(res1);
          model_cur.swap(model_try);
          cost = c1;
          lambda = std::max(1e-7, lambda * 0.3);
          improved = true;
          // Converged: the centre (and a free radius) moved by less than a hundredth of a
          // pixel, a quarter of a bead's measured precision; near the minimum the next step
          // is far smaller. Stopping at 3e-3 px instead takes 24 % more renders and gives the
          // tests' and the 34-item session's figures within their last digit (bead 2D
          // 0.0391 against 0.0390 px, bead 3D 0.0462 mm both, identity 12252 against 12254
          // points, none off).
          if (step.head<3>().norm() < 1e-2) it = iterations;
        } else {
          lambda *= 8;
        }
      }
      if (!improved) break;
    }
    if (cost < best_cost) {
      best_cost = cost;
      best_p = p;
    }
  };
  const double contrast = std::max(1.0, std::abs(core - background.At(start)));
  auto rms_of = [&](double cost) { return std::sqrt(cost / n) / contrast; };
  // From the previous frame's fit of this bead: once, and it stands if it fits about as well.
  bool warm_ok = false;
  if (warm && warm->known_lamp == known_light.has_value()) {
    // (The centre from `warm_centre` if given and near the start, e.g. the track's
    // prediction.)
    Eigen::Vector2d cw = c0;
    if (warm_centre && (*warm_centre - start).norm() < 1.0)
      cw = *warm_centre - Eigen::Vector2d(bx0, by0);
    Vec8 p;
    p << cw.x(), cw.y(), known_light ? r0 : warm->radius_px, warm->ambient, warm->light.x(),
        warm->light.y(), warm->light.z(), warm->highlight;
    if (known_light) p.segment<2>(5).setZero();
    run(p);
    warm_ok = rms_of(best_cost) <= warm_rms_ratio * warm->rms;
  }
  for (int si = 0; si < num_starts && !warm_ok; ++si) {
    // The second start only where the first fits poorly: where it fits within a tenth of
    // the residual bound, both starts reach the same minimum (0.008 px apart at most, the
    // same residual to 1e-4, over the 363 fits of the tracker's hidden-bead test take).
    if (si == 1 && rms_of(best_cost) <= second_start_rms) break;
    const Eigen::Vector3d& l0 = starts[si];
    Vec8 p;
    p << c0.x(), c0.y(), r0, 0.35 * core, l0.x() * core, l0.y() * core, l0.z() * core, 50;
    if (known_light) p.segment<3>(4) << 0.8 * core, 0, 0;
    run(p);
  }
  const Vec8 p = best_p;
  const double cost = best_cost;
  fit.centre = p.head<2>() + Eigen::Vector2d(bx0, by0);
  fit.params.radius_px = p(2);
  fit.params.ambient = p(3);
  fit.params.light = p.segment<3>(4);
  fit.params.highlight = p(7);
  fit.params.rms = rms_of(cost);
  fit.params.known_lamp = known_light.has_value();
  fit.ok = (fit.centre - start).norm() < 2.0 && p(2) > 0.3 * r0 && p(2) < 2.5 * r0;
  fit.front_lit = known_light ? known_light->z() < 0 : p(6) < 0;
  return fit;
}
}  // namespace

const char* BeadStatusName(BeadStatus status) {
  switch (status) {
    case BeadStatus::kFound:
      return "found";
    case BeadStatus::kOutside:
      return "outside";
    case BeadStatus::kNoContrast:
      return "no-contrast";
    case BeadStatus::kNotFound:
      return "not-found";
    case BeadStatus::kBadFit:
      return "bad-fit";
  }
  return "?";
}

void ImageStripe::AddCoverage(const cv::Rect& box, double sigma_px, float* cover) const {
  const Eigen::Vector2d axis = to_px - from_px;
  const double len = axis.norm();
  if (len <= 0) return;
  const Eigen::Vector2d u = axis / len;
  const double inv = 1.0 / std::max(1e-6, sigma_px);
  for (int y = 0; y < box.height; ++y)
    for (int x = 0; x < box.width; ++x) {
      const double px = box.x + x, py = box.y + y;
      const double t = (px - from_px.x()) * u.x() + (py - from_px.y()) * u.y();
      const double d = std::abs(u.x() * (py - from_px.y()) - u.y() * (px - from_px.x()));
      // (More than 9 sigma from an edge, Phi is 1 or below 1.2e-19: past the band's side or an
      // end the share is taken as 0, and well inside its length `along` is exactly 1 in double
      // precision, without evaluating Phi, most of the cost where a window's every pixel is
      // asked.)
      constexpr double kFar = 9;
      if ((half_width_px - d) * inv < -kFar || t * inv < -kFar || (t - len) * inv > kFar) continue;
      const double across = NormalCdfFromTable((half_width_px - d) * inv) -
                            NormalCdfFromTable((-half_width_px - d) * inv);
      const double along = t * inv >= kFar && (len - t) * inv >= kFar
                               ? 1.0
                               : NormalCdfFromTable(t * inv) - NormalCdfFromTable((t - len) * inv);
      float& a = cover[static_cast<size_t>(y * box.width + x)];
      a = std::min(1.0f, a + static_cast<float>(across * along));
    }
}

BeadMeasurement MeasureBead(const cv::Mat& bgr, const BeadPrior& prior,
                            const BeadDetectorOptions& opt) {
  ARTIFACE_CHECK(bgr.type() == CV_8UC3);
  BeadMeasurement early;
  const double r0 = prior.radius_px;
  ARTIFACE_CHECK(r0 > 0.5);
  const double r_expected = prior.expected_radius_px * opt.expected_radius_scale;
  auto expected_radius_ok = [&](double r) {
    return r_expected <= 0 || (r >= opt.min_expected_radius_ratio * r_expected &&
                               r <= opt.max_expected_radius_ratio * r_expected);
  };
  const double ring_outer = r0 + opt.ring_gap_px + opt.ring_width_px;
  const double half = opt.search_radius_px + ring_outer + 1;
  const cv::Rect window = SearchWindow(bgr, prior, half);
  if (window.area() == 0) {
    early.status = BeadStatus::kOutside;
    return early;
  }
  const ChromaBasis basis = BasisOrthogonalTo(prior.colour_bgr);
  const ChromaPatch patch = ProjectPatch(bgr, window, basis);
  const int w = window.width, h = window.height;
  const Eigen::Vector2d pred = prior.predicted_px - Eigen::Vector2d(window.x, window.y);

  // 1. Coarse: the colour distance of each pixel to the window border's median colour, and
  // the integer centre maximising it over a disc of the expected radius.
  // (The median of 8-bit values from their histogram: the value Median would pick.)
  int hist[3][256] = {};
  int border_count = 0;
  for (int y = 0; y < h; ++y) {
    const uchar* row = bgr.ptr<uchar>(window.y + y) + 3 * window.x;
    const bool inner_row = y > 1 && y < h - 2;
    for (int x = 0; x < w; ++x) {
      if (inner_row && x > 1 && x < w - 2) {
        x = w - 3;  // on to the row's right border
        continue;
      }
      for (int k = 0; k < 3; ++k) ++hist[k][row[3 * x + k]];
      ++border_count;
    }
  }
  double border_bgr[3];
  for (int k = 0; k < 3; ++k) {
    int seen = 0, value = 0;
    while (seen + hist[k][value] <= border_count / 2) seen += hist[k][value++];
    border_bgr[k] = value;
  }
  // A coloured bead (the splint's): only its colour's own saturation (the colour minus its
  // grey part) counts. A grey bar, the teeth or a dark backdrop next to it differ from the
  // border in brightness, not in that hue, and would otherwise draw the start off the bead.
  Eigen::Vector3d hue(prior.colour_bgr[0], prior.colour_bgr[1], prior.colour_bgr[2]);
  {
    const Eigen::Vector3d grey = Eigen::Vector3d::Ones().normalized();
    hue -= hue.dot(grey) * grey;
  }
  const bool coloured = hue.norm() > 0.2 * std::sqrt(prior.colour_bgr.dot(prior.colour_bgr));
  if (coloured) hue.normalize();
  const int ri = static_cast<int>(std::floor(r0));
  const int s_r = static_cast<int>(std::ceil(opt.search_radius_px));
  const int px = static_cast<int>(std::lround(pred.x())),
            py = static_cast<int>(std::lround(pred.y()));
  // (Read by the coarse search's discs and the centroid around its centre, within
  // s_r + ri + 1 px of the prediction on each axis: elsewhere it stays 0.)
  std::vector<float> cover(static_cast<size_t>(w * h));
  const int cover_reach = s_r + ri + 1;
  for (int y = std::max(0, py - cover_reach); y <= std::min(h - 1, py + cover_reach); ++y) {
    const uchar* row = bgr.ptr<uchar>(window.y + y) + 3 * window.x;
    for (int x = std::max(0, px - cover_reach); x <= std::min(w - 1, px + cover_reach); ++x) {
      const double d0 = row[3 * x] - border_bgr[0], d1 = row[3 * x + 1] - border_bgr[1],
                   d2 = row[3 * x + 2] - border_bgr[2];
      cover[static_cast<size_t>(y * w + x)] =
          static_cast<float>(coloured ? std::max(0.0, hue.x() * d0 + hue.y() * d1 + hue.z() * d2)
                                      : std::sqrt(d0 * d0 + d1 * d1 + d2 * d2));
    }
  }
  std::vector<int> disc;  // offsets inside the disc of radius r0
  for (int dy = -ri; dy <= ri; ++dy)
    for (int dx = -ri; dx <= ri; ++dx)
      if (dx * dx + dy * dy <= r0 * r0) disc.push_back(dy * w + dx);
  // Calls f(cx, cy) for every integer centre within the search radius of the prediction
  // whose disc of `margin` px stays inside the window.
  auto for_each_centre = [&](int margin, auto&& f) {
    for (int cy = py - s_r; cy <= py + s_r; ++cy)
      for (int cx = px - s_r; cx <= px + s_r; ++cx) {
        if ((cx - pred.x()) * (cx - pred.x()) + (cy - pred.y()) * (cy - pred.y()) >
            opt.search_radius_px * opt.search_radius_px + 1)
          continue;
        if (cx - margin < 0 || cy - margin < 0 || cx + margin >= w || cy + margin >= h) continue;
        f(cx, cy);
      }
  };
  double best = -1;
  int coarse_x = 0, coarse_y = 0;
  for_each_centre(ri, [&](int cx, int cy) {
    double sum = 0;
    const int base = cy * w + cx;
    for (int off : disc) sum += cover[static_cast<size_t>(base + off)];
    if (sum > best) {
      best = sum;
      coarse_x = cx;
      coarse_y = cy;
    }
  });
  if (best < opt.min_contrast_grey * static_cast<double>(disc.size())) {
    early.status = BeadStatus::kNotFound;
    return early;
  }

  // The gate (grey levels) of OnChromaSegment for the second start's robust fit.
  const double segment_gate =
      4.0 * std::max(1.0, opt.image_noise_grey > 0 ? opt.image_noise_grey : 2.0);

  // 2.-5. The fit from a coarse centre, its sub-pixel start the centroid of `weights` there.
  auto measure_from = [&](int best_x, int best_y, const std::vector<float>& weights, bool robust,
                          const std::vector<char>* other = nullptr) -> BeadMeasurement {
    auto near_other = [&](int x, int y) {
      return other != nullptr && (*other)[static_cast<size_t>(y * w + x)] != 0;
    };
    BeadMeasurement out;
    // 2. Sub-pixel start: the centroid of the weights near the coarse centre.
    Eigen::Vector2d c(best_x, best_y);
    {
      double sw = 0, sx = 0, sy = 0;
      const int rr = ri + 1;
      for (int y = std::max(0, best_y - rr); y <= std::min(h - 1, best_y + rr); ++y)
        for (int x = std::max(0, best_x - rr); x <= std::min(w - 1, best_x + rr); ++x) {
          const double d2 = (x - best_x) * (x - best_x) + (y - best_y) * (y - best_y);
          if (d2 > (r0 + 1) * (r0 + 1)) continue;
          const double a = weights[static_cast<size_t>(y * w + x)];
          sw += a;
          sx += a * x;
          sy += a * y;
        }
      if (sw > 0) c = Eigen::Vector2d(sx / sw, sy / sw);
    }

    // The bars beside the bead (BeadPrior::bars), leaving its centre: their blurred coverage
    // per pixel, a term of the background model of its own level.
    std::vector<float> bar_cover;
    const bool bars = !prior.bars.empty();
    if (bars) {
      bar_cover.assign(static_cast<size_t>(w * h), 0.0f);
      const Eigen::Vector2d centre = c + Eigen::Vector2d(window.x, window.y);
      for (ImageStripe stripe : prior.bars) {
        stripe.from_px = centre;
        stripe.AddCoverage(window, opt.edge_sigma_px, bar_cover.data());
      }
    }
    auto bar_at = [&](int x, int y) {
      return bars ? static_cast<double>(bar_cover[static_cast<size_t>(y * w + x)]) : 0.0;
    };
    // 3. The local background: a plane per channel (brightness along the bead's colour, and the
    // two chroma channels) on the ring around the bead, with one pass of outlier rejection
    // (neighbouring features, freckles).
    const Eigen::Vector3d wdir =
        Eigen::Vector3d(prior.colour_bgr[0], prior.colour_bgr[1], prior.colour_bgr[2]).normalized();
    auto alpha_at = [&](int x, int y) {
      const uchar* px_ptr = bgr.ptr<uchar>(window.y + y) + 3 * (window.x + x);
      return wdir.x() * px_ptr[0] + wdir.y() * px_ptr[1] + wdir.z() * px_ptr[2];
    };
    const double ring_in = r0 + opt.ring_gap_px, ring_out = ring_in + opt.ring_width_px;
    struct RingPixel {
      double dx, dy, bar;
      Eigen::Vector3d q;  // alpha, chroma 1, chroma 2
    };
    // The window's rows and columns within `reach` of `centre` (a disc's bounding box).
    struct Span {
      int x0, x1, y0, y1;
    };
    auto span_within = [&](const Eigen::Vector2d& centre, double reach) {
      return Span{std::max(0, static_cast<int>(std::floor(centre.x() - reach))),
                  std::min(w - 1, static_cast<int>(std::ceil(centre.x() + reach))),
                  std::max(0, static_cast<int>(std::floor(centre.y() - reach))),
                  std::min(h - 1, static_cast<int>(std::ceil(centre.y() + reach)))};
    };
    std::vector<RingPixel> ring;
    const Span ring_span = span_within(c, ring_out);
    ring.reserve(
        static_cast<size_t>((ring_span.x1 - ring_span.x0 + 1) * (ring_span.y1 - ring_span.y0 + 1)));
    for (int y = ring_span.y0; y <= ring_span.y1; ++y)
      for (int x = ring_span.x0; x <= ring_span.x1; ++x) {
        const double dx = x - c.x(), dy = y - c.y();
        const double d2 = dx * dx + dy * dy;
        if (d2 < ring_in * ring_in || d2 > ring_out * ring_out) continue;
        if (near_other(x, y)) continue;
        ring.push_back({dx, dy, bar_at(x, y),
                        Eigen::Vector3d(alpha_at(x, y), patch.At1(x, y), patch.At2(x, y))});
      }
    if (ring.size() < 12) {
      out.status = BeadStatus::kOutside;
      return out;
    }
    // Column k: channel k = (gx, gy, value, the bars' level).
    Eigen::Matrix<double, 4, 3> plane = Eigen::Matrix<double, 4, 3>::Zero();
    // The plane's channel k at offset (dx, dy) from the start, with the bars' share `bar`.
    auto plane_at = [&](int k, double dx, double dy, double bar) {
      return plane(0, k) * dx + plane(1, k) * dy + plane(2, k) + plane(3, k) * bar;
    };
    // A ring pixel's channel k less the plane's.
    auto off_plane = [&](const RingPixel& rp, int k) {
      return rp.q(k) - plane_at(k, rp.dx, rp.dy, rp.bar);
    };
    std::vector<char> use(ring.size(), 1);
    // The second start's ring (robust): pixels whose chroma is far from the ring's median
    // chroma off the segment from the bead (no chroma) to it (the painted lips, another
    // bead's highlight) are set aside first; those of less chroma (an occluder) are kept.
    if (robust) {
      std::vector<double> m1, m2;
      for (const RingPixel& rp : ring) {
        m1.push_back(rp.q.y());
        m2.push_back(rp.q.z());
      }
      const Eigen::Vector2d median(Median(m1), Median(m2));
      const double level = median.norm();
      size_t kept = 0;
      for (size_t i = 0; i < ring.size(); ++i)
        kept += (use[i] = OnChromaSegment(AgainstChromaSegment(ring[i].q.tail<2>(), median), level,
                                          segment_gate));
      if (kept < 12) return early;
    }
    for (int pass = 0; pass < 2; ++pass) {
      Eigen::Matrix4d ata = Eigen::Matrix4d::Zero();
      Eigen::Matrix<double, 4, 3> atb = Eigen::Matrix<double, 4, 3>::Zero();
      for (size_t i = 0; i < ring.size(); ++i) {
        if (!use[i]) continue;
        const Eigen::Vector4d a(ring[i].dx, ring[i].dy, 1, ring[i].bar);
        ata += a * a.transpose();
        atb += a * ring[i].q.transpose();
      }
      if (bars && ata(3, 3) > 1.0) {
        plane = ata.ldlt().solve(atb);
      } else {
        plane.topRows<3>() = ata.topLeftCorner<3, 3>().ldlt().solve(atb.topRows<3>());
        plane.row(3).setZero();
      }
      if (pass == 1) break;
      std::vector<double> res(ring.size());
      for (size_t i = 0; i < ring.size(); ++i) {
        const double r0c = off_plane(ring[i], 0), r1c = off_plane(ring[i], 1),
                     r2c = off_plane(ring[i], 2);
        res[i] = std::sqrt(r0c * r0c + r1c * r1c + r2c * r2c);
      }
      std::vector<double> tmp = res;
      const double limit = std::max(6.0, 3.0 * 1.4826 * Median(tmp));
      size_t kept = 0;
      for (size_t i = 0; i < ring.size(); ++i) kept += (use[i] = use[i] && res[i] <= limit);
      if (kept < 12) break;
    }
    const Eigen::Vector2d c_start = c;
    // The ring's spread about its plane in chroma (grey levels, per channel): the scale of the
    // band residuals the coloured beads' fit down-weights (below).
    double chroma_scale = 1.0;
    {
      std::vector<double> r2;
      r2.reserve(ring.size());
      for (size_t i = 0; i < ring.size(); ++i) {
        if (!use[i]) continue;
        const double r1c = off_plane(ring[i], 1), r2c = off_plane(ring[i], 2);
        r2.push_back(std::sqrt(r1c * r1c + r2c * r2c));
      }
      if (!r2.empty()) chroma_scale = std::max(1.0, Median(r2) / 1.1774);
    }
    out.ring_noise_grey = chroma_scale;
    // The shaded fit's brightness background: the ring's plane, or (curved_background) a
    // quadratic surface on the same ring pixels (at least 20 of them). Not beside the splint's
    // arms, whose level the plane's bar term carries: there the quadratic made the splint
    // markers' centres better but the incisor, carried by their pose, worse (0.067 against
    // 0.058 mm RMS over the 34 corpus takes' jaw frames, scratch run).
    BrightnessBackground background;
    background.origin = c;
    background.gradient = plane.col(0).head<2>();
    background.level = plane(2, 0);
    background.bar_level = plane(3, 0);
    if (opt.curved_background && !bars) {
      using Vec6 = Eigen::Matrix<double, 6, 1>;
      Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
      Vec6 atb = Vec6::Zero();
      int k = 0;
      for (size_t i = 0; i < ring.size(); ++i) {
        if (!use[i]) continue;
        const RingPixel& rp = ring[i];
        Vec6 a;
        a << rp.dx, rp.dy, 1, rp.dx * rp.dx, rp.dx * rp.dy, rp.dy * rp.dy;
        ata += a * a.transpose();
        atb += a * rp.q.x();
        ++k;
      }
      if (k >= 20) {
        const Vec6 sol = ata.ldlt().solve(atb);
        background.gradient = sol.head<2>();
        background.level = sol(2);
        background.curvature = sol.tail<3>();
      }
    }

    auto f_core_estimate = [&](const Eigen::Vector2d& centre) {
      double s = 0;
      int k = 0;
      // (The pixels within 0.6 r0 of the centre: those of its bounding box.)
      const double reach = 0.6 * r0;
      const Span box = span_within(centre, reach);
      for (int y = box.y0; y <= box.y1; ++y)
        for (int x = box.x0; x <= box.x1; ++x)
          if (std::sqrt((x - centre.x()) * (x - centre.x()) + (y - centre.y()) * (y - centre.y())) <
              reach) {
            s += alpha_at(x, y);
            ++k;
          }
      return k > 0 ? s / k : 0.0;
    };
    // 4. The edge band: per pixel, its chroma along the local background's chroma, which is
    // (1 - A) kb |B_chroma(x)| for the blurred disc A = Phi((r - |x - c|) / sigma).
    struct EdgePixel {
      double x, y, s_chroma, chroma_level;
    };
    std::vector<EdgePixel> band;
    int band_set_aside = 0;  // near another object (`other`)
    // A coloured bead's highlight has the light's colour (white), not the bead's (the dichromatic
    // reflection model: body reflection in the object's colour, surface reflection in the
    // illuminant's), so it shows in the chroma channel: a small bright blob inside the disc, on
    // the rim in a view lit from behind. For such beads the model has a highlight term and the
    // band takes in the whole disc, where the highlight is.
    const Eigen::Vector3d white = Eigen::Vector3d::Ones().normalized();
    const bool model_highlight = opt.model_highlight && wdir.cross(white).norm() > 0.2;
    const double band_in = model_highlight ? 0.0 : std::max(0.0, r0 - 1.6),
                 band_out = r0 + opt.ring_gap_px;
    const Span band_span = span_within(c, band_out);
    for (int y = band_span.y0; y <= band_span.y1; ++y)
      for (int x = band_span.x0; x <= band_span.x1; ++x) {
        const double dx = x - c.x(), dy = y - c.y();
        const double d2 = dx * dx + dy * dy;
        if (d2 < band_in * band_in || d2 > band_out * band_out) continue;
        if (near_other(x, y)) {
          ++band_set_aside;
          continue;
        }
        const double bar = bar_at(x, y);
        const Eigen::Vector2d chroma_bg(plane_at(1, dx, dy, bar), plane_at(2, dx, dy, bar));
        const double level = chroma_bg.norm();
        const Eigen::Vector2d q(patch.At1(x, y), patch.At2(x, y));
        // Robust: a pixel of the band mixes the bead (no chroma) and the background, so its
        // chroma lies on the segment between them; far off it, it is another object.
        if (robust && level > 1e-6 &&
            !OnChromaSegment(AgainstChromaSegment(q, chroma_bg), level, segment_gate))
          continue;
        band.push_back({static_cast<double>(x), static_cast<double>(y),
                        level > 1e-6 ? q.dot(chroma_bg) / level : 0.0, level});
      }
    const Eigen::Vector3d bg_c = plane.row(2).transpose();
    out.contrast_grey = bg_c.tail<2>().norm();  // the background's chroma against the bead
    // A shaded-sphere fit as a measurement, if it passes the checks (its core's contrast
    // against the background too, where `need_contrast`).
    auto sphere_measurement = [&](const SphereFit& s, const Eigen::Vector2d& start,
                                  bool need_contrast) -> std::optional<BeadMeasurement> {
      if (!s.ok) return std::nullopt;
      BeadMeasurement b;
      b.centre_px = s.centre + Eigen::Vector2d(window.x, window.y);
      b.radius_px = s.params.radius_px;
      b.rms_residual = s.params.rms;
      b.contrast_grey = std::abs(f_core_estimate(start) - plane(2, 0));
      b.used_brightness = true;
      b.shaded = s.params;
      if ((need_contrast && b.contrast_grey < opt.min_contrast_grey) ||
          b.radius_px < opt.min_radius_ratio * r0 || b.radius_px > opt.max_radius_ratio * r0 ||
          !expected_radius_ok(b.radius_px) || b.rms_residual > opt.max_rms_residual ||
          (b.centre_px - prior.predicted_px).norm() > opt.search_radius_px + 1)
        return std::nullopt;
      b.status = BeadStatus::kFound;
      return b;
    };
    // With the view's lamp direction known: the shaded sphere in brightness, from `start`. (The
    // core's contrast is not required: lit from behind, most of a white bead is as dark as the
    // skin around it, and its lit rim carries the fit.)
    auto known_light_fit = [&](const Eigen::Vector2d& start,
                               const Eigen::Vector3d& light) -> std::optional<BeadMeasurement> {
      const double rs = prior.shaded_radius_px > 0 ? prior.shaded_radius_px : r0;
      return sphere_measurement(
          FitShadedSphere(bgr, window, wdir, background, start, rs, opt.blur_sigma_px,
                          opt.specular_exponent, opt.sphere_iterations, light, prior.shaded_start,
                          opt.warm_rms_ratio, std::nullopt, opt.second_start_rms,
                          bars ? &bar_cover : nullptr),
          start, false);
    };
    if (prior.light_in_view && prior.light_in_view->z() < 0 &&
        out.contrast_grey < opt.min_chroma_contrast_grey) {
      // Too little chroma around the bead, a lamp on the camera's side: the shaded sphere with
      // the known light, from the coarse centre (the brightest part is near the middle).
      if (auto b = known_light_fit(c, *prior.light_in_view)) return *b;
    } else if (!prior.light_in_view && prior.shaded_fit &&
               out.contrast_grey < opt.min_chroma_contrast_grey) {
      // Too little chroma around the bead: fit the shaded sphere in brightness. It is trusted
      // for a light on the camera's side only; a bead lit from behind (a bright crescent at its
      // rim, as in the mirror's view) biases it toward the light.
      const SphereFit s = FitShadedSphere(bgr, window, wdir, background, c, r0, opt.blur_sigma_px,
                                          opt.specular_exponent, opt.sphere_iterations,
                                          std::nullopt, prior.shaded_start, opt.warm_rms_ratio,
                                          pred, opt.second_start_rms, bars ? &bar_cover : nullptr);
      if (s.front_lit) {
        if (auto b = sphere_measurement(s, c, true)) return *b;
      }
    }
    if (out.contrast_grey < opt.min_contrast_grey) {
      out.status = BeadStatus::kNoContrast;
      return out;
    }
    // Gauss-Newton on (cx, cy, r, kb), chroma channel only: the bead's body has no chroma
    // whatever its shading, so this edge is unbiased. With the highlight term, also on its
    // height and centre (hs, hx, hy): a blurred spot of fixed spread, hs >= 0.
    const double inv_sigma = 1.0 / opt.edge_sigma_px;
    // One side of the outline set aside (more than a quarter of the band): the radius held at
    // the expected one.
    const bool hold_radius = prior.expected_radius_px > 0 &&
                             4 * band_set_aside > static_cast<int>(band.size()) + band_set_aside;
    double r = hold_radius ? prior.expected_radius_px : r0, kb = 1, rms = 0;
    double hs = 0;
    Eigen::Vector2d hc = c;
    const double h_inv_var = 1.0 / (opt.highlight_sigma_px * opt.highlight_sigma_px);
    if (model_highlight) {  // start at the band's largest excess over the no-highlight model
      double best_excess = 0;
      for (const EdgePixel& e : band) {
        const double d = std::sqrt((e.x - c.x()) * (e.x - c.x()) + (e.y - c.y()) * (e.y - c.y()));
        if (d > r0) continue;
        const double excess = e.s_chroma - (1 - NormalCdf((r0 - d) * inv_sigma)) * e.chroma_level;
        if (excess > best_excess) {
          best_excess = excess;
          hc = Eigen::Vector2d(e.x, e.y);
        }
      }
      hs = best_excess;
    }
    bool ok = true;
    double inlier_fraction = 1;
    // One Gauss-Newton run with N parameters (4: the disc; 7: and the highlight), in fixed-size
    // matrices (the 4-parameter case runs for most beads and is the one to keep fast).
    auto gauss_newton = [&]<int N>(std::integral_constant<int, N>) {
      using Vec = Eigen::Matrix<double, N, 1>;
      using Mat = Eigen::Matrix<double, N, N>;
      for (int it = 0; it < opt.gauss_newton_iterations; ++it) {
        Mat jtj = Mat::Zero();
        Vec jtr = Vec::Zero();
        double ss = 0, sw = 0;
        // Coloured beads (the splint's): a one-sided Tukey biweight. Pixels with far more chroma
        // than the model are another object over the background (the splint's grey bar, teeth
        // or the mouth behind it) and get no weight; less chroma is bead-like and keeps its
        // weight, so that a neighbouring bead still breaks the fit. Wide at first (the start may
        // be a pixel off), then at the noise's scale. White skin beads: plain least squares.
        const double tukey = std::max(4.685 * chroma_scale,
                                      (it < 2 ? 0.5 : 0.25) * std::max(1.0, out.contrast_grey));
        for (const EdgePixel& e : band) {
          const double dx = e.x - c.x(), dy = e.y - c.y();
          const double d = std::max(1e-6, std::sqrt(dx * dx + dy * dy));
          const double z = (r - d) * inv_sigma;
          double a, pdf;
          NormalCdfAndPdf(z, &a, &pdf);
          pdf *= inv_sigma;
          double model = (1 - a) * kb * e.chroma_level;
          const double g = -kb * e.chroma_level * pdf;  // d(model)/d(r - d)
          Vec j;
          j(0) = g * dx / d;
          j(1) = g * dy / d;
          j(2) = g;
          j(3) = (1 - a) * e.chroma_level;
          if constexpr (N == 7) {
            const double hx = e.x - hc.x(), hy = e.y - hc.y();
            const double spot = std::exp(-0.5 * (hx * hx + hy * hy) * h_inv_var);
            model += hs * spot;
            j(4) = spot;
            j(5) = hs * spot * hx * h_inv_var;
            j(6) = hs * spot * hy * h_inv_var;
          }
          const double res = e.s_chroma - model;
          double wt = 1;
          if (model_highlight) {
            const double u = std::max(0.0, res) / tukey;
            if (u >= 1) continue;
            wt = (1 - u * u) * (1 - u * u);
          }
          jtj.template selfadjointView<Eigen::Lower>().rankUpdate(j, wt);
          jtr += wt * j * res;
          ss += wt * res * res;
          sw += wt;
        }
        inlier_fraction = sw / static_cast<double>(band.size());
        if (sw < 6) {
          ok = false;
          break;
        }
        rms = std::sqrt(ss / sw) / std::max(1.0, out.contrast_grey);
        if constexpr (N == 7) {
          // Marquardt damping on the highlight's centre: undetermined while hs is near 0.
          for (int k = 5; k < 7; ++k) jtj(k, k) += 1e-3 * jtj(4, 4) + 1e-9;
        }
        if (hold_radius) {  // no step in the radius
          jtj.row(2).setZero();
          jtj.col(2).setZero();
          jtj(2, 2) = 1;
          jtr(2) = 0;
        }
        const Vec step = jtj.template selfadjointView<Eigen::Lower>().ldlt().solve(jtr);
        if (!step.allFinite()) {
          ok = false;
          break;
        }
        c += step.template head<2>();
        r += step(2);
        kb += step(3);
        if constexpr (N == 7) {
          hs = std::max(0.0, hs + step(4));
          hc += step.template segment<2>(5);
          if ((hc - c).norm() > r) hc = c + (hc - c).normalized() * r;  // the spot is on the bead
        }
        if ((c - c_start).norm() > 2.0 || r < 0.3 * r0 || r > 2.5 * r0) {
          ok = false;
          break;
        }
        if (step.template head<3>().norm() < 1e-4) break;
      }
    };
    if (model_highlight) {
      gauss_newton(std::integral_constant<int, 7>{});
    } else {
      gauss_newton(std::integral_constant<int, 4>{});
    }
    // The residual bound: a fraction of the background's chroma, or a multiple of the view's
    // noise (the band's residuals cannot be smaller than the image noise, which on a faint
    // background is more than that fraction of it). Not the ring's own spread: on the face's
    // outline half the ring is the background behind it, and that spread is large. Only where
    // the ring itself looks like the view's noise: a ring over two surfaces (the outline, the
    // edge of an occluder) does not show that the background is faint, and is held to the
    // fraction.
    // (Not before a refinement by the shading with a known lamp: that fit has no such bound of
    // its own, and on the face's outline it then takes beads the fraction would refuse.)
    const bool ring_is_noise =
        !prior.light_in_view && chroma_scale <= opt.max_ring_noise_ratio * opt.image_noise_grey;
    // (And only within the bead's radius of the prediction: an occluder's rim, fitted as a
    // smaller disc a few pixels off the hidden bead's prediction, passes that bound too.)
    const bool near_prediction =
        (c + Eigen::Vector2d(window.x, window.y) - prior.predicted_px).norm() <= r0;
    const bool rms_ok =
        rms <= opt.max_rms_residual ||
        (ring_is_noise && near_prediction &&
         rms * std::max(1.0, out.contrast_grey) <= opt.max_rms_noise_ratio * opt.image_noise_grey);
    out.centre_px = c + Eigen::Vector2d(window.x, window.y);
    out.radius_px = r;
    out.rms_residual = rms;
    // (The second start confirms the predicted bead, it does not search: its fit is held
    // within 0.75 of the radius of the prediction, to a radius within 0.8-1.2 of the prior's
    // and to a ring as smooth as the view's noise. An occluder's edge is a low-chroma blob as
    // well, and a bead partly under an occluder or touching the lips is measured a pixel off.)
    const bool outline_ok =
        ok && inlier_fraction >= 0.6 && r >= opt.min_radius_ratio * r0 &&
        r <= opt.max_radius_ratio * r0 && expected_radius_ok(r) && rms_ok &&
        (!robust ||
         (opt.image_noise_grey > 0 && r >= 0.8 * r0 && r <= 1.2 * r0 &&
          chroma_scale <= opt.max_ring_noise_ratio * opt.image_noise_grey &&
          (c + Eigen::Vector2d(window.x, window.y) - prior.predicted_px).norm() <= 0.75 * r0));
    // With a known lamp, the shading refines the outline's centre (far more contrast in
    // brightness than in chroma on white beads), started from it. (Not from a coarse start:
    // the shaded fit has local minima, e.g. a disc centred on the highlight.)
    if (prior.light_in_view && outline_ok && band_set_aside == 0) {
      if (auto b = known_light_fit(c, *prior.light_in_view)) return *b;
    }
    if (!outline_ok || (out.centre_px - prior.predicted_px).norm() > opt.search_radius_px + 1) {
      out.status = BeadStatus::kBadFit;
      return out;
    }
    out.status = BeadStatus::kFound;
    // A bead searched for again (BeadPrior::refine_light): its outline, taken under the bound
    // above, refined by the shading with the view's lamp where that fit passes near it.
    if (prior.refine_light && !prior.light_in_view && band_set_aside == 0) {
      const auto b = known_light_fit(c, *prior.refine_light);
      if (b && (b->centre_px - out.centre_px).norm() <= opt.refine_px) {
        BeadMeasurement refined = *b;
        refined.ring_noise_grey = chroma_scale;  // the view's noise is estimated from it
        refined.outline_radius_px = r;           // and its typical radius (the tracker)
        return refined;
      }
    }
    return out;
  };
  const BeadMeasurement first = measure_from(coarse_x, coarse_y, cover, false);
  if (first.status != BeadStatus::kBadFit || coloured) return first;
  // A white bead refused: the coarse centre may have been drawn off the bead by a neighbour
  // that differs from the window's border in colour more than the bead does (the painted lips,
  // an occluder's grey disc, another bead). The bead itself is a disc of low chroma (its body
  // has none whatever its shading) surrounded by the background's. Per pixel, the fraction of
  // the border's median chroma it shows (0 on the bead, 1 on the background; a pixel whose
  // chroma is off the segment between them, such as the lips' paint, counts as background):
  // the integer centre with the largest step from a ring just outside the disc (its median:
  // an occluder may take part of it) to the disc, a second start.
  std::vector<double> b1, b2;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (x > 1 && y > 1 && x < w - 2 && y < h - 2) continue;
      b1.push_back(patch.At1(x, y));
      b2.push_back(patch.At2(x, y));
    }
  const Eigen::Vector2d border_chroma(Median(b1), Median(b2));
  const double border_level = border_chroma.norm();
  if (border_level < opt.min_contrast_grey) return first;
  std::vector<float> fraction(static_cast<size_t>(w * h));
  std::vector<char> off_segment(fraction.size(), 0);  // another object's chroma (below)
  for (size_t k = 0; k < fraction.size(); ++k) {
    const SegmentPosition sp =
        AgainstChromaSegment(Eigen::Vector2d(patch.q1[k], patch.q2[k]), border_chroma);
    off_segment[k] = sp.across > segment_gate || sp.along < -segment_gate;
    fraction[k] =
        static_cast<float>(off_segment[k] ? 1.0 : std::clamp(sp.along / border_level, 0.0, 1.0));
  }
  const double s_in = r0 + 1, s_out = r0 + 2.5;
  const int so = static_cast<int>(std::ceil(s_out));
  std::vector<int> surround;
  for (int dy = -so; dy <= so; ++dy)
    for (int dx = -so; dx <= so; ++dx) {
      const double d2 = dx * dx + dy * dy;
      if (d2 >= s_in * s_in && d2 <= s_out * s_out) surround.push_back(dy * w + dx);
    }
  double best_step = -1, best_surround = 0;
  std::vector<double> around_v(surround.size());
  int step_x = -1, step_y = -1;
  for_each_centre(so, [&](int cx, int cy) {
    const int base = cy * w + cx;
    // The step is the disc's mean of max(0, around - fraction), at most 1 - its mean fraction
    // (the median `around` is at most 1): a centre that cannot beat the best is passed over
    // before its surround's median is taken (the same centre wins; the margin covers rounding).
    double disc_sum = 0;
    for (int off : disc) disc_sum += fraction[static_cast<size_t>(base + off)];
    if (1.0 - disc_sum / static_cast<double>(disc.size()) < best_step - 1e-9) return;
    for (size_t k = 0; k < surround.size(); ++k)
      around_v[k] = fraction[static_cast<size_t>(base + surround[k])];
    const double around = Median(around_v);
    double in = 0;
    for (int off : disc)
      in += std::min(around, static_cast<double>(fraction[static_cast<size_t>(base + off)]));
    in /= static_cast<double>(disc.size());
    if (around - in > best_step) {
      best_step = around - in;
      best_surround = around;
      step_x = cx;
      step_y = cy;
    }
  });
  if (step_x < 0 || best_step * border_level < 0.5 * opt.min_contrast_grey ||
      (step_x == coarse_x && step_y == coarse_y))
    return first;
  std::vector<float> dip(fraction.size());
  for (size_t k = 0; k < fraction.size(); ++k)
    dip[k] = static_cast<float>(std::max(0.0, best_surround - fraction[k]));
  // The pixels near another object (off the segment: the lips' paint, whose chroma is nearly
  // opposite to the skin's, so that a blurred mix of the two passes for the bead's edge):
  // within kOtherMarginPx of a pixel off the segment.
  std::vector<char> other(fraction.size(), 0);
  {
    constexpr double kOtherMarginPx = 2.0;
    const int m = static_cast<int>(std::ceil(kOtherMarginPx));
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (!off_segment[static_cast<size_t>(y * w + x)]) continue;
        for (int dy = -m; dy <= m; ++dy)
          for (int dx = -m; dx <= m; ++dx) {
            if (dx * dx + dy * dy > kOtherMarginPx * kOtherMarginPx) continue;
            const int xx = x + dx, yy = y + dy;
            if (xx >= 0 && yy >= 0 && xx < w && yy < h) other[static_cast<size_t>(yy * w + xx)] = 1;
          }
      }
  }
  const BeadMeasurement second = measure_from(step_x, step_y, dip, true, &other);
  if (second.found()) return second;
  return first;
}

std::optional<Eigen::Vector3d> EstimateViewLight(const cv::Mat& bgr, std::vector<BeadPrior> beads,
                                                 const BeadDetectorOptions& options,
                                                 int min_beads) {
  if (static_cast<int>(beads.size()) < min_beads) return std::nullopt;
  BeadDetectorOptions opt = options;
  opt.search_radius_px = std::min(opt.search_radius_px, 1.5);  // the centres are known
  const double penalty = opt.max_rms_residual * opt.max_rms_residual;
  auto cost = [&](const Eigen::Vector3d& light, int* fitted) {
    double sum = 0;
    int n = 0;
    for (BeadPrior& b : beads) {
      b.light_in_view = light;
      const BeadMeasurement m = MeasureBead(bgr, b, opt);
      if (m.found() && m.used_brightness) {
        sum += m.rms_residual * m.rms_residual;
        ++n;
      } else {
        sum += penalty;
      }
    }
    if (fitted) *fitted = n;
    return sum;
  };
  // Coarse: a Fibonacci lattice on the sphere.
  constexpr int kCoarse = 60;
  Eigen::Vector3d best = Eigen::Vector3d::UnitZ();
  double best_cost = std::numeric_limits<double>::infinity();
  for (int k = 0; k < kCoarse; ++k) {
    const double z = 1 - (2.0 * k + 1) / kCoarse;
    const double phi = k * M_PI * (3 - std::sqrt(5.0));
    const double rho = std::sqrt(1 - z * z);
    const Eigen::Vector3d d(rho * std::cos(phi), rho * std::sin(phi), z);
    const double c = cost(d, nullptr);
    if (c < best_cost) {
      best_cost = c;
      best = d;
    }
  }
  // Finer: a 3 x 3 grid in the tangent plane, its step halved each round.
  double step = 0.25;  // rad, about half the coarse spacing
  for (int round = 0; round < 4; ++round, step *= 0.5) {
    const Eigen::Vector3d u = best.unitOrthogonal(), v = best.cross(u);
    const Eigen::Vector3d centre = best;
    for (int i = -1; i <= 1; ++i) {
      for (int j = -1; j <= 1; ++j) {
        if (i == 0 && j == 0) continue;
        const Eigen::Vector3d d = (centre + step * (i * u + j * v)).normalized();
        const double c = cost(d, nullptr);
        if (c < best_cost) {
          best_cost = c;
          best = d;
        }
      }
    }
  }
  int fitted = 0;
  cost(best, &fitted);
  if (fitted < min_beads) return std::nullopt;
  return best;
}

namespace {

// The ROI's grey image (mean of the channels) as float, and the median of its border.
cv::Mat GreyPatch(const cv::Mat& bgr, const cv::Rect& window, double* border_median) {
  cv::Mat grey(window.height, window.width, CV_32F);
  std::vector<double> border;
  for (int y = 0; y < window.height; ++y) {
    const uchar* row = bgr.ptr<uchar>(window.y + y) + 3 * window.x;
    float* o = grey.ptr<float>(y);
    for (int x = 0; x < window.width; ++x) {
      o[x] = (static_cast<float>(row[3 * x]) + row[3 * x + 1] + row[3 * x + 2]) / 3.0f;
      if (x < 2 || y < 2 || x >= window.width - 2 || y >= window.height - 2) border.push_back(o[x]);
    }
  }
  *border_median = Median(border);
  return grey;
}

}  // namespace

std::optional<Eigen::Vector2d> ThresholdMomentsCentroid(const cv::Mat& bgr, const BeadPrior& prior,
                                                        const BeadDetectorOptions& opt) {
  const double half =
      opt.search_radius_px + prior.radius_px + opt.ring_gap_px + opt.ring_width_px + 1;
  const cv::Rect window = SearchWindow(bgr, prior, half);
  if (window.area() == 0) return std::nullopt;
  double bg = 0;
  const cv::Mat grey = GreyPatch(bgr, window, &bg);
  const Eigen::Vector2d pred = prior.predicted_px - Eigen::Vector2d(window.x, window.y);
  // The brightest pixel within the search radius seeds the blob.
  int sx = -1, sy = -1;
  float peak = -1;
  for (int y = 0; y < grey.rows; ++y)
    for (int x = 0; x < grey.cols; ++x) {
      if (std::hypot(x - pred.x(), y - pred.y()) > opt.search_radius_px + prior.radius_px) continue;
      if (grey.at<float>(y, x) > peak) {
        peak = grey.at<float>(y, x);
        sx = x;
        sy = y;
      }
    }
  if (sx < 0 || peak - bg < 10) return std::nullopt;
  const float threshold = static_cast<float>(bg + 0.5 * (peak - bg));
  // 4-connected flood fill of the pixels above the threshold.
  cv::Mat seen(grey.size(), CV_8U, cv::Scalar(0));
  std::vector<cv::Point> stack{{sx, sy}};
  seen.at<uchar>(sy, sx) = 1;
  double m0 = 0, mx = 0, my = 0;
  while (!stack.empty()) {
    const cv::Point p = stack.back();
    stack.pop_back();
    const double wgt = grey.at<float>(p.y, p.x) - bg;
    m0 += wgt;
    mx += wgt * p.x;
    my += wgt * p.y;
    const cv::Point nb[4] = {{p.x + 1, p.y}, {p.x - 1, p.y}, {p.x, p.y + 1}, {p.x, p.y - 1}};
    for (const cv::Point& q : nb) {
      if (q.x < 0 || q.y < 0 || q.x >= grey.cols || q.y >= grey.rows) continue;
      if (seen.at<uchar>(q.y, q.x) || grey.at<float>(q.y, q.x) <= threshold) continue;
      seen.at<uchar>(q.y, q.x) = 1;
      stack.push_back(q);
    }
  }
  if (m0 <= 0) return std::nullopt;
  return Eigen::Vector2d(mx / m0 + window.x, my / m0 + window.y);
}

std::optional<Eigen::Vector2d> SimpleBlobCentroid(const cv::Mat& bgr, const BeadPrior& prior,
                                                  const BeadDetectorOptions& opt) {
  const double half =
      opt.search_radius_px + prior.radius_px + opt.ring_gap_px + opt.ring_width_px + 1;
  const cv::Rect window = SearchWindow(bgr, prior, half);
  if (window.area() == 0) return std::nullopt;
  double bg = 0;
  cv::Mat grey = GreyPatch(bgr, window, &bg);
  double lo = 0, hi = 0;
  cv::minMaxLoc(grey, &lo, &hi);
  if (hi - bg < 10) return std::nullopt;
  cv::Mat grey8;
  grey.convertTo(grey8, CV_8U);
  cv::SimpleBlobDetector::Params params;
  params.filterByColor = true;
  params.blobColor = 255;
  params.minThreshold = static_cast<float>(bg + 0.3 * (hi - bg));
  params.maxThreshold = static_cast<float>(bg + 0.7 * (hi - bg));
  params.thresholdStep = static_cast<float>(std::max(1.0, 0.1 * (hi - bg)));
  params.minRepeatability = 2;
  params.filterByArea = true;
  params.minArea = 3;
  params.maxArea = 4.0f * static_cast<float>(prior.radius_px * prior.radius_px * 3.15);
  params.filterByCircularity = false;
  params.filterByConvexity = false;
  params.filterByInertia = false;
  params.minDistBetweenBlobs = 2;
  const cv::Ptr<cv::SimpleBlobDetector> detector = cv::SimpleBlobDetector::create(params);
  std::vector<cv::KeyPoint> keypoints;
  detector->detect(grey8, keypoints);
  const Eigen::Vector2d pred = prior.predicted_px - Eigen::Vector2d(window.x, window.y);
  std::optional<Eigen::Vector2d> best;
  double best_d = opt.search_radius_px + prior.radius_px;
  for (const cv::KeyPoint& k : keypoints) {
    const double d = std::hypot(k.pt.x - pred.x(), k.pt.y - pred.y());
    if (d < best_d) {
      best_d = d;
      best = Eigen::Vector2d(k.pt.x + window.x, k.pt.y + window.y);
    }
  }
  return best;
}

}  // namespace artiface::tracking
