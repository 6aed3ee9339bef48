#include "synth/session_writer.h"

#include <gtest/gtest.h>

#include "capture/recording.h"
#include "synth/ground_truth.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::synth {
namespace {

TEST(SessionWriter, WritesVideoStationFilesAndConsistentTruth) {
  const auto dir = std::filesystem::path(ARTIFACE_BINARY_DIR) / "test_tmp" / "session_writer";
  std::filesystem::remove_all(dir);
  SessionSpec spec;
  spec.out_dir = dir;
  spec.items = {"a", "ufu"};
  spec.frames_per_item = 4;
  spec.seed = 5;
  spec.width_px = 320;
  spec.height_px = 180;
  spec.scene.occlusions.push_back(ParseOcclusion("skin03:lost:5"));
  const SessionSummary s = WriteSyntheticSession(spec);
  EXPECT_EQ(s.frames, 8);
  capture::RecordingReader video(dir / "session.afv");
  video.Open();
  ASSERT_EQ(video.FrameCount(), 8);
  EXPECT_EQ(video.width(), 320);
  EXPECT_EQ(video.TimestampAt(3), 50'000'000);  // 60 fps
  const calib::MirrorRig rig = RigFromJson(ReadFile(dir / "rig.json"), "rig.json");
  const BeadLayout layout = BeadLayoutFromJson(ReadFile(dir / "beads.json"), "beads.json");
  EXPECT_EQ(layout.skin.size(), 32u);
  const auto rows = ReadTruthPoints(dir / "truth_points.csv");
  ASSERT_EQ(rows.size(), 8u * 69);
  double worst = 0;
  for (const auto& r : rows) {
    for (int v = 0; v < 2; ++v) {
      if (!r.projects[v]) continue;
      worst = std::max(
          worst,
          (*calib::Project(rig, static_cast<calib::View>(v), r.world_mm) - r.image_px[v]).norm());
    }
    if (r.name == "skin03") {
      EXPECT_EQ(r.lost, r.frame >= 5);
    }
  }
  EXPECT_LT(worst, 1e-6);
  // The video frame equals a fresh render of the same frame (deterministic from the seed).
  SceneOptions o = spec.scene;
  o.seed = spec.seed;
  const SceneRenderer renderer(rig, layout, o);
  const auto session = GenerateSession(spec.items, spec.frames_per_item, spec.seed);
  cv::Mat img;
  renderer.Render(6, session[6], img);
  EXPECT_EQ(cv::norm(video.ReadAt(6).image, img, cv::NORM_INF), 0);
  // Never overwritten.
  EXPECT_THROW(WriteSyntheticSession(spec), InputError);
}

TEST(SessionWriter, OcclusionOptionsAreParsedOrRefusedClearly) {
  const Occlusion a = ParseOcclusion("skin07:10:20:profile");
  EXPECT_EQ(a.marker, "skin07");
  EXPECT_EQ(a.first_frame, 10);
  EXPECT_EQ(a.last_frame, 20);
  ASSERT_TRUE(a.view.has_value());
  EXPECT_EQ(*a.view, calib::View::kProfile);
  EXPECT_TRUE(ParseOcclusion("ref2:lost:3").lost);
  for (const char* bad : {"skin07", "skin07:x:3", "skin07:5:2", "skin07:1:2:side"}) {
    try {
      ParseOcclusion(bad);
      FAIL() << bad;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace artiface::synth
