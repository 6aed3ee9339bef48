// One calibrated view as a camera: pinhole intrinsics with skew and OpenCV's 5-coefficient
// distortion, and a cam_from_world matrix whose linear part is a rotation (front view) or a
// reflection composed with a rotation (profile view seen in the mirror, determinant -1).
// Both calibration models (two independent DLT cameras, or one camera and a mirror) are
// expressed as a pair of ViewCameras for triangulation.
#pragma once

#include <array>
#include <cmath>
#include <optional>

#include <Eigen/Core>

#include "calib/camera.h"

namespace artiface::calib {

struct ViewCamera {
  /// fx, fy, cx, cy, distortion and sensor size.
  Intrinsics intrinsics;
  /// Skew (pixels per unit of normalised y added to u); 0 for a physical camera.
  double skew_px = 0;
  /// x_cam = cam_from_world * [x_world; 1]. Linear part orthogonal, determinant +1 or -1.
  Eigen::Matrix<double, 3, 4> cam_from_world = Eigen::Matrix<double, 3, 4>::Identity();

  /// Projects a world point (mm) to pixels; nothing if it is behind the camera.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& point_in_world) const;
  /// The 3x4 matrix of the undistorted projection, K * cam_from_world.
  Eigen::Matrix<double, 3, 4> ProjectionMatrix() const;
  /// The camera centre in world coordinates.
  Eigen::Vector3d Centre() const;
};

/// The two views of a MirrorRig as ViewCameras (the profile view's is the reflected camera).
std::array<ViewCamera, 2> ViewCamerasOf(const MirrorRig& rig);

/// Intrinsic parameters in the order used by the fitting code:
/// fx fy skew cx cy k1 k2 p1 p2 k3.
constexpr int kNumIntrinsicParams = 10;

/// Distortion and pixel mapping of a point in camera coordinates, generic in the scalar
/// type so that it can be differentiated automatically. `k` holds the 10 parameters above.
template <typename T>
Eigen::Matrix<T, 2, 1> ProjectWithParams(const T* k, const T& x_cam, const T& y_cam,
                                         const T& z_cam) {
  const T x = x_cam / z_cam;
  const T y = y_cam / z_cam;
  const T r2 = x * x + y * y;
  const T radial = T(1.0) + r2 * (k[5] + r2 * (k[6] + r2 * k[9]));
  const T xd = x * radial + T(2.0) * k[7] * x * y + k[8] * (r2 + T(2.0) * x * x);
  const T yd = y * radial + k[7] * (r2 + T(2.0) * y * y) + T(2.0) * k[8] * x * y;
  Eigen::Matrix<T, 2, 1> out;
  out(0) = k[0] * xd + k[2] * yd + k[3];
  out(1) = k[1] * yd + k[4];
  return out;
}

/// The rotation of the unit quaternion (1, w/2) normalised: a smooth local parametrisation
/// of rotations near the identity (R ~ I + [w]x for small w).
template <typename T>
Eigen::Matrix<T, 3, 3> SmallRotation(const T* w) {
  const T a = T(1.0), b = T(0.5) * w[0], c = T(0.5) * w[1], d = T(0.5) * w[2];
  const T s = T(1.0) / (a * a + b * b + c * c + d * d);
  Eigen::Matrix<T, 3, 3> r;
  r(0, 0) = (a * a + b * b - c * c - d * d) * s;
  r(0, 1) = T(2.0) * (b * c - a * d) * s;
  r(0, 2) = T(2.0) * (b * d + a * c) * s;
  r(1, 0) = T(2.0) * (b * c + a * d) * s;
  r(1, 1) = (a * a - b * b + c * c - d * d) * s;
  r(1, 2) = T(2.0) * (c * d - a * b) * s;
  r(2, 0) = T(2.0) * (b * d - a * c) * s;
  r(2, 1) = T(2.0) * (c * d + a * b) * s;
  r(2, 2) = (a * a - b * b - c * c + d * d) * s;
  return r;
}

/// The 10 fitting parameters of a ViewCamera's intrinsics.
std::array<double, kNumIntrinsicParams> IntrinsicParams(const ViewCamera& camera);
/// Sets a ViewCamera's intrinsics (and skew) from the 10 fitting parameters.
void SetIntrinsicParams(const double* k, ViewCamera& camera);

}  // namespace artiface::calib
