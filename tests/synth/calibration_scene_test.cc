// The synthetic calibration sequence: its images agree with its ground truth.
#include "synth/calibration/calibration_scene.h"

#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/aruco.hpp>
#include <opencv2/core.hpp>

#include "calib/calib_object.h"
#include "calib/detect.h"
#include "calib/rig_io.h"

namespace artiface::synth {
namespace {

TEST(CalibrationScene, DotsAreRenderedWhereTheTruthSaysWithMirrorAndDistortion) {
  CalibrationSceneOptions o;
  o.kind = calib::DetectionKind::kDots;
  o.num_frames = 3;
  o.noise_sigma_grey = 0;
  const CalibrationScene scene = MakeCalibrationScene(o);
  ASSERT_NE(scene.rig.camera.k1, 0);
  const cv::Mat img = RenderCalibrationFrame(scene, 1, o);
  for (int v = 0; v < 2; ++v) {
    ASSERT_GT(scene.truth[1].views[v].size(), 30u);
    double worst = 0;
    for (const auto& p : scene.truth[1].views[v]) {
      const auto c =
          calib::DotCentroid(img, p.pixel_px, 14, 5, scene.rig.Region(static_cast<calib::View>(v)));
      if (!c) continue;
      worst = std::max(worst, (*c - p.pixel_px).norm());
    }
    // Noise-free: the centroid of a rendered dot is its projected centre (up to the
    // perspective shift of a disk's centroid, well under 0.05 px for 3 mm dots).
    EXPECT_LT(worst, 0.05) << "view " << v;
  }
}

TEST(CalibrationScene, ProfileMarkersAreMirrored) {
  CalibrationSceneOptions o;
  o.num_frames = 2;
  const CalibrationScene scene = MakeCalibrationScene(o);
  const cv::Mat img = RenderCalibrationFrame(scene, 0, o);
  const calib::ViewRegion& r = scene.rig.profile;
  const cv::Mat roi = img(cv::Rect(r.x, r.y, r.width, r.height)).clone();
  const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> as_is, flipped_ids;
  cv::aruco::detectMarkers(roi, dict, corners, as_is);
  cv::Mat flipped;
  cv::flip(roi, flipped, 1);
  cv::aruco::detectMarkers(flipped, dict, corners, flipped_ids);
  // Almost none as they are (a mirrored code can read as another id), most once flipped.
  EXPECT_GE(flipped_ids.size(), 6u);
  EXPECT_LT(3 * as_is.size(), flipped_ids.size());
}

TEST(CalibrationScene, NoiseHasTheRequestedSigma) {
  CalibrationSceneOptions o;
  o.num_frames = 1;
  const CalibrationScene scene = MakeCalibrationScene(o);
  const cv::Mat img = RenderCalibrationFrame(scene, 0, o);
  cv::Scalar mean, sd;
  cv::meanStdDev(img(cv::Rect(0, 0, 60, 60)), mean, sd);  // background corner
  EXPECT_NEAR(sd[0], 2.0, 0.2);
}

TEST(CalibrationScene, WritesAReadableSequence) {
  const auto dir = std::filesystem::temp_directory_path() / "artiface_synth_calibration_test";
  std::filesystem::remove_all(dir);
  CalibrationSceneOptions o;
  o.kind = calib::DetectionKind::kDots;
  o.num_frames = 2;
  const CalibrationScene scene = MakeCalibrationScene(o);
  WriteCalibrationSequence(dir, scene, o);
  EXPECT_TRUE(std::filesystem::exists(dir / "frame_0001.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "truth.json"));
  const calib::RigFile rig = calib::LoadRig(dir / "rig.json");
  EXPECT_TRUE(rig.has_nominal_geometry);
  EXPECT_EQ(rig.rig.profile.x, 640);
  const calib::CalibObject obj = calib::LoadCalibObject(dir / "object.txt");
  EXPECT_EQ(obj.points_mm.size(), scene.object.points_mm.size());
  const auto seeds = calib::LoadSeeds(dir / "seeds.txt", obj);
  EXPECT_EQ(seeds.size(), 2u * 2u * static_cast<size_t>(o.seeds_per_view));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace artiface::synth
