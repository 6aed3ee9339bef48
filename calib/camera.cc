#include "calib/camera.h"

namespace artiface::calib {

Eigen::Matrix3d Intrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx_px, 0, cx_px, 0, fy_px, cy_px, 0, 0, 1;
  return k;
}

Rigid3 Rigid3::Inverse() const {
  Rigid3 inv;
  inv.rotation = rotation.transpose();
  inv.translation = -(inv.rotation * translation);
  return inv;
}

Rigid3 Rigid3::operator*(const Rigid3& other) const {
  Rigid3 out;
  out.rotation = rotation * other.rotation;
  out.translation = rotation * other.translation + translation;
  return out;
}

Eigen::Matrix3d Plane::ReflectionLinear() const {
  return Eigen::Matrix3d::Identity() - 2.0 * normal * normal.transpose();
}

const char* ViewName(View view) { return view == View::kFront ? "front" : "profile"; }

Eigen::Matrix<double, 3, 4> MirrorRig::CamFromWorld(View view) const {
  Eigen::Matrix<double, 3, 4> m;
  if (view == View::kFront) {
    m.leftCols<3>() = cam_from_world.rotation;
    m.col(3) = cam_from_world.translation;
  } else {
    m.leftCols<3>() = cam_from_world.rotation * mirror_in_world.ReflectionLinear();
    m.col(3) = cam_from_world.rotation * mirror_in_world.ReflectionTranslation() +
               cam_from_world.translation;
  }
  return m;
}

Eigen::Vector2d DistortAndMap(const Intrinsics& k, const Eigen::Vector2d& n) {
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k.k1 + r2 * (k.k2 + r2 * k.k3));
  const double xd = x * radial + 2 * k.p1 * x * y + k.p2 * (r2 + 2 * x * x);
  const double yd = y * radial + k.p1 * (r2 + 2 * y * y) + 2 * k.p2 * x * y;
  return {k.fx_px * xd + k.cx_px, k.fy_px * yd + k.cy_px};
}

std::optional<Eigen::Vector2d> ProjectFromCamera(const Intrinsics& k, const Eigen::Vector3d& p) {
  if (p.z() <= 1e-9) return std::nullopt;
  return DistortAndMap(k, Eigen::Vector2d(p.x() / p.z(), p.y() / p.z()));
}

std::optional<Eigen::Vector2d> Project(const MirrorRig& rig, View view,
                                       const Eigen::Vector3d& point_in_world) {
  if (view == View::kProfile) {
    // A point seen in the mirror must lie on the same side of the mirror as the camera.
    const Eigen::Vector3d camera_centre = rig.cam_from_world.Inverse().translation;
    const Plane& m = rig.mirror_in_world;
    const double side_cam = m.normal.dot(camera_centre) - m.offset_mm;
    const double side_pt = m.normal.dot(point_in_world) - m.offset_mm;
    if (side_cam * side_pt <= 0) return std::nullopt;
  }
  const Eigen::Vector3d p_cam = rig.CamFromWorld(view) * point_in_world.homogeneous();
  return ProjectFromCamera(rig.camera, p_cam);
}

Eigen::Vector2d UndistortToNormalised(const Intrinsics& k, const Eigen::Vector2d& pixel) {
  const Eigen::Vector2d d((pixel.x() - k.cx_px) / k.fx_px, (pixel.y() - k.cy_px) / k.fy_px);
  Eigen::Vector2d n = d;
  for (int it = 0; it < 50; ++it) {
    const double x = n.x(), y = n.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k.k1 + r2 * (k.k2 + r2 * k.k3));
    const double dx = 2 * k.p1 * x * y + k.p2 * (r2 + 2 * x * x);
    const double dy = k.p1 * (r2 + 2 * y * y) + 2 * k.p2 * x * y;
    const Eigen::Vector2d next((d.x() - dx) / radial, (d.y() - dy) / radial);
    if ((next - n).squaredNorm() < 1e-30) {
      n = next;
      break;
    }
    n = next;
  }
  return n;
}

}  // namespace artiface::calib
