#include "synth/head_model.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace artiface::synth {
namespace {

double EllipsoidSdf(const Eigen::Vector3d& p, const Eigen::Vector3d& centre,
                    const Eigen::Vector3d& radii) {
  const Eigen::Vector3d q = (p - centre).cwiseQuotient(radii);
  return (q.norm() - 1.0) * radii.minCoeff();
}

double SmoothMin(double a, double b, double k) {
  const double h = std::clamp(0.5 + 0.5 * (b - a) / k, 0.0, 1.0);
  return b + (a - b) * h - k * h * (1.0 - h);
}

// Value noise on an integer lattice, hashed, trilinearly interpolated with a smooth weight.
double Hash(int64_t x, int64_t y, int64_t z) {
  uint64_t h = static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ull ^
               static_cast<uint64_t>(y) * 0xC2B2AE3D27D4EB4Full ^
               static_cast<uint64_t>(z) * 0x165667B19E3779F9ull;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 32;
  return static_cast<double>(h & 0xFFFFFF) / static_cast<double>(0xFFFFFF);
}

double ValueNoise(const Eigen::Vector3d& p) {
  const Eigen::Vector3d f(std::floor(p.x()), std::floor(p.y()), std::floor(p.z()));
  const Eigen::Vector3d t = p - f;
  const Eigen::Vector3d w = t.array() * t.array() * (3.0 - 2.0 * t.array());
  const auto ix = static_cast<int64_t>(f.x()), iy = static_cast<int64_t>(f.y()),
             iz = static_cast<int64_t>(f.z());
  double acc = 0;
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const double weight =
            (dx ? w.x() : 1 - w.x()) * (dy ? w.y() : 1 - w.y()) * (dz ? w.z() : 1 - w.z());
        acc += weight * Hash(ix + dx, iy + dy, iz + dz);
      }
  return acc;
}

Eigen::Vector3d JawRest(const Eigen::Vector3d& p, const JawMotion* jaw) {
  return jaw == nullptr ? p : Eigen::Vector3d(jaw->rotation.transpose() * (p - jaw->translation));
}

double JawSdf(const Eigen::Vector3d& p, const JawMotion* jaw) {
  return EllipsoidSdf(JawRest(p, jaw), {-38, 0, -33}, {44, 52, 30});
}

}  // namespace

double HeadSdf(const Eigen::Vector3d& p, const JawMotion* jaw_motion) {
  const double cranium = EllipsoidSdf(p, {-75, 0, 25}, {88, 72, 112});
  const double jaw = JawSdf(p, jaw_motion);
  const double nose = EllipsoidSdf(p, {10, 0, 33}, {15, 11, 24});
  // Neck: a vertical cylinder of radius 48 mm below the jaw.
  const double neck_radial = std::hypot(p.x() + 62, p.y()) - 48;
  const double neck = std::max(neck_radial, p.z() + 30);
  double d = SmoothMin(cranium, jaw, 12);
  d = SmoothMin(d, nose, 6);
  d = SmoothMin(d, neck, 14);
  return d;
}

Eigen::Vector3d HeadNormal(const Eigen::Vector3d& p, const JawMotion* j) {
  const double h = 0.05;
  const Eigen::Vector3d ex(h, 0, 0), ey(0, h, 0), ez(0, 0, h);
  Eigen::Vector3d g(HeadSdf(p + ex, j) - HeadSdf(p - ex, j),
                    HeadSdf(p + ey, j) - HeadSdf(p - ey, j),
                    HeadSdf(p + ez, j) - HeadSdf(p - ez, j));
  return g.normalized();
}

std::optional<double> RayCastHead(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                  double max_t_mm, const JawMotion* jaw) {
  double t = 0;
  for (int it = 0; it < 400 && t <= max_t_mm; ++it) {
    const double d = HeadSdf(origin + t * dir, jaw);
    if (d < 0.01) return t;
    t += std::max(0.7 * d, 0.005);
  }
  return std::nullopt;
}

std::optional<Eigen::Vector3d> SkinPointAtFront(double y_mm, double z_mm) {
  const Eigen::Vector3d origin(200, y_mm, z_mm);
  const Eigen::Vector3d dir(-1, 0, 0);
  const auto t = RayCastHead(origin, dir, 400);
  if (!t) return std::nullopt;
  return origin + *t * dir;
}

double SkinAlbedo(const Eigen::Vector3d& p_now, const JawMotion* jaw) {
  // Texture coordinates: the rest position for the part the jaw carries.
  Eigen::Vector3d p = p_now;
  if (jaw != nullptr) {
    const double cranium = EllipsoidSdf(p_now, {-75, 0, 25}, {88, 72, 112});
    if (JawSdf(p_now, jaw) < cranium) p = JawRest(p_now, jaw);
  }
  const double blotch = ValueNoise(p / 9.0);                              // slow, cm-scale
  const double grain = ValueNoise(p / 1.3 + Eigen::Vector3d(31, 17, 5));  // pores
  const double fine = ValueNoise(p / 0.6 + Eigen::Vector3d(3, 71, 13));
  double a = 0.88 + 0.14 * (blotch - 0.5) + 0.16 * (grain - 0.5) + 0.08 * (fine - 0.5);
  // Sparse freckles: dark where the grain noise at a coarser scale peaks.
  const double fr = ValueNoise(p / 2.2 + Eigen::Vector3d(101, 7, 53));
  if (fr > 0.82) a -= 1.2 * (fr - 0.82);
  return std::clamp(a, 0.6, 1.15);
}

}  // namespace artiface::synth
