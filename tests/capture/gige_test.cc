// The GigE Vision backend against a real GigE Vision implementation: Aravis's fake camera,
// served in this process on a private loopback, its frames taken from the synthetic scene.
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "capture/capture_loop.h"
#include "capture/devices.h"
#include "capture/gige_source.h"
#include "capture/recording.h"
#include "tests/capture/gige_scene_camera.h"
#include "tests/capture/test_frames.h"

namespace artiface::capture {
namespace {

using testing::CounterOf;
using testing::PixelsDiffering;
using testing::SceneGigeCamera;

class Gige : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    static std::string why;
    static const bool ok = testing::EnterPrivateNetwork(&why);
    network_ok_ = ok;
    network_why_ = why;
  }
  void SetUp() override {
    if (!network_ok_) GTEST_SKIP() << network_why_;
    if (!scene_) scene_ = new std::vector<cv::Mat>(testing::SceneFrames(1280, 720, 3));
    camera_ = std::make_unique<SceneGigeCamera>(*scene_);
    ASSERT_TRUE(camera_->running()) << "the fake GigE camera did not start on 127.0.0.1";
  }
  void TearDown() override { camera_.reset(); }

  static inline bool network_ok_ = false;
  static inline std::string network_why_;
  static inline std::vector<cv::Mat>* scene_ = nullptr;
  std::unique_ptr<SceneGigeCamera> camera_;
};

TEST_F(Gige, DiscoveryFindsTheCameraAndTheRegistryListsIt) {
  const auto cams = ListGigeCameras();
  bool found = false;
  for (const auto& d : cams)
    found = found || d.details.find(camera_->serial()) != std::string::npos;
  EXPECT_TRUE(found) << "discovery did not find serial " << camera_->serial();
  const DeviceListing all = ListDevices();
  found = false;
  for (const auto& d : all.devices)
    found = found || (d.backend == "gige" && d.spec == "gige:127.0.0.1");
  EXPECT_TRUE(found);
}

TEST_F(Gige, FeaturesRoiAndPacketSizeAreAppliedAndFramesAreExact) {
  CameraControls c;
  c.pixel_format = "Mono8";
  c.width = 320;
  c.height = 240;
  c.offset_x = 16;
  c.offset_y = 8;
  c.fps = 100;
  c.exposure_us = 5000;
  c.gain = 2;
  c.packet_size = 1400;
  auto src = OpenSource("gige:127.0.0.1", c);
  auto* gige = dynamic_cast<GigeSource*>(src.get());
  ASSERT_NE(gige, nullptr);
  EXPECT_EQ(gige->width(), 320);
  EXPECT_EQ(gige->height(), 240);
  EXPECT_EQ(gige->format(), PixelFormat::kGray8);
  EXPECT_EQ(gige->camera_pixel_format(), "Mono8");
  EXPECT_EQ(gige->packet_size(), 1400);
  EXPECT_NEAR(gige->nominal_fps(), 100, 1e-6);
  gige->Start();
  Frame f;
  int64_t first_seq = 0;
  uint32_t first_counter = 0;
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(gige->Read(f));
    ASSERT_EQ(f.image.cols, 320);
    ASSERT_EQ(f.image.rows, 240);
    const uint32_t counter = CounterOf(f.image);
    if (i == 0) {
      first_seq = f.sequence;
      first_counter = counter;
    }
    // Sequence numbers advance with the camera's own frame counter.
    EXPECT_EQ(f.sequence - first_seq, static_cast<int64_t>(counter - first_counter));
    EXPECT_EQ(PixelsDiffering(f.image,
                              camera_->Served(counter, 16, 8, 320, 240, ARV_PIXEL_FORMAT_MONO_8)),
              0)
        << "frame " << i;
  }
  gige->Stop();
}

TEST_F(Gige, BadControlsNameTheCameraAndTheSetting) {
  CameraControls c;
  c.pixel_format = "Nonsense8";
  try {
    OpenSource("gige:127.0.0.1", c);
    FAIL() << "an unknown pixel format was accepted";
  } catch (const CaptureError& e) {
    EXPECT_NE(std::string(e.what()).find("Nonsense8"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("127.0.0.1"), std::string::npos) << e.what();
  }
  CameraControls big;
  big.width = 100000;
  EXPECT_THROW(OpenSource("gige:127.0.0.1", big), CaptureError);
  EXPECT_THROW(OpenSource("gige:127.0.0.9"), CaptureError);  // nobody there
}

TEST_F(Gige, SoftwareTriggerServesOneFramePerTrigger) {
  CameraControls c;
  c.pixel_format = "Mono8";
  c.width = 160;
  c.height = 120;
  c.trigger = "software";
  GigeSource src("127.0.0.1", c);
  src.Open();
  src.Start();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(camera_->frames_served(), 0) << "the camera ran without a trigger";
  Frame f;
  for (int i = 0; i < 3; ++i) {
    src.SoftwareTrigger();
    ASSERT_TRUE(src.Read(f));
    EXPECT_EQ(PixelsDiffering(f.image, camera_->Served(CounterOf(f.image), 0, 0, 160, 120,
                                                       ARV_PIXEL_FORMAT_MONO_8)),
              0);
  }
  EXPECT_EQ(camera_->frames_served(), 3);
  src.Stop();
}

TEST_F(Gige, FramesWithMissingPacketsAreCountedAndNeverDelivered) {
  camera_->SetPacketLoss(0.01);
  CameraControls c;
  c.pixel_format = "Mono8";
  c.width = 640;
  c.height = 480;
  c.fps = 200;
  c.packet_size = 1400;  // about 220 packets a frame: 1 % loss spoils most frames
  GigeSource src("127.0.0.1", c);
  src.Open();
  src.Start();
  Frame f;
  int64_t incomplete_before_first = 0;
  for (int i = 0; i < 15; ++i) {
    ASSERT_TRUE(src.Read(f));
    if (i == 0) incomplete_before_first = src.stats().frames_incomplete;
    EXPECT_EQ(PixelsDiffering(f.image, camera_->Served(CounterOf(f.image), 0, 0, 640, 480,
                                                       ARV_PIXEL_FORMAT_MONO_8)),
              0)
        << "a damaged frame was delivered";
  }
  src.Stop();
  const LiveStats s = src.stats();
  EXPECT_GT(s.frames_incomplete, 0);
  EXPECT_EQ(s.frames_delivered, 15);
  // Every frame discarded after the first delivered one leaves a gap in the sequence numbers.
  EXPECT_GE(s.camera_sequence_gaps, s.frames_incomplete - incomplete_before_first);
}

TEST_F(Gige, RecordsWhilePreviewingAt1280x720Losslessly) {
  CameraControls c;
  c.pixel_format = "RGB8";
  c.width = 1280;
  c.height = 720;
  c.fps = 60;
  GigeSource src("127.0.0.1", c);
  src.Open();
  const auto dir = testing::TempDir("gige_record");
  const auto take = dir / "take.afv";
  CaptureLoopOptions lo;
  lo.max_frames = 150;
  lo.recorder.recorder.codec = Codec::kRaw;
  lo.recorder.queue_frames = 32;
  CaptureLoop loop(src, take, lo);
  loop.Start();
  // The display: polls the preview slot at its own pace; the frames it sees are exact.
  int previewed = 0;
  int64_t last_seen = 0;
  while (loop.running()) {
    Frame p;
    int64_t n = 0;
    if (loop.LatestFrame(&p, &n) && n != last_seen) {
      last_seen = n;
      ++previewed;
      if (previewed % 10 == 1) {
        EXPECT_EQ(PixelsDiffering(p.image, camera_->Served(CounterOf(p.image), 0, 0, 1280, 720,
                                                           ARV_PIXEL_FORMAT_RGB_8_PACKED)),
                  0);
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  const CaptureReport r = loop.Wait();
  EXPECT_TRUE(r.error.empty()) << r.error;
  EXPECT_GT(previewed, 10);
  EXPECT_EQ(r.frames_read, 150);
  EXPECT_EQ(r.dropped_by_station, 0);
  EXPECT_EQ(r.camera.frames_lost_by_station, 0);
  EXPECT_EQ(r.frames_recorded, 150);

  RecordingReader rec(take);
  rec.Open();
  ASSERT_EQ(rec.FrameCount(), 150);
  const Frame first = rec.ReadAt(0);
  const uint32_t c0 = CounterOf(first.image);
  int64_t missing = 0;
  for (int64_t i = 0; i < rec.FrameCount(); ++i) {
    const Frame f = rec.ReadAt(i);
    const uint32_t counter = CounterOf(f.image);
    ASSERT_EQ(f.sequence - first.sequence, static_cast<int64_t>(counter - c0)) << "frame " << i;
    ASSERT_EQ(PixelsDiffering(f.image, camera_->Served(counter, 0, 0, 1280, 720,
                                                       ARV_PIXEL_FORMAT_RGB_8_PACKED)),
              0)
        << "recorded frame " << i << " differs from what the camera served";
    if (i > 0) missing += f.sequence - rec.SequenceAt(i - 1) - 1;
  }
  // Whatever is missing in the recording is the camera side's (counted separately).
  EXPECT_EQ(missing, r.camera_gaps);
  const auto events = ReadTakeEvents(TakeEventsPath(take));
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events.front().kind, "start");
  EXPECT_EQ(events.back().kind, "stop");
  for (const auto& e : events) EXPECT_NE(e.kind, "station_drop");
}

TEST_F(Gige, CameraGoingAwayClosesTheTakeAndTheCameraCanBeReopened) {
  CameraControls c;
  c.pixel_format = "Mono8";
  c.width = 640;
  c.height = 480;
  c.fps = 50;
  GigeSource src("127.0.0.1", c, GigeSourceOptions{16, 50, 1000});
  src.Open();
  const auto dir = testing::TempDir("gige_unplug");
  const auto take = dir / "take.afv";
  CaptureLoop loop(src, take);
  loop.Start();
  int64_t n = 0;
  while (n < 20 && loop.running()) {
    loop.LatestFrame(nullptr, &n);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  camera_->Unplug();
  const CaptureReport r = loop.Wait();
  EXPECT_TRUE(r.disconnected);
  EXPECT_FALSE(r.disconnect_reason.empty());
  EXPECT_TRUE(r.error.empty()) << r.error;
  EXPECT_TRUE(src.disconnected());
  RecordingReader rec(take);
  rec.Open();
  EXPECT_FALSE(rec.truncated()) << rec.end_message();
  EXPECT_EQ(rec.FrameCount(), r.frames_recorded);
  EXPECT_GE(rec.FrameCount(), 20);
  const auto events = ReadTakeEvents(TakeEventsPath(take));
  bool noted = false;
  for (const auto& e : events) noted = noted || e.kind == "disconnected";
  EXPECT_TRUE(noted) << "the take does not note the camera going away";
  EXPECT_EQ(events.back().kind, "stop");

  // The camera comes back: the same source object reopens it, the program goes on.
  camera_->PlugIn();
  ASSERT_TRUE(camera_->running());
  src.Close();
  src.Open();
  EXPECT_FALSE(src.disconnected());
  src.Start();
  Frame f;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(src.Read(f));
    EXPECT_EQ(PixelsDiffering(f.image, camera_->Served(CounterOf(f.image), 0, 0, 640, 480,
                                                       ARV_PIXEL_FORMAT_MONO_8)),
              0);
  }
  src.Stop();
}

}  // namespace
}  // namespace artiface::capture
