#include <regex>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calib/calib_object.h"
#include "calib/rig_io.h"
#include "util/error.h"

namespace artiface::calib {
namespace {

using ::testing::HasSubstr;

template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

RigFile ExampleRig() {
  RigFile r;
  r.name = "bench station";
  r.rig.camera.fx_px = 1510;
  r.rig.camera.fy_px = 1505;
  r.rig.camera.k1 = -0.08;
  r.rig.front = {0, 0, 640, 720};
  r.rig.profile = {640, 0, 640, 720};
  r.rig.mirror_in_world.normal = Eigen::Vector3d(-1, 0, -1).normalized();
  r.rig.mirror_in_world.offset_mm = -700 / std::sqrt(2.0);
  r.has_nominal_geometry = true;
  return r;
}

TEST(RigIo, RoundTrips) {
  const RigFile r = ExampleRig();
  const RigFile back = ParseRig(RigToJson(r), "mem.json");
  EXPECT_EQ(back.name, "bench station");
  EXPECT_DOUBLE_EQ(back.rig.camera.fx_px, 1510);
  EXPECT_DOUBLE_EQ(back.rig.camera.k1, -0.08);
  EXPECT_EQ(back.rig.profile.x, 640);
  EXPECT_TRUE(back.has_nominal_geometry);
  EXPECT_NEAR((back.rig.mirror_in_world.normal - r.rig.mirror_in_world.normal).norm(), 0, 1e-15);
  EXPECT_NEAR(back.rig.mirror_in_world.offset_mm, r.rig.mirror_in_world.offset_mm, 1e-12);
}

TEST(RigIo, ErrorsNameLineAndField) {
  EXPECT_THAT(ErrorOf([] { ParseRig("{\n \"format\": \"artiface-rig\",\n oops }", "r.json"); }),
              HasSubstr("r.json:3:"));
  std::string text = RigToJson(ExampleRig());
  const std::string bad_fx =
      std::regex_replace(text, std::regex("\"fx_px\": [0-9.e+]+"), "\"fx_px\": -3");
  EXPECT_THAT(ErrorOf([&] { ParseRig(bad_fx, "r.json"); }), HasSubstr("camera.fx_px"));
  const std::string bad_region =
      std::regex_replace(text, std::regex("\"width\": 640"), "\"width\": 900");
  EXPECT_THAT(ErrorOf([&] { ParseRig(bad_region, "r.json"); }), HasSubstr("views."));
  const std::string no_views = std::regex_replace(text, std::regex("\"views\""), "\"vews\"");
  EXPECT_THAT(ErrorOf([&] { ParseRig(no_views, "r.json"); }), HasSubstr("'views': missing"));
}

constexpr const char* kDotsObject = R"(artiface-calibration-object 1
name test_dots
detection dots
dot_diameter_mm 4
point 0 0 0 0
point 1 50 0 0
point 2 0 50 0
point 3 0 0 50   # off the plane
point 4 50 50 0
point 5 50 0 50
point 6 0 50 50
)";

TEST(CalibObjectIo, ParsesAndRoundTrips) {
  const CalibObject o = ParseCalibObject(kDotsObject, "o.txt");
  EXPECT_EQ(o.name, "test_dots");
  EXPECT_EQ(o.detection, DetectionKind::kDots);
  ASSERT_EQ(o.points_mm.size(), 7u);
  EXPECT_DOUBLE_EQ(o.Point(3).z(), 50);
  const CalibObject back = ParseCalibObject(CalibObjectToText(o), "o2.txt");
  EXPECT_EQ(back.points_mm.size(), 7u);
  EXPECT_DOUBLE_EQ(back.dot_diameter_mm, 4);
}

TEST(CalibObjectIo, ArucoObject) {
  std::string t = "artiface-calibration-object 1\ndetection aruco DICT_4X4_50\n";
  for (int i = 0; i < 8; ++i) {
    t += "point " + std::to_string(i) + " " + std::to_string(i % 2 * 20) + " " +
         std::to_string(i / 2 % 2 * 20) + " " + std::to_string(i / 4 * 20) + "\n";
  }
  t += "marker 7 0 1 3 2\nmarker 3 4 5 7 6\n";
  const CalibObject o = ParseCalibObject(t, "a.txt");
  ASSERT_EQ(o.markers.size(), 2u);
  EXPECT_EQ(o.markers[0].marker_id, 7);
  EXPECT_EQ(o.markers[1].corner_point_ids[3], 6);
  EXPECT_THAT(ErrorOf([&] { ParseCalibObject(t + "marker 60 0 1 2 3\n", "a.txt"); }),
              HasSubstr("marker 60 is not in DICT_4X4_50"));
  EXPECT_THAT(ErrorOf([&] { ParseCalibObject(t + "marker 9 0 1 2 99\n", "a.txt"); }),
              HasSubstr("a.txt:13: marker 9 names point 99"));
}

TEST(CalibObjectIo, MalformedFilesNameTheLine) {
  const std::string base = kDotsObject;
  EXPECT_THAT(ErrorOf([&] { ParseCalibObject(base + "point 7 1 2\n", "o.txt"); }),
              HasSubstr("o.txt:12: expected 'point <id>"));
  EXPECT_THAT(ErrorOf([&] { ParseCalibObject(base + "point 2 1 2 3\n", "o.txt"); }),
              HasSubstr("o.txt:12: duplicate point id 2 (first on line 7)"));
  EXPECT_THAT(ErrorOf([&] { ParseCalibObject(base + "pint 8 1 2 3\n", "o.txt"); }),
              HasSubstr("o.txt:12: unknown keyword 'pint'"));
  EXPECT_THAT(ErrorOf([] { ParseCalibObject("hello\n", "o.txt"); }),
              HasSubstr("o.txt:1: expected the header"));
  EXPECT_THAT(ErrorOf([] {
                ParseCalibObject("artiface-calibration-object 1\ndetection aruco DICT_9X9\n",
                                 "o.txt");
              }),
              HasSubstr("o.txt:2: unknown ArUco dictionary 'DICT_9X9'"));
  EXPECT_THAT(ErrorOf([] {
                ParseCalibObject(
                    "artiface-calibration-object 1\ndetection dots\ndot_diameter_mm 3\n"
                    "point 1 0 0 0\npoint 2 1 0 0\n",
                    "o.txt");
              }),
              HasSubstr("only 2 points"));
}

TEST(CalibObjectIo, NonPlanarity) {
  const CalibObject o = ParseCalibObject(kDotsObject, "o.txt");
  std::vector<Eigen::Vector3d> pts;
  for (const auto& [id, p] : o.points_mm) pts.push_back(p);
  EXPECT_GT(NonPlanarity(pts), 0.2);
  for (auto& p : pts) p.z() = 0.5 * p.x() - 0.2 * p.y();
  EXPECT_LT(NonPlanarity(pts), 1e-6);
}

}  // namespace
}  // namespace artiface::calib
