// The dots' second pass (calib/dot_model.h): exact pixel coverage of a polygon, the bias of a
// dot's centroid against an independently rendered dot, and the dots' surface normals.
#include "calib/dot_model.h"

#include <cmath>
#include <numbers>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "calib/calib_object.h"
#include "calib/detect.h"
#include "synth/calibration/calibration_scene.h"
#include "util/error.h"

namespace artiface::calib {
namespace {

using ::testing::HasSubstr;

TEST(PolygonCoverage, RectangleIsExact) {
  const std::vector<Eigen::Vector2d> rect = {{0.2, -0.3}, {2.7, -0.3}, {2.7, 1.1}, {0.2, 1.1}};
  std::vector<double> c;
  PolygonCoverage(rect, -1, -1, 5, 4, &c);  // pixels x -1..3, y -1..2
  double sum = 0;
  for (double v : c) sum += v;
  EXPECT_NEAR(sum, 2.5 * 1.4, 1e-12);
  auto at = [&](int x, int y) { return c[static_cast<size_t>(y + 1) * 5 + (x + 1)]; };
  EXPECT_NEAR(at(1, 0), 0.8, 1e-12);        // x fully, y from -0.3 to 0.5
  EXPECT_NEAR(at(0, 0), 0.3 * 0.8, 1e-12);  // x from 0.2 to 0.5
  EXPECT_NEAR(at(3, 1), 0.2 * 0.6, 1e-12);  // x 2.5..2.7, y 0.5..1.1
  EXPECT_EQ(at(-1, -1), 0.0);
}

ViewCamera TestCamera() {
  ViewCamera cam;
  cam.intrinsics.fx_px = cam.intrinsics.fy_px = 2400;
  cam.intrinsics.cx_px = 640;
  cam.intrinsics.cy_px = 360;
  return cam;
}

/// The dot rendered independently of PolygonCoverage: each pixel point-sampled on a regular
/// n x n grid by casting the sample's ray onto the dot's plane.
cv::Mat RenderDot(const ViewCamera& cam, const Eigen::Vector3d& centre,
                  const Eigen::Vector3d& normal, double radius, int n) {
  cv::Mat img(720, 1280, CV_64F, cv::Scalar(215));
  const auto c = cam.Project(centre);
  const Eigen::Vector3d nn = normal.normalized();
  for (int y = static_cast<int>(c->y()) - 15; y <= static_cast<int>(c->y()) + 15; ++y) {
    for (int x = static_cast<int>(c->x()) - 15; x <= static_cast<int>(c->x()) + 15; ++x) {
      int inside = 0;
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
          const double u = x - 0.5 + (i + 0.5) / n, v = y - 0.5 + (j + 0.5) / n;
          const Eigen::Vector3d ray((u - 640) / 2400, (v - 360) / 2400, 1);
          const double t = nn.dot(centre) / nn.dot(ray);
          if ((t * ray - centre).norm() <= radius) ++inside;
        }
      }
      img.at<double>(y, x) = 215 - 190.0 * inside / (n * n);
    }
  }
  return img;
}

TEST(DotCentroidBias, FrontoParallelDiscOnAPixelCentreHasNone) {
  const ViewCamera cam = TestCamera();
  // Centre on the optical axis: the projection is at (640, 360), a pixel centre.
  const auto b = DotCentroidBias(cam, {0, 0, 600}, {0, 0, 1}, 1.0);
  ASSERT_TRUE(b);
  EXPECT_LT(b->norm(), 1e-9);
}

TEST(DotCentroidBias, CorrectsAnIndependentlyRenderedObliqueDot) {
  const ViewCamera cam = TestCamera();
  ViewRegion whole;
  whole.x = 0;
  whole.y = 0;
  whole.width = 1280;
  whole.height = 720;
  double before = 0, after = 0;
  int count = 0;
  for (int k = 0; k < 12; ++k) {
    // Off-axis dots of 1 mm radius (4 px) on planes tilted by up to 60 degrees, at sub-pixel
    // phases spread over the pixel.
    const Eigen::Vector3d centre(-60 + 11.3 * k, 35 - 6.7 * k, 560 + 7.1 * k);
    const double tilt = (10 + 4.5 * k) * std::numbers::pi / 180, az = 0.9 * k;
    const Eigen::Vector3d normal(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az),
                                 -std::cos(tilt));
    const cv::Mat img = RenderDot(cam, centre, normal, 1.0, 64);
    const Eigen::Vector2d truth = *cam.Project(centre);
    const auto measured = DotCentroid(img, truth + Eigen::Vector2d(0.7, -0.4), 12, 4, whole);
    ASSERT_TRUE(measured) << k;
    const auto bias = DotCentroidBias(cam, centre, normal, 1.0);
    ASSERT_TRUE(bias) << k;
    before += (*measured - truth).squaredNorm();
    after += (*measured - *bias - truth).squaredNorm();
    ++count;
  }
  before = std::sqrt(before / count);
  after = std::sqrt(after / count);
  std::printf("centroid vs projected centre: %.5f px RMS, corrected %.5f px RMS\n", before, after);
  EXPECT_GT(before, 0.003);  // the bias is there to be removed
  EXPECT_LT(after, 0.0008);  // the 64x64 point sampling's own error is of this order
}

TEST(DotNormals, FromTheFileOrFromNeighbours) {
  synth::CalibrationSceneOptions o;
  o.kind = DetectionKind::kDots;
  const CalibObject given = synth::MakeCalibrationScene(o).object;
  ASSERT_EQ(given.normals.size(), given.points_mm.size());
  CalibObject bare = given;
  bare.normals.clear();
  const auto estimated = DotNormals(bare);
  EXPECT_EQ(estimated.size(), given.points_mm.size());  // every dot of the box's faces
  for (const auto& [id, n] : estimated) {
    EXPECT_NEAR(std::abs(n.dot(given.normals.at(id))), 1.0, 1e-9) << id;
  }
  // Round trip of the 'normal' lines.
  const CalibObject back = ParseCalibObject(CalibObjectToText(given), "o.txt");
  EXPECT_EQ(back.normals.size(), given.normals.size());
}

TEST(DotNormals, MalformedNormalLinesNameTheLine) {
  const std::string base =
      "artiface-calibration-object 1\ndetection dots\ndot_diameter_mm 3\n"
      "point 1 0 0 0\npoint 2 1 0 0\npoint 3 0 1 0\npoint 4 0 0 1\npoint 5 1 1 0\n"
      "point 6 1 0 1\n";
  auto error = [&](const std::string& extra) {
    try {
      ParseCalibObject(base + extra, "o.txt");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_THAT(error("normal 9 0 0 1\n"), HasSubstr("o.txt:10: normal of point 9, which is not"));
  EXPECT_THAT(error("normal 1 0 0 0\n"), HasSubstr("o.txt:10: normal of point 1: not a direction"));
  EXPECT_THAT(error("normal 1 0 0\n"), HasSubstr("o.txt:10: expected 'normal <point_id>"));
  EXPECT_THAT(error("normal 1 0 0 1\nnormal 1 0 1 0\n"), HasSubstr("o.txt:11: second normal"));
  EXPECT_EQ(error("normal 1 0 0 2\n"), "(no error)");
}

}  // namespace
}  // namespace artiface::calib
