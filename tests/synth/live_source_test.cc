#include "synth/live_source.h"

#include <gtest/gtest.h>

#include "capture/recording.h"

namespace artiface::synth {
namespace {

TEST(SyntheticCamera, RecordsThroughTheRecorderWithDropsAndTruth) {
  SceneOptions o;
  o.seed = 4;
  auto renderer =
      std::make_shared<const SceneRenderer>(DefaultRig(320, 180), DefaultBeadLayout(), o);
  const auto session = GenerateSession({"a", "i"}, 5, 1);
  LiveSourceOptions lo;
  lo.fps = 50;
  lo.drop_every = 3;
  SyntheticCameraSource camera(renderer, session, lo);
  camera.Open();
  camera.Start();
  const auto dir = std::filesystem::path(ARTIFACE_BINARY_DIR) / "test_tmp" / "live";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto path = dir / "live.afv";
  std::vector<int64_t> sequences;
  std::vector<cv::Mat> images;
  {
    capture::Recorder rec(path, camera.width(), camera.height(), camera.format());
    capture::Frame f;
    while (camera.Read(f)) {
      EXPECT_EQ(camera.last_truth().frame, f.sequence);
      rec.Write(f);
      sequences.push_back(f.sequence);
      images.push_back(f.image.clone());
    }
    camera.Stop();
  }
  // 10 scene frames, one dropped after every 3 delivered: 0 1 2 _ 4 5 6 _ 8 9.
  EXPECT_EQ(sequences, (std::vector<int64_t>{0, 1, 2, 4, 5, 6, 8, 9}));
  capture::RecordingReader reader(path);
  reader.Open();
  ASSERT_EQ(reader.FrameCount(), 8);
  for (int64_t i = 0; i < 8; ++i) {
    const capture::Frame f = reader.ReadAt(i);
    EXPECT_EQ(f.sequence, sequences[static_cast<size_t>(i)]);
    EXPECT_EQ(f.timestamp_ns, sequences[static_cast<size_t>(i)] * 20'000'000);
    EXPECT_EQ(cv::norm(f.image, images[static_cast<size_t>(i)], cv::NORM_INF), 0);
  }
  const auto log = capture::ReadFrameLog(capture::Recorder::FrameLogPath(path));
  ASSERT_EQ(log.size(), 8u);
  EXPECT_EQ(log[3].dropped_before, 1);
  EXPECT_EQ(log[6].dropped_before, 1);
  EXPECT_EQ(log[5].dropped_before, 0);
  // Random access renders the same image as sequential delivery.
  EXPECT_EQ(cv::norm(camera.ReadAt(5).image, images[4], cv::NORM_INF), 0);
}

}  // namespace
}  // namespace artiface::synth
