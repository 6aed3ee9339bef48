// `artiface devices` and `artiface record --source SPEC`, end to end through the executable.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "capture/capture_loop.h"
#include "capture/recording.h"
#include "tests/cli/run.h"

namespace artiface::testing {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

TEST(CaptureCli, DevicesListsEveryBackendAndTheSyntheticCamera) {
  const fs::path dir = Scratch("capture-cli-devices");
  RunResult r = RunArtiface("devices", dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("synthetic"));
}

TEST(CaptureCli, RecordsATakeFromTheSyntheticCameraAndReRecordsItFromTheFile) {
  const fs::path dir = Scratch("capture-cli-record");
  const std::string take = (dir / "take.afv").string();
  RunResult r =
      RunArtiface("record --source synthetic:320x180 --fps 30 --frames 12 --out " + take, dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("12 frames read, 12 recorded"));
  EXPECT_THAT(r.out, HasSubstr("dropped by the station: 0"));
  capture::RecordingReader a(take);
  a.Open();
  ASSERT_EQ(a.FrameCount(), 12);
  EXPECT_EQ(a.width(), 320);
  const auto events = capture::ReadTakeEvents(capture::TakeEventsPath(take));
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events.front().kind, "start");
  EXPECT_EQ(events.back().kind, "stop");

  // A file is a source too: the copy is frame-for-frame identical.
  const std::string copy = (dir / "copy.afv").string();
  RunResult c = RunArtiface("record --source file:" + take + " --codec ffv1 --out " + copy, dir);
  ASSERT_EQ(c.exit_code, 0) << c.err;
  capture::RecordingReader b(copy);
  b.Open();
  ASSERT_EQ(b.FrameCount(), 12);
  for (int64_t i = 0; i < 12; ++i) {
    EXPECT_EQ(cv::norm(a.ReadAt(i).image, b.ReadAt(i).image, cv::NORM_INF), 0.0) << i;
    EXPECT_EQ(a.SequenceAt(i), b.SequenceAt(i));
  }
  RunResult info = RunArtiface("capture info " + take, dir);
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_THAT(info.out, HasSubstr("event start"));
  EXPECT_THAT(info.out, HasSubstr("event stop"));

  // Never overwritten.
  RunResult again = RunArtiface("record --source synthetic --frames 1 --out " + take, dir);
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_THAT(again.err, HasSubstr("exists already"));
}

TEST(CaptureCli, BadSpecsAreNamed) {
  const fs::path dir = Scratch("capture-cli-bad");
  RunResult r = RunArtiface("record --source webcam0 --frames 1 --out x.afv", dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("source 'webcam0'"));
  RunResult g = RunArtiface("record --source gige: --frames 1 --out y.afv", dir);
  EXPECT_EQ(g.exit_code, 2);
  EXPECT_THAT(g.err, HasSubstr("needs a device"));
  RunResult v = RunArtiface("record --source v4l2:/dev/no-such-video --frames 1 --out z.afv", dir);
  EXPECT_NE(v.exit_code, 0);
  EXPECT_THAT(v.err, HasSubstr("/dev/no-such-video"));
  EXPECT_FALSE(fs::exists(dir / "z.afv"));
}

}  // namespace
}  // namespace artiface::testing
