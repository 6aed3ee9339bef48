#include "capture/async_recorder.h"

#include <gtest/gtest.h>

#include "tests/capture/test_frames.h"

namespace artiface::capture {
namespace {

using testing::TempDir;
using testing::TestFrame;

TEST(AsyncRecorder, BlockingModeKeepsEveryFrame) {
  const auto path = TempDir("async_block") / "a.afv";
  AsyncRecorderOptions o;
  o.queue_frames = 2;
  o.drop_when_full = false;
  {
    AsyncRecorder rec(path, 160, 96, PixelFormat::kBgr24, o);
    for (int i = 0; i < 25; ++i)
      EXPECT_TRUE(rec.Write(TestFrame(160, 96, PixelFormat::kBgr24, i, i)));
    rec.Close();
    EXPECT_EQ(rec.frames_written(), 25);
    EXPECT_EQ(rec.frames_dropped_by_recorder(), 0);
  }
  RecordingReader r(path);
  r.Open();
  ASSERT_EQ(r.FrameCount(), 25);
  for (int i = 0; i < 25; ++i) {
    EXPECT_EQ(cv::norm(r.ReadAt(i).image, TestFrame(160, 96, PixelFormat::kBgr24, i, i).image,
                       cv::NORM_INF),
              0);
  }
}

TEST(AsyncRecorder, DropModeNeverBlocksAndLogsTheGaps) {
  const auto path = TempDir("async_drop") / "d.afv";
  AsyncRecorderOptions o;
  o.queue_frames = 1;
  o.recorder.codec = Codec::kFfv1;  // slow: the queue overflows
  int64_t accepted = 0;
  {
    std::vector<Frame> frames;
    for (int i = 0; i < 30; ++i)
      frames.push_back(TestFrame(640, 360, PixelFormat::kBgr24, i % 5, i));
    AsyncRecorder rec(path, 640, 360, PixelFormat::kBgr24, o);
    // Back to back, far faster than FFV1 encodes.
    for (const Frame& f : frames) accepted += rec.Write(f);
    rec.Close();
    EXPECT_EQ(rec.frames_written(), accepted);
    EXPECT_EQ(rec.frames_dropped_by_recorder(), 30 - accepted);
  }
  EXPECT_LT(accepted, 30);
  EXPECT_GE(accepted, 1);
  RecordingReader r(path);
  r.Open();
  ASSERT_EQ(r.FrameCount(), accepted);
  const auto log = ReadFrameLog(Recorder::FrameLogPath(path));
  int64_t gaps = log.front().sequence;  // frames dropped before the first one written
  for (const auto& row : log) gaps += row.dropped_before;
  gaps += 29 - log.back().sequence;
  EXPECT_EQ(gaps, 30 - accepted);
  for (int64_t i = 0; i < r.FrameCount(); ++i) {
    const Frame f = r.ReadAt(i);
    EXPECT_EQ(cv::norm(f.image, TestFrame(640, 360, PixelFormat::kBgr24, f.sequence % 5, 0).image,
                       cv::NORM_INF),
              0);
  }
}

TEST(AsyncRecorder, AWorkerErrorReachesTheCaller) {
  const auto path = TempDir("async_error") / "e.afv";
  AsyncRecorderOptions o;
  o.drop_when_full = false;
  AsyncRecorder rec(path, 64, 48, PixelFormat::kBgr24, o);
  rec.Write(TestFrame(64, 48, PixelFormat::kBgr24, 0, 0));
  rec.Write(TestFrame(32, 48, PixelFormat::kBgr24, 1, 1));  // wrong size: fails in the worker
  try {
    rec.Close();
    FAIL() << "the error was lost";
  } catch (const CaptureError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 1"), std::string::npos) << e.what();
  }
  RecordingReader r(path);
  r.Open();
  EXPECT_EQ(r.FrameCount(), 1);
}

}  // namespace
}  // namespace artiface::capture
