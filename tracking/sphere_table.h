// The shaded-sphere model's pixel integrals, tabulated over a pixel's offset from the sphere's
// centre, for the fit with the view's lamp known and the radius held (beads.cc).
//
// The bead model (FitShadedSphere) renders a pixel as 4x4 sub-samples: each adds its share of
// the silhouette (a linear ramp across its cell), and, weighted by that share, the Lambertian
// term toward the lamp and the Blinn-Phong highlight, in the orthographic normals of the disc.
// With the lamp's direction and the radius held, each of these three pixel integrals (the
// share covered, the lit share, the highlight's share) is a function of the pixel's offset u
// from the centre alone. Tabulated every 1/8 px, the 4x4 sub-samples of every table point lie
// on that grid (at odd multiples of 1/8 from it), so that the table is built from one
// evaluation of the sub-sample terms per grid point and separable sums. Between the points
// the table interpolates bilinearly, which also gives the model's derivatives in the centre.
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>

namespace artiface::tracking {

/// The shaded-sphere model's sub-sample terms, four sub-samples (lanes) at a time: the one
/// definition the direct render (beads.cc) and the table below both use. At squared distance
/// `dist2` from the centre of a sphere of radius r, a sub-sample's share of its cell inside the
/// silhouette ramps linearly across the cell (1 / `subsamples` px wide), so that the model is
/// continuous in the centre and the radius; 0 beyond the ramp, 1 inside it.
inline Eigen::Array4d SilhouetteShare(const Eigen::Array4d& dist2, double r, int subsamples) {
  // (No select: Eigen 3.4 evaluates one lane at a time, and the whole expression with it.)
  return ((r - dist2.sqrt()) * subsamples + 0.5).max(0.0).min(1.0);
}
/// The orthographic normal's z (toward the camera: negative), `inv_r2` = 1 / r^2.
inline Eigen::Array4d SphereNormalZ(const Eigen::Array4d& dist2, double inv_r2) {
  return -(1 - (dist2 * inv_r2).min(1.0 - 1e-9)).sqrt();
}
/// The Blinn-Phong highlight, from the cosine between the normal and the half vector.
inline Eigen::Array4d Highlight(const Eigen::Array4d& cosine, double exponent) {
  Eigen::Array4d x = cosine.max(0.0);
  if (exponent == 32) {
    for (int k = 0; k < 5; ++k) x *= x;
  } else {
    for (int i = 0; i < 4; ++i) x(i) = std::pow(x(i), exponent);
  }
  return x;
}

class ShadedSphereTable {
 public:
  /// Sub-samples per pixel side (as the direct render) and table points per pixel.
  static constexpr int kSubsamples = 4;
  static constexpr int kPointsPerPx = 8;

  /// `light`: the direction toward the lamp in the camera frame (z forward; made unit).
  ShadedSphereTable(const Eigen::Vector3d& light, double radius_px, double specular_exponent);

  /// The three integrals at offset (ux, uy) = pixel - centre (px), each a share of the pixel:
  /// covered, covered times max(0, lamp . normal), covered times the highlight; with their
  /// derivatives in ux and in uy. All zero beyond `extent_px()` on either axis.
  void Sample(double ux, double uy, double value[3], double d_ux[3], double d_uy[3]) const;

  /// The same integrals evaluated from the pixel's sub-samples directly.
  static void Direct(const Eigen::Vector3d& light, double radius_px, double specular_exponent,
                     double ux, double uy, double value[3]);

  double radius_px() const { return radius_; }
  double extent_px() const { return extent_; }

 private:
  double radius_ = 0, extent_ = 0;
  int half_ = 0, side_ = 0;   // grid points -half_..half_ per axis
  std::vector<float> table_;  // per point, the three integrals
};

/// The table for `light` and a radius near `radius_px` (> 0): the radius rounded to a grid of
/// kRadiusStep in its logarithm (within 0.25 % of it), so that the fits of a bead whose depth
/// changes a little share one table (FitShadedSphere scales its offsets by the ratio of the
/// two radii, so that the sphere keeps the radius asked for). Tables are kept per thread (the last
/// 128 used, 20-140 KB each for radii of 2-6 px); the reference stays valid until the next call on
/// the same thread (which may evict it).
const ShadedSphereTable& CachedShadedSphereTable(const Eigen::Vector3d& light, double radius_px,
                                                 double specular_exponent);
inline constexpr double kRadiusStep = 0.005;

}  // namespace artiface::tracking
