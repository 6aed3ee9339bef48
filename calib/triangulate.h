// Triangulation of a point from its two images (front and profile) with a calibrated pair
// of ViewCameras: a linear solution refined by Gauss-Newton on the reprojection error, the
// residual in pixels and the 3D covariance from the image noise.
#pragma once

#include <array>

#include <Eigen/Core>

#include "calib/view_camera.h"

namespace artiface::calib {

struct Triangulation {
  Eigen::Vector3d point_mm = Eigen::Vector3d::Zero();  // in the cameras' world frame
  /// Covariance of point_mm (mm^2) for independent image noise of pixel_sigma_px per
  /// coordinate: sigma^2 (J^T J)^-1 at the solution.
  Eigen::Matrix3d covariance_mm2 = Eigen::Matrix3d::Zero();
  /// sqrt(trace(covariance)): the RMS 3D uncertainty, mm.
  double uncertainty_mm = 0;
  /// Reprojection residual per view (projected - observed), px, and their RMS distance.
  std::array<Eigen::Vector2d, 2> residual_px{};
  double rms_residual_px = 0;
  /// False if the rays do not meet in front of both cameras.
  bool valid = false;
};

/// Triangulates one point seen at `front_px` in the front view and `profile_px` in the
/// profile view. `pixel_sigma_px` is the image noise per coordinate (e.g. the
/// calibration's residual sigma) used for the covariance.
Triangulation TriangulatePoint(const std::array<ViewCamera, 2>& cameras,
                               const Eigen::Vector2d& front_px, const Eigen::Vector2d& profile_px,
                               double pixel_sigma_px);

/// As above, with each view's own image noise (front, profile; px per coordinate): each
/// view's residuals weighted by 1/sigma^2, so the better-measured view holds the point where
/// the two rays do not meet. rms_residual_px stays the unweighted pixel RMS.
Triangulation TriangulatePoint(const std::array<ViewCamera, 2>& cameras,
                               const Eigen::Vector2d& front_px, const Eigen::Vector2d& profile_px,
                               const std::array<double, 2>& view_sigma_px);

/// The normalised, undistorted image point (x/z, y/z in the camera) of a pixel.
Eigen::Vector2d NormalisedFromPixel(const ViewCamera& camera, const Eigen::Vector2d& pixel);

}  // namespace artiface::calib
