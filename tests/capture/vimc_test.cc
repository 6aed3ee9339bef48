// The libcamera backend against the kernel's vimc driver (inside the VM of
// tests/capture/vm/run-capture-vm.sh): negotiation, requests, and a take recorded while
// previewing, read back pixel-identical to the frames the preview saw.
#include <chrono>
#include <cstdlib>
#include <map>
#include <thread>

#include <gtest/gtest.h>

#include "capture/capture_loop.h"
#include "capture/devices.h"
#include "capture/libcamera_source.h"
#include "capture/recording.h"

namespace artiface::capture {
namespace {

std::filesystem::path OutDir(const std::string& name) {
  const char* o = std::getenv("ARTIFACE_TEST_OUT");
  const auto dir = std::filesystem::path(o && *o ? o : ARTIFACE_BINARY_DIR "/test_tmp") / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(Vimc, TakeRecordedThroughLibcamera) {
  std::vector<DeviceInfo> cams;
  try {
    cams = ListLibcameraCameras();
  } catch (const CaptureError& e) {
    GTEST_SKIP() << e.what();
  }
  if (cams.empty()) {
    GTEST_SKIP() << "libcamera lists no camera here (this test runs in the VM of "
                    "tests/capture/vm/run-capture-vm.sh with vimc loaded, ctest capture/vm)";
  }
  CameraControls c;
  c.width = 640;
  c.height = 480;
  auto src = OpenSource(cams.front().spec, c);
  auto* lc = dynamic_cast<LibcameraSource*>(src.get());
  ASSERT_NE(lc, nullptr);
  std::printf("vimc: %s negotiated %dx%d %s (adjusted: %s)\n", cams.front().spec.c_str(),
              lc->width(), lc->height(), lc->camera_pixel_format().c_str(),
              lc->configuration_adjusted() ? "yes" : "no");
  if (lc->width() != 640 || lc->height() != 480) {
    EXPECT_TRUE(lc->configuration_adjusted());
  }

  const auto take = OutDir("vimc") / "take.afv";
  CaptureLoopOptions lo;
  lo.max_frames = 40;
  lo.recorder.recorder.codec = Codec::kHuffyuv;
  // The queue holds the whole take: in the emulated VM the encoder runs far below the
  // camera rate, and this test is about libcamera, not about the encoder's speed (that is
  // bench_capture's). Zero station drops is then a property of the loop, not of the machine.
  lo.recorder.queue_frames = 64;
  CaptureLoop loop(*src, take, lo);
  loop.Start();
  std::map<int64_t, cv::Mat> seen;  // frames the preview saw, by sequence number
  while (loop.running()) {
    Frame p;
    if (loop.LatestFrame(&p) && !seen.count(p.sequence)) seen[p.sequence] = p.image;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const CaptureReport r = loop.Wait();
  EXPECT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.frames_read, 40);
  EXPECT_EQ(r.dropped_by_station, 0);
  std::printf(
      "vimc: %lld frames recorded, %zu seen by the preview, %lld missing in the "
      "camera's sequence\n",
      static_cast<long long>(r.frames_recorded), seen.size(),
      static_cast<long long>(r.camera_gaps));
  RecordingReader rec(take);
  rec.Open();
  ASSERT_EQ(rec.FrameCount(), r.frames_recorded);
  EXPECT_EQ(rec.width(), lc->width());
  EXPECT_EQ(rec.height(), lc->height());
  int compared = 0;
  for (int64_t i = 0; i < rec.FrameCount(); ++i) {
    const Frame f = rec.ReadAt(i);
    if (i > 0) {
      EXPECT_GT(f.sequence, rec.SequenceAt(i - 1));
    }
    cv::Scalar mean, sd;
    cv::meanStdDev(f.image, mean, sd);
    EXPECT_GT(sd[0] + sd[1] + sd[2], 10.0) << "frame " << i << " is blank";
    auto it = seen.find(f.sequence);
    if (it != seen.end()) {
      EXPECT_EQ(cv::norm(it->second, f.image, cv::NORM_INF), 0.0) << "frame " << i;
      ++compared;
    }
  }
  EXPECT_GT(compared, 0);
  const auto events = ReadTakeEvents(TakeEventsPath(take));
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back().kind, "stop");
}

TEST(Vimc, UnknownCameraAndFormatAreErrors) {
  std::vector<DeviceInfo> cams;
  try {
    cams = ListLibcameraCameras();
  } catch (const CaptureError& e) {
    GTEST_SKIP() << e.what();
  }
  if (cams.empty()) GTEST_SKIP() << "libcamera lists no camera here (runs in the VM)";
  EXPECT_THROW(OpenSource("libcamera:/no/such/camera"), CaptureError);
  CameraControls c;
  c.pixel_format = "NOPE";
  EXPECT_THROW(OpenSource(cams.front().spec, c), CaptureError);
}

}  // namespace
}  // namespace artiface::capture
