// The prefetcher against reading the same recording sequentially: the same frames in the same
// order, a decoding failure delivered at its frame with the reader's own message, and an
// early destruction (cancellation, a failure in the caller's work) that returns at once and
// never lets the reading thread run more than the queue ahead.
#include "capture/frame_prefetcher.h"

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "capture/recording.h"
#include "tests/capture/test_frames.h"

namespace artiface::capture {
namespace {

using testing::TempDir;
using testing::TestFrame;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kW = 64, kH = 48;

// Frame i has sequence number i + i / 4 (a dropped frame every four), so that sequence
// numbers and indices differ.
int64_t SequenceOf(int64_t i) { return i + i / 4; }

void WriteRecording(const fs::path& path, int frames, Codec codec) {
  RecorderOptions o;
  o.codec = codec;
  Recorder rec(path, kW, kH, PixelFormat::kBgr24, o);
  for (int i = 0; i < frames; ++i)
    rec.Write(TestFrame(kW, kH, PixelFormat::kBgr24, i, SequenceOf(i)));
}

std::vector<Frame> ReadSequentially(const fs::path& path) {
  RecordingReader r(path);
  r.Open();
  std::vector<Frame> frames;
  Frame f;
  while (r.Read(f)) frames.push_back(std::move(f));
  return frames;
}

void ExpectSameFrame(const Frame& got, const Frame& want, size_t i) {
  EXPECT_EQ(cv::norm(got.image, want.image, cv::NORM_INF), 0) << "frame " << i;
  EXPECT_EQ(got.sequence, want.sequence) << "frame " << i;
  EXPECT_EQ(got.timestamp_ns, want.timestamp_ns) << "frame " << i;
  EXPECT_EQ(got.format, want.format) << "frame " << i;
}

// Flips two payload bytes of frame `index`: its CRC no longer matches.
void CorruptFrame(const fs::path& path, int64_t index) {
  const auto log = ReadFrameLog(Recorder::FrameLogPath(path));
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(log[static_cast<size_t>(index)].byte_offset + 40 + 10);
  f.put('\x5a');
  f.put('\xa5');
}

// The message of the exception `read` throws; fails the test if it throws none.
template <typename F>
std::string ErrorOf(F&& read) {
  try {
    read();
  } catch (const CaptureError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no CaptureError";
  return {};
}

struct Case {
  Codec codec;
  int queue_frames;
};

class SameAsSequential : public ::testing::TestWithParam<Case> {};

TEST_P(SameAsSequential, FramesInOrderPixelIdentical) {
  const auto [codec, queue] = GetParam();
  const fs::path path =
      TempDir(std::string("prefetch_same_") + CodecName(codec) + std::to_string(queue)) / "t.afv";
  constexpr int kFrames = 23;
  WriteRecording(path, kFrames, codec);
  const std::vector<Frame> sequential = ReadSequentially(path);
  ASSERT_EQ(sequential.size(), static_cast<size_t>(kFrames));

  RecordingReader reader(path);
  reader.Open();
  reader.set_cache_frames(0);
  std::vector<Frame> got;
  {
    FramePrefetcher frames(reader, queue);
    Frame f;
    while (frames.Read(f)) got.push_back(std::move(f));
    EXPECT_FALSE(frames.Read(f)) << "the end stays the end";
    EXPECT_GE(frames.seconds_reading(), 0.0);
    EXPECT_GE(frames.seconds_waiting(), 0.0);
  }
  // Every frame kept: a frame overwritten by a later one (shared pixels) would show here.
  ASSERT_EQ(got.size(), sequential.size());
  for (size_t i = 0; i < got.size(); ++i) {
    ExpectSameFrame(got[i], sequential[i], i);
    ExpectSameFrame(got[i],
                    TestFrame(kW, kH, PixelFormat::kBgr24, static_cast<int64_t>(i),
                              SequenceOf(static_cast<int64_t>(i))),
                    i);
  }
}

INSTANTIATE_TEST_SUITE_P(Queues, SameAsSequential,
                         ::testing::Values(Case{Codec::kHuffyuv, 1}, Case{Codec::kHuffyuv, 3},
                                           Case{Codec::kRaw, 4}, Case{Codec::kFfv1, 2}),
                         [](const ::testing::TestParamInfo<Case>& p) {
                           return std::string(CodecName(p.param.codec)) + "_queue" +
                                  std::to_string(p.param.queue_frames);
                         });

TEST(FramePrefetcher, StartsAtTheSourcesPosition) {
  const fs::path path = TempDir("prefetch_position") / "t.afv";
  WriteRecording(path, 10, Codec::kRaw);
  RecordingReader reader(path);
  reader.Open();
  reader.SeekTo(6);
  FramePrefetcher frames(reader, 2);
  Frame f;
  for (int64_t i = 6; i < 10; ++i) {
    ASSERT_TRUE(frames.Read(f));
    EXPECT_EQ(f.sequence, SequenceOf(i));
  }
  EXPECT_FALSE(frames.Read(f));
}

TEST(FramePrefetcher, CorruptFrameIsRethrownAtItsFrameAfterTheFramesBefore) {
  const fs::path path = TempDir("prefetch_corrupt") / "bad.afv";
  constexpr int kBad = 5;
  WriteRecording(path, 9, Codec::kHuffyuv);
  CorruptFrame(path, kBad);
  // What reading sequentially says at that frame.
  RecordingReader direct(path);
  direct.Open();
  const std::string expected = ErrorOf([&] { direct.ReadAt(kBad); });
  ASSERT_NE(expected.find("bad.afv"), std::string::npos) << expected;
  ASSERT_NE(expected.find("frame 5"), std::string::npos) << expected;

  for (int queue : {1, 3, 16}) {
    SCOPED_TRACE("queue " + std::to_string(queue));
    RecordingReader reader(path);
    reader.Open();
    reader.set_cache_frames(0);
    FramePrefetcher frames(reader, queue);
    Frame f;
    for (int64_t i = 0; i < kBad; ++i) {
      ASSERT_TRUE(frames.Read(f)) << "frame " << i;
      ExpectSameFrame(f, TestFrame(kW, kH, PixelFormat::kBgr24, i, SequenceOf(i)),
                      static_cast<size_t>(i));
    }
    EXPECT_EQ(ErrorOf([&] { frames.Read(f); }), expected);
    // A reader's position stays on a failing frame: so does the prefetcher.
    EXPECT_EQ(ErrorOf([&] { frames.Read(f); }), expected);
  }
}

TEST(FramePrefetcher, FileCutShortUnderTheReaderIsAnErrorAtTheFirstMissingFrame) {
  const fs::path path = TempDir("prefetch_cut") / "cut.afv";
  WriteRecording(path, 8, Codec::kHuffyuv);
  const auto log = ReadFrameLog(Recorder::FrameLogPath(path));
  // Both readers index the whole file, then it loses the second half of frame 5 onwards.
  RecordingReader direct(path), reader(path);
  direct.Open();
  reader.Open();
  reader.set_cache_frames(0);
  ASSERT_EQ(reader.FrameCount(), 8);
  fs::resize_file(path, static_cast<uintmax_t>(log[5].byte_offset + 40 + log[5].payload_bytes / 2));
  const std::string expected = ErrorOf([&] { direct.ReadAt(5); });
  ASSERT_NE(expected.find("cut.afv"), std::string::npos) << expected;
  ASSERT_NE(expected.find("frame 5"), std::string::npos) << expected;
  ASSERT_NE(expected.find("the file ends inside this frame"), std::string::npos) << expected;

  FramePrefetcher frames(reader, 3);
  Frame f;
  for (int64_t i = 0; i < 5; ++i) {
    ASSERT_TRUE(frames.Read(f)) << "frame " << i;
    ExpectSameFrame(f, TestFrame(kW, kH, PixelFormat::kBgr24, i, SequenceOf(i)),
                    static_cast<size_t>(i));
  }
  EXPECT_EQ(ErrorOf([&] { frames.Read(f); }), expected);
}

TEST(FramePrefetcher, TruncatedRecordingDeliversItsCompleteFramesThenEnds) {
  const fs::path path = TempDir("prefetch_truncated") / "t.afv";
  WriteRecording(path, 8, Codec::kHuffyuv);
  const auto log = ReadFrameLog(Recorder::FrameLogPath(path));
  fs::resize_file(path, static_cast<uintmax_t>(log[5].byte_offset + 40 + log[5].payload_bytes / 2));
  const std::vector<Frame> sequential = ReadSequentially(path);
  ASSERT_EQ(sequential.size(), 5u);
  RecordingReader reader(path);
  reader.Open();
  EXPECT_TRUE(reader.truncated());
  FramePrefetcher frames(reader, 3);
  Frame f;
  for (size_t i = 0; i < sequential.size(); ++i) {
    ASSERT_TRUE(frames.Read(f));
    ExpectSameFrame(f, sequential[i], i);
  }
  EXPECT_FALSE(frames.Read(f));
}

// An endless source of small frames that counts its reads and lets a test wait for a count
// (no sleeping: the wait ends when the reading thread gets there).
class CountingSource : public FrameSource {
 public:
  void Open() override {}
  void Start() override {}
  void Stop() override {}
  bool Read(Frame& frame) override {
    std::lock_guard lock(mutex_);
    frame.image = cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(static_cast<double>(reads_ % 256)));
    frame.sequence = reads_;
    ++reads_;
    read_.notify_all();
    return true;
  }
  std::string Describe() const override { return "counting source"; }
  int width() const override { return 4; }
  int height() const override { return 4; }
  PixelFormat format() const override { return PixelFormat::kBgr24; }
  double nominal_fps() const override { return 0; }

  /// True once `n` frames have been read; false if that takes more than 10 s.
  bool WaitForReads(int64_t n) {
    std::unique_lock lock(mutex_);
    return read_.wait_for(lock, std::chrono::seconds(10), [&] { return reads_ >= n; });
  }
  int64_t reads() {
    std::lock_guard lock(mutex_);
    return reads_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable read_;
  int64_t reads_ = 0;
};

double SecondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

TEST(FramePrefetcher, DestroyedWithAFullQueueReturnsPromptlyAndNeverReadsMoreThanTheQueue) {
  for (int consumed : {0, 5}) {
    SCOPED_TRACE("frames consumed " + std::to_string(consumed));
    constexpr int kQueue = 3;
    CountingSource src;
    std::optional<FramePrefetcher> frames(std::in_place, src, kQueue);
    Frame f;
    for (int i = 0; i < consumed; ++i) {
      ASSERT_TRUE(frames->Read(f));
      EXPECT_EQ(f.sequence, i);
    }
    // The queue fills up; the reading thread then waits for room that never comes.
    ASSERT_TRUE(src.WaitForReads(consumed + kQueue));
    const auto t0 = Clock::now();
    frames.reset();
    EXPECT_LT(SecondsSince(t0), 1.0);
    EXPECT_EQ(src.reads(), consumed + kQueue) << "read beyond the queue";
  }
}

TEST(FramePrefetcher, AFailureInTheCallersWorkUnwindsPromptly) {
  CountingSource src;
  const auto t0 = Clock::now();
  try {
    FramePrefetcher frames(src, 2);
    Frame f;
    for (int i = 0;; ++i) {
      ASSERT_TRUE(frames.Read(f));
      if (i == 4) throw std::runtime_error("the tracker failed");
    }
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "the tracker failed");
  }
  EXPECT_LT(SecondsSince(t0), 1.0);
  EXPECT_LE(src.reads(), 5 + 2);
}

TEST(FramePrefetcher, QueueOfZeroFramesMeansOne) {
  CountingSource src;
  std::optional<FramePrefetcher> frames(std::in_place, src, 0);
  ASSERT_TRUE(src.WaitForReads(1));
  frames.reset();
  EXPECT_EQ(src.reads(), 1);
}

}  // namespace
}  // namespace artiface::capture
