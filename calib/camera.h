// The station's camera model: one pinhole camera with OpenCV's 5-coefficient lens
// distortion, and a plane mirror that makes a reflected virtual camera whose image lands in
// the same sensor image (the profile view). Units: millimetres in 3D, pixels in 2D.
// Names follow `target_from_source`: cam_from_world maps a world point into the camera.
#pragma once

#include <optional>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace artiface::calib {

/// Pinhole intrinsics and OpenCV's distortion (k1, k2, p1, p2, k3), for a sensor of
/// width x height pixels. Pixel centres are at integer coordinates (OpenCV's convention).
struct Intrinsics {
  double fx_px = 1000, fy_px = 1000, cx_px = 640, cy_px = 360;
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  int width_px = 1280, height_px = 720;

  Eigen::Matrix3d K() const;
};

/// A rigid transform x_target = rotation * x_source + translation.
struct Rigid3 {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return rotation * x + translation; }
  Rigid3 Inverse() const;
  Rigid3 operator*(const Rigid3& other) const;
};

/// A plane {x : normal . x = offset_mm}, |normal| = 1.
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
  double offset_mm = 0;

  /// The mirror image of a point.
  Eigen::Vector3d Reflect(const Eigen::Vector3d& x) const {
    return x - 2.0 * (normal.dot(x) - offset_mm) * normal;
  }
  /// The 3x3 linear part (I - 2 n n^T, determinant -1) and translation (2 d n) of Reflect.
  Eigen::Matrix3d ReflectionLinear() const;
  Eigen::Vector3d ReflectionTranslation() const { return 2.0 * offset_mm * normal; }
};

/// A rectangle of the sensor image, in pixels.
struct ViewRegion {
  int x = 0, y = 0, width = 0, height = 0;
  bool Contains(const Eigen::Vector2d& p) const {
    return p.x() >= x && p.y() >= y && p.x() < x + width && p.y() < y + height;
  }
};

enum class View { kFront = 0, kProfile = 1 };
const char* ViewName(View view);

/// The physical mirror-stereo station: one camera, one mirror plane (in world coordinates),
/// and the regions of the sensor image where each view lands.
struct MirrorRig {
  Intrinsics camera;
  Rigid3 cam_from_world;
  Plane mirror_in_world;
  ViewRegion front, profile;

  const ViewRegion& Region(View view) const { return view == View::kFront ? front : profile; }
  /// The camera that sees `view`: the real camera for the front view; for the profile view
  /// the reflected virtual camera, cam_from_world composed with the mirror reflection
  /// (its linear part has determinant -1).
  Eigen::Matrix<double, 3, 4> CamFromWorld(View view) const;
};

/// Applies lens distortion to a normalised image point (x/z, y/z) and maps it to pixels.
Eigen::Vector2d DistortAndMap(const Intrinsics& k, const Eigen::Vector2d& normalised);

/// Projects a point given in camera coordinates. Returns nothing if it is behind the camera.
std::optional<Eigen::Vector2d> ProjectFromCamera(const Intrinsics& k, const Eigen::Vector3d& p_cam);

/// Projects a world point into one view. Returns nothing if the point is behind the camera
/// or, for the profile view, behind the mirror (on the camera's side of the plane's
/// reflection). The result is not clipped to the view region.
std::optional<Eigen::Vector2d> Project(const MirrorRig& rig, View view,
                                       const Eigen::Vector3d& point_in_world);

/// Removes lens distortion from a pixel by fixed-point iteration; returns the normalised
/// point (x/z, y/z).
Eigen::Vector2d UndistortToNormalised(const Intrinsics& k, const Eigen::Vector2d& pixel);

}  // namespace artiface::calib
