#include "calib/view_camera.h"

#include <Eigen/LU>

namespace artiface::calib {

std::optional<Eigen::Vector2d> ViewCamera::Project(const Eigen::Vector3d& point_in_world) const {
  const Eigen::Vector3d p = cam_from_world * point_in_world.homogeneous();
  if (p.z() <= 1e-9) return std::nullopt;
  const std::array<double, kNumIntrinsicParams> k = IntrinsicParams(*this);
  return ProjectWithParams<double>(k.data(), p.x(), p.y(), p.z());
}

Eigen::Matrix<double, 3, 4> ViewCamera::ProjectionMatrix() const {
  Eigen::Matrix3d k = intrinsics.K();
  k(0, 1) = skew_px;
  return k * cam_from_world;
}

Eigen::Vector3d ViewCamera::Centre() const {
  return -cam_from_world.leftCols<3>().inverse() * cam_from_world.col(3);
}

std::array<ViewCamera, 2> ViewCamerasOf(const MirrorRig& rig) {
  std::array<ViewCamera, 2> out;
  for (View v : {View::kFront, View::kProfile}) {
    ViewCamera& c = out[static_cast<int>(v)];
    c.intrinsics = rig.camera;
    c.cam_from_world = rig.CamFromWorld(v);
  }
  return out;
}

std::array<double, kNumIntrinsicParams> IntrinsicParams(const ViewCamera& c) {
  const Intrinsics& k = c.intrinsics;
  return {k.fx_px, k.fy_px, c.skew_px, k.cx_px, k.cy_px, k.k1, k.k2, k.p1, k.p2, k.k3};
}

void SetIntrinsicParams(const double* p, ViewCamera& c) {
  Intrinsics& k = c.intrinsics;
  k.fx_px = p[0];
  k.fy_px = p[1];
  c.skew_px = p[2];
  k.cx_px = p[3];
  k.cy_px = p[4];
  k.k1 = p[5];
  k.k2 = p[6];
  k.p1 = p[7];
  k.p2 = p[8];
  k.k3 = p[9];
}

}  // namespace artiface::calib
