#include "tracking/sphere_table.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>

namespace artiface::tracking {
namespace {

// The sub-sample terms at four points (vx, vy) from the centre, as the direct render takes
// them (SilhouetteShare, SphereNormalZ, Highlight): the share covered, and that share times
// the lit term and times the highlight.
struct SubsampleModel {
  Eigen::Vector3d light, half_vec;
  double r, inv_r, inv_r2, exponent;

  SubsampleModel(const Eigen::Vector3d& l, double radius, double e)
      : light(l),
        half_vec((l.normalized() + Eigen::Vector3d(0, 0, -1)).normalized()),
        r(radius),
        inv_r(1.0 / radius),
        inv_r2(inv_r * inv_r),
        exponent(e) {}

  void Terms(const Eigen::Array4d& vx, double vy, Eigen::Array4d out[3]) const {
    const Eigen::Array4d dist2 = vx.square() + vy * vy;
    const Eigen::Array4d w = SilhouetteShare(dist2, r, ShadedSphereTable::kSubsamples);
    const Eigen::Array4d nx = vx * inv_r, nz = SphereNormalZ(dist2, inv_r2);
    const double ny = vy * inv_r;
    const Eigen::Array4d lit = (light.x() * nx + light.y() * ny) + light.z() * nz;
    const Eigen::Array4d spec =
        Highlight((half_vec.x() * nx + half_vec.y() * ny) + half_vec.z() * nz, exponent);
    out[0] = w;
    out[1] = w * lit.max(0.0);
    out[2] = w * spec;
  }
};

constexpr int kS = ShadedSphereTable::kSubsamples;
constexpr int kP = ShadedSphereTable::kPointsPerPx;
// The sub-samples' offsets from the pixel's centre, in table steps: (i + 0.5) / kS - 0.5 px.
static_assert(kP % (2 * kS) == 0, "the sub-samples lie on the table's grid");
constexpr int kStep = kP / (2 * kS);
constexpr int kSubOffset[kS] = {-3 * kStep, -kStep, kStep, 3 * kStep};
constexpr int kMargin = 3 * kStep;

}  // namespace

void ShadedSphereTable::Direct(const Eigen::Vector3d& light, double radius_px,
                               double specular_exponent, double ux, double uy, double value[3]) {
  static_assert(kS == 4, "a row of sub-samples is one Array4d");
  const SubsampleModel m(light, radius_px, specular_exponent);
  Eigen::Array4d vx;
  for (int i = 0; i < kS; ++i) vx(i) = ux + kSubOffset[i] / static_cast<double>(kP);
  Eigen::Array4d sum[3] = {Eigen::Array4d::Zero(), Eigen::Array4d::Zero(), Eigen::Array4d::Zero()};
  for (int j = 0; j < kS; ++j) {
    Eigen::Array4d t[3];
    m.Terms(vx, uy + kSubOffset[j] / static_cast<double>(kP), t);
    for (int c = 0; c < 3; ++c) sum[c] += t[c];
  }
  for (int c = 0; c < 3; ++c) value[c] = sum[c].sum() / (kS * kS);
}

ShadedSphereTable::ShadedSphereTable(const Eigen::Vector3d& light, double radius_px,
                                     double specular_exponent)
    : radius_(radius_px), extent_(radius_px + 0.5) {
  const SubsampleModel m(light, radius_px, specular_exponent);
  // A pixel's nearest sub-sample is 0.375 px inside its edge: beyond `extent_` on an axis,
  // every sub-sample is past the ramp (radius + 1/8). One more point for the interpolation.
  half_ = static_cast<int>(std::ceil(extent_ * kP)) + 1;
  side_ = 2 * half_ + 1;
  // The sub-sample terms on the grid, kMargin points wider on each side (the outer sub-samples).
  const int fine_half = half_ + kMargin, fine_side = 2 * fine_half + 1;
  std::vector<double> fine(static_cast<size_t>(fine_side * fine_side) * 3);
  for (int y = 0; y < fine_side; ++y)
    for (int x0 = 0; x0 < fine_side; x0 += 4) {  // four points of the row at a time
      Eigen::Array4d vx;
      for (int i = 0; i < 4; ++i) vx(i) = (x0 + i - fine_half) / static_cast<double>(kP);
      Eigen::Array4d t[3];
      m.Terms(vx, (y - fine_half) / static_cast<double>(kP), t);
      for (int i = 0; i < 4 && x0 + i < fine_side; ++i)
        for (int c = 0; c < 3; ++c)
          fine[(static_cast<size_t>(y) * fine_side + x0 + i) * 3 + static_cast<size_t>(c)] =
              t[c](i);
    }
  // Sums over the sub-sample offsets: along x on every fine row, then along y.
  std::vector<double> rows(static_cast<size_t>(fine_side * side_) * 3, 0.0);
  for (int y = 0; y < fine_side; ++y)
    for (int x = 0; x < side_; ++x)
      for (int i = 0; i < kS; ++i) {
        const double* f =
            &fine[(static_cast<size_t>(y) * fine_side + (x + kMargin + kSubOffset[i])) * 3];
        double* o = &rows[(static_cast<size_t>(y) * side_ + x) * 3];
        for (int c = 0; c < 3; ++c) o[c] += f[c];
      }
  table_.assign(static_cast<size_t>(side_ * side_) * 3, 0.0f);
  for (int y = 0; y < side_; ++y)
    for (int x = 0; x < side_; ++x) {
      double acc[3] = {0, 0, 0};
      for (int j = 0; j < kS; ++j) {
        const double* rsum =
            &rows[(static_cast<size_t>(y + kMargin + kSubOffset[j]) * side_ + x) * 3];
        for (int c = 0; c < 3; ++c) acc[c] += rsum[c];
      }
      for (int c = 0; c < 3; ++c)
        table_[(static_cast<size_t>(y) * side_ + x) * 3 + static_cast<size_t>(c)] =
            static_cast<float>(acc[c] / (kS * kS));
    }
}

void ShadedSphereTable::Sample(double ux, double uy, double value[3], double d_ux[3],
                               double d_uy[3]) const {
  if (!(std::abs(ux) < extent_ && std::abs(uy) < extent_)) {
    for (int c = 0; c < 3; ++c) value[c] = d_ux[c] = d_uy[c] = 0;
    return;
  }
  const double gx = ux * kP + half_, gy = uy * kP + half_;
  const int ix = static_cast<int>(gx), iy = static_cast<int>(gy);  // (both positive)
  const double fx = gx - ix, fy = gy - iy;
  const float* t00 = &table_[(static_cast<size_t>(iy) * side_ + ix) * 3];
  const float* t10 = t00 + 3;
  const float* t01 = t00 + static_cast<size_t>(side_) * 3;
  const float* t11 = t01 + 3;
  for (int c = 0; c < 3; ++c) {
    const double a = t00[c], b = t10[c], d = t01[c], e = t11[c];
    const double lower = a + fx * (b - a), upper = d + fx * (e - d);
    value[c] = lower + fy * (upper - lower);
    d_ux[c] = kP * ((1 - fy) * (b - a) + fy * (e - d));
    d_uy[c] = kP * (upper - lower);
  }
}

const ShadedSphereTable& CachedShadedSphereTable(const Eigen::Vector3d& light, double radius_px,
                                                 double specular_exponent) {
  struct Entry {
    Eigen::Vector3d light;
    double exponent;
    long bucket;
    uint64_t used;
    std::unique_ptr<ShadedSphereTable> table;
  };
  constexpr size_t kKept = 128;
  thread_local std::vector<Entry> cache;
  thread_local uint64_t clock = 0;
  const long bucket = std::lround(std::log(radius_px) / kRadiusStep);
  ++clock;
  for (Entry& e : cache)
    if (e.bucket == bucket && e.exponent == specular_exponent && e.light == light) {
      e.used = clock;
      return *e.table;
    }
  auto table = std::make_unique<ShadedSphereTable>(
      light, std::exp(static_cast<double>(bucket) * kRadiusStep), specular_exponent);
  if (cache.size() < kKept) {
    cache.push_back({light, specular_exponent, bucket, clock, std::move(table)});
    return *cache.back().table;
  }
  Entry& oldest = *std::min_element(cache.begin(), cache.end(),
                                    [](const Entry& a, const Entry& b) { return a.used < b.used; });
  oldest = {light, specular_exponent, bucket, clock, std::move(table)};
  return *oldest.table;
}

}  // namespace artiface::tracking
