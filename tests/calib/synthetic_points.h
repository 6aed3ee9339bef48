// Test helper: a mirror-stereo station and a two-faced calibration object, projected
// exactly (no images) with optional Gaussian pixel noise.
#pragma once

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "calib/calib_object.h"
#include "calib/calibrate.h"
#include "calib/camera.h"

namespace artiface::calib::testing {

/// f = 2400 px at 1280x720, face centre near (-80, 0, 600) mm, a 45 degree mirror through
/// (100, 0, 600): a 15 cm volume spans about 600 px (front) and 460 px (profile).
inline MirrorRig StationRig() {
  MirrorRig rig;
  rig.camera.fx_px = 2400;
  rig.camera.fy_px = 2398;
  rig.camera.cx_px = 643.5;
  rig.camera.cy_px = 356.2;
  rig.camera.k1 = -0.12;
  rig.camera.k2 = 0.3;
  rig.camera.p1 = 0.0008;
  rig.camera.p2 = -0.0005;
  rig.mirror_in_world.normal = Eigen::Vector3d(-1, 0.02, -1).normalized();
  rig.mirror_in_world.offset_mm = rig.mirror_in_world.normal.dot(Eigen::Vector3d(100, 0, 600));
  rig.front = {0, 0, 640, 720};
  rig.profile = {640, 0, 640, 720};
  return rig;
}

/// Three faces of a box, `n` x `n` points each: the face z = 0 (ids 0.., outward normal -z,
/// seen by the camera), the face x = side (ids 100.., +x, seen in the mirror) and the face
/// y = 0 (ids 200.., -y, tilted so that both views see it): each view sees two planes.
inline CalibObject TwoFaceObject(int n = 6, double side_mm = 80) {
  CalibObject o;
  o.name = "two_faces";
  o.detection = DetectionKind::kDots;
  o.dot_diameter_mm = 3;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double a = side_mm * (i + 0.5) / n, b = side_mm * (j + 0.5) / n;
      o.points_mm[i * n + j] = Eigen::Vector3d(a, b, 0);
      o.points_mm[100 + i * n + j] = Eigen::Vector3d(side_mm, b, a);
      o.points_mm[200 + i * n + j] = Eigen::Vector3d(a, 0, b);
    }
  }
  return o;
}

/// The object's pose in frame k of a sequence that moves it through the face volume.
inline Rigid3 WorldFromObject(int k, int count, double side_mm = 80) {
  const double t = count > 1 ? static_cast<double>(k) / (count - 1) : 0.5;
  const double yaw = 0.25 * std::sin(5.1 * t);
  const double pitch = 0.18 * std::sin(7.3 * t + 1);
  const double roll = 0.18 * std::cos(3.7 * t);
  // Tilt the top face (-y) by 35 degrees towards the bisector of the two viewing directions.
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(35 * std::numbers::pi / 180, Eigen::Vector3d(0.61, 0, 0.79).normalized())
          .toRotationMatrix();
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix() *
                            tilt;
  const Eigen::Vector3d centre(-80 + 45 * std::sin(9.1 * t), 40 * std::cos(6.7 * t),
                               600 + 45 * std::sin(4.3 * t + 0.5));
  Rigid3 pose;
  pose.rotation = r;
  pose.translation = centre - r * Eigen::Vector3d(side_mm / 2, side_mm / 2, side_mm / 2);
  return pose;
}

/// Is a point on a face with outward normal `normal_in_world` seen (front-facing) by a
/// camera centred at `centre`?
inline bool FacesCamera(const Eigen::Vector3d& p, const Eigen::Vector3d& normal_in_world,
                        const Eigen::Vector3d& centre) {
  return normal_in_world.dot(centre - p) > 0.15 * (centre - p).norm();
}

/// Exact projections of the object's visible points, plus noise of `sigma_px` per
/// coordinate. `truth_noise` receives the noise vectors added (for the floor).
inline std::vector<FrameObservations> ObserveSequence(const MirrorRig& rig,
                                                      const CalibObject& object, int frames,
                                                      double sigma_px, unsigned seed,
                                                      std::vector<Eigen::Vector2d>* noise_front,
                                                      std::vector<Eigen::Vector2d>* noise_profile) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, sigma_px);
  const Eigen::Vector3d cam_centre = rig.cam_from_world.Inverse().translation;
  const Eigen::Vector3d virtual_centre = rig.mirror_in_world.Reflect(cam_centre);
  std::vector<FrameObservations> out;
  for (int k = 0; k < frames; ++k) {
    const Rigid3 pose = WorldFromObject(k, frames);
    FrameObservations f;
    f.frame_index = k;
    for (const auto& [id, p_obj] : object.points_mm) {
      const Eigen::Vector3d p = pose * p_obj;
      const Eigen::Vector3d normal = pose.rotation * (id < 100   ? Eigen::Vector3d(0, 0, -1)
                                                      : id < 200 ? Eigen::Vector3d(1, 0, 0)
                                                                 : Eigen::Vector3d(0, -1, 0));
      for (View v : {View::kFront, View::kProfile}) {
        const Eigen::Vector3d c = v == View::kFront ? cam_centre : virtual_centre;
        if (!FacesCamera(p, normal, c)) continue;
        auto px = Project(rig, v, p);
        if (!px || !rig.Region(v).Contains(*px)) continue;
        const Eigen::Vector2d n(g(rng), g(rng));
        auto* sink = v == View::kFront ? noise_front : noise_profile;
        if (sink) sink->push_back(n);
        f.views[static_cast<int>(v)].push_back({id, *px + n});
      }
    }
    out.push_back(f);
  }
  return out;
}

}  // namespace artiface::calib::testing
