#include "calib/camera.h"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

namespace artiface::calib {
namespace {

MirrorRig TestRig() {
  MirrorRig rig;
  rig.camera.k1 = -0.12;
  rig.camera.k2 = 0.05;
  rig.camera.p1 = 0.001;
  rig.camera.p2 = -0.0007;
  rig.camera.k3 = 0.01;
  // Camera at the origin looking along +z, the face near (-60, 0, 600); a mirror at 45 degrees
  // to its right, through (100, 0, 600), shows the face's profile to the camera.
  rig.mirror_in_world.normal = Eigen::Vector3d(-1, 0, -1).normalized();
  rig.mirror_in_world.offset_mm = rig.mirror_in_world.normal.dot(Eigen::Vector3d(100, 0, 600));
  return rig;
}

TEST(Camera, ProjectionMatchesOpenCV) {
  const MirrorRig rig = TestRig();
  const cv::Matx33d K(rig.camera.fx_px, 0, rig.camera.cx_px, 0, rig.camera.fy_px, rig.camera.cy_px,
                      0, 0, 1);
  const cv::Vec<double, 5> dist(rig.camera.k1, rig.camera.k2, rig.camera.p1, rig.camera.p2,
                                rig.camera.k3);
  std::vector<cv::Point3d> pts{{10, 20, 500}, {-80, 40, 700}, {120, -90, 450}};
  std::vector<cv::Point2d> ref;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, dist, ref);
  for (size_t i = 0; i < pts.size(); ++i) {
    auto p = Project(rig, View::kFront, Eigen::Vector3d(pts[i].x, pts[i].y, pts[i].z));
    ASSERT_TRUE(p.has_value());
    EXPECT_NEAR(p->x(), ref[i].x, 1e-9);
    EXPECT_NEAR(p->y(), ref[i].y, 1e-9);
  }
}

TEST(Camera, MirrorViewIsReflectedCameraWithNegativeDeterminant) {
  const MirrorRig rig = TestRig();
  const Eigen::Matrix<double, 3, 4> m = rig.CamFromWorld(View::kProfile);
  EXPECT_NEAR(m.leftCols<3>().determinant(), -1.0, 1e-12);
  const Eigen::Vector3d x(20, -10, 580);
  const Eigen::Vector3d reflected = rig.mirror_in_world.Reflect(x);
  EXPECT_NEAR((rig.mirror_in_world.Reflect(reflected) - x).norm(), 0, 1e-12);
  // The profile view of x is the front view of its mirror image.
  auto via_mirror = Project(rig, View::kProfile, x);
  auto direct_of_image = ProjectFromCamera(rig.camera, rig.cam_from_world * reflected);
  ASSERT_TRUE(via_mirror && direct_of_image);
  EXPECT_NEAR((*via_mirror - *direct_of_image).norm(), 0, 1e-9);
  // A point behind the mirror cannot be seen in it.
  EXPECT_FALSE(Project(rig, View::kProfile, Eigen::Vector3d(400, 0, 600)).has_value());
}

TEST(Camera, UndistortInvertsDistort) {
  const MirrorRig rig = TestRig();
  for (double x : {-0.4, -0.1, 0.0, 0.2, 0.35}) {
    for (double y : {-0.25, 0.0, 0.3}) {
      const Eigen::Vector2d n(x, y);
      const Eigen::Vector2d back = UndistortToNormalised(rig.camera, DistortAndMap(rig.camera, n));
      EXPECT_NEAR((back - n).norm(), 0, 1e-10) << x << "," << y;
    }
  }
}

}  // namespace
}  // namespace artiface::calib
