#include "capture/recording.h"

#include <fstream>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "tests/capture/test_frames.h"

namespace artiface::capture {
namespace {

using testing::TempDir;
using testing::TestFrame;

struct CodecCase {
  Codec codec;
  PixelFormat format;
};

class RoundTrip : public ::testing::TestWithParam<CodecCase> {};

TEST_P(RoundTrip, FramesReadBackPixelIdenticalWithSequenceAndTimestamps) {
  const auto [codec, format] = GetParam();
  const auto dir = TempDir(std::string("roundtrip_") + CodecName(codec) + PixelFormatName(format));
  const auto path = dir / "take.afv";
  const int w = 160, h = 96;
  // Sequence numbers with two gaps (frames 3-4 and 9 dropped by the camera).
  const std::vector<int64_t> seq{0, 1, 2, 5, 6, 7, 8, 10, 11, 12};
  {
    RecorderOptions o;
    o.codec = codec;
    Recorder rec(path, w, h, format, o);
    for (size_t i = 0; i < seq.size(); ++i)
      rec.Write(TestFrame(w, h, format, static_cast<int64_t>(i), seq[i]));
    EXPECT_EQ(rec.frames_written(), 10);
    EXPECT_EQ(rec.frames_dropped(), 3);
  }
  RecordingReader reader(path);
  reader.Open();
  ASSERT_EQ(reader.FrameCount(), 10);
  EXPECT_FALSE(reader.truncated()) << reader.end_message();
  EXPECT_EQ(reader.width(), w);
  EXPECT_EQ(reader.format(), format);
  // Random order, then sequentially.
  for (int64_t i : {7, 0, 9, 3, 3, 5}) {
    const Frame f = reader.ReadAt(i);
    const Frame expected = TestFrame(w, h, format, i, seq[static_cast<size_t>(i)]);
    EXPECT_EQ(cv::norm(f.image, expected.image, cv::NORM_INF), 0) << "frame " << i;
    EXPECT_EQ(f.sequence, expected.sequence);
    EXPECT_EQ(f.timestamp_ns, expected.timestamp_ns);
    EXPECT_EQ(f.format, format);
  }
  Frame f;
  int64_t n = 0;
  while (reader.Read(f)) {
    EXPECT_EQ(cv::norm(f.image, TestFrame(w, h, format, n, 0).image, cv::NORM_INF), 0);
    ++n;
  }
  EXPECT_EQ(n, 10);
  // The frame log beside the video: sequence numbers, timestamps, gaps.
  const auto log = ReadFrameLog(Recorder::FrameLogPath(path));
  ASSERT_EQ(log.size(), 10u);
  EXPECT_EQ(log[3].sequence, 5);
  EXPECT_EQ(log[3].dropped_before, 2);
  EXPECT_EQ(log[7].dropped_before, 1);
  EXPECT_EQ(log[0].dropped_before, 0);
  EXPECT_EQ(log[9].timestamp_ns, TestFrame(w, h, format, 9, 12).timestamp_ns);
}

INSTANTIATE_TEST_SUITE_P(Codecs, RoundTrip,
                         ::testing::Values(CodecCase{Codec::kRaw, PixelFormat::kBgr24},
                                           CodecCase{Codec::kHuffyuv, PixelFormat::kBgr24},
                                           CodecCase{Codec::kHuffyuv, PixelFormat::kGray8},
                                           CodecCase{Codec::kHuffyuv, PixelFormat::kBgra32},
                                           CodecCase{Codec::kFfv1, PixelFormat::kBgr24},
                                           CodecCase{Codec::kFfv1, PixelFormat::kGray8}),
                         [](const ::testing::TestParamInfo<CodecCase>& p) {
                           return std::string(CodecName(p.param.codec)) + "_" +
                                  PixelFormatName(p.param.format);
                         });

TEST(Recording, HuffyuvAt1280x720IsPixelIdentical) {
  const auto path = TempDir("hd") / "hd.afv";
  {
    Recorder rec(path, 1280, 720, PixelFormat::kBgr24);
    for (int i = 0; i < 3; ++i) rec.Write(TestFrame(1280, 720, PixelFormat::kBgr24, i, i));
  }
  RecordingReader reader(path);
  reader.Open();
  ASSERT_EQ(reader.FrameCount(), 3) << reader.end_message();
  for (int i : {2, 0, 1}) {
    EXPECT_EQ(cv::norm(reader.ReadAt(i).image,
                       TestFrame(1280, 720, PixelFormat::kBgr24, i, i).image, cv::NORM_INF),
              0);
  }
}

TEST(Recording, KilledRecorderLeavesEveryWrittenFrameReadable) {
  const auto path = TempDir("kill9") / "killed.afv";
  const int w = 320, h = 180;
  int pipe_fd[2];
  ASSERT_EQ(pipe(pipe_fd), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // The recorder: writes frames forever, telling the parent after each one.
    close(pipe_fd[0]);
    Recorder rec(path, w, h, PixelFormat::kBgr24);
    for (int64_t i = 0;; ++i) {
      rec.Write(TestFrame(w, h, PixelFormat::kBgr24, i % 50, i));
      const char c = 'f';
      if (write(pipe_fd[1], &c, 1) != 1) _exit(1);
    }
  }
  close(pipe_fd[1]);
  // Let it write at least 30 frames, then kill it in the middle of its work.
  int acknowledged = 0;
  char c;
  while (acknowledged < 30 && read(pipe_fd[0], &c, 1) == 1) ++acknowledged;
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  close(pipe_fd[0]);
  ASSERT_TRUE(WIFSIGNALED(status));

  RecordingReader reader(path);
  reader.Open();
  ASSERT_GE(reader.FrameCount(), acknowledged);
  // Every frame the recorder reported written is there, pixel-identical.
  for (int64_t i = 0; i < reader.FrameCount(); ++i) {
    const Frame f = reader.ReadAt(i);
    EXPECT_EQ(f.sequence, i);
    EXPECT_EQ(
        cv::norm(f.image, TestFrame(w, h, PixelFormat::kBgr24, i % 50, i).image, cv::NORM_INF), 0)
        << "frame " << i;
  }
  // The reader says where the file ends; the frame log agrees with the video.
  EXPECT_NE(reader.end_message().find(path.string()), std::string::npos);
  const auto log = ReadFrameLog(Recorder::FrameLogPath(path));
  EXPECT_GE(static_cast<int64_t>(log.size()), acknowledged);
  EXPECT_LE(static_cast<int64_t>(log.size()), reader.FrameCount());
}

TEST(Recording, TruncatedFileKeepsTheCompleteFramesAndSaysWhereItEnds) {
  const auto dir = TempDir("truncated");
  const auto path = dir / "cut.afv";
  {
    Recorder rec(path, 64, 48, PixelFormat::kBgr24);
    for (int i = 0; i < 8; ++i) rec.Write(TestFrame(64, 48, PixelFormat::kBgr24, i, i));
  }
  const auto log = ReadFrameLog(Recorder::FrameLogPath(path));
  // Cut in the middle of frame 5's payload.
  std::filesystem::resize_file(
      path, static_cast<uintmax_t>(log[5].byte_offset + 40 + log[5].payload_bytes / 2));
  RecordingReader reader(path);
  reader.Open();
  EXPECT_TRUE(reader.truncated());
  EXPECT_EQ(reader.FrameCount(), 5);
  EXPECT_NE(reader.end_message().find("frame 5"), std::string::npos) << reader.end_message();
  EXPECT_NE(reader.end_message().find("cut.afv"), std::string::npos);
  EXPECT_EQ(cv::norm(reader.ReadAt(4).image, TestFrame(64, 48, PixelFormat::kBgr24, 4, 4).image,
                     cv::NORM_INF),
            0);
  try {
    reader.ReadAt(6);
    FAIL();
  } catch (const CaptureError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 6"), std::string::npos);
  }
}

TEST(Recording, CorruptFrameIsAnErrorNamingFileAndFrameOthersStayReadable) {
  const auto path = TempDir("corrupt") / "bad.afv";
  {
    Recorder rec(path, 64, 48, PixelFormat::kBgr24);
    for (int i = 0; i < 6; ++i) rec.Write(TestFrame(64, 48, PixelFormat::kBgr24, i, i));
  }
  const auto log = ReadFrameLog(Recorder::FrameLogPath(path));
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(log[3].byte_offset + 40 + 10);
    f.put('\x5a');
    f.put('\xa5');
  }
  RecordingReader reader(path);
  reader.Open();
  EXPECT_EQ(reader.FrameCount(), 6);
  try {
    reader.ReadAt(3);
    FAIL() << "a corrupt frame was accepted";
  } catch (const CaptureError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bad.afv"), std::string::npos) << m;
    EXPECT_NE(m.find("frame 3"), std::string::npos) << m;
  }
  EXPECT_EQ(cv::norm(reader.ReadAt(4).image, TestFrame(64, 48, PixelFormat::kBgr24, 4, 4).image,
                     cv::NORM_INF),
            0);
  EXPECT_EQ(cv::norm(reader.ReadAt(2).image, TestFrame(64, 48, PixelFormat::kBgr24, 2, 2).image,
                     cv::NORM_INF),
            0);
}

TEST(Recording, BadInputsAreClearErrors) {
  const auto dir = TempDir("bad_inputs");
  // Missing and non-recording files.
  try {
    RecordingReader r(dir / "missing.afv");
    r.Open();
    FAIL();
  } catch (const CaptureError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.afv"), std::string::npos);
  }
  {
    std::ofstream(dir / "text.afv")
        << "this is not a recording, just some text of enough length for a header.\n";
    RecordingReader r(dir / "text.afv");
    try {
      r.Open();
      FAIL();
    } catch (const CaptureError& e) {
      EXPECT_NE(std::string(e.what()).find("not an Artiface recording"), std::string::npos)
          << e.what();
    }
  }
  // Unsupported pixel format, wrong size, decreasing sequence: errors naming the frame.
  const auto path = dir / "rec.afv";
  Recorder rec(path, 32, 24, PixelFormat::kBgr24);
  Frame f16;
  f16.image = cv::Mat(24, 32, CV_16UC1, cv::Scalar(0));
  f16.sequence = 0;
  EXPECT_THROW(rec.Write(f16), CaptureError);
  EXPECT_THROW(FormatOfMat(f16.image, "camera"), CaptureError);
  rec.Write(TestFrame(32, 24, PixelFormat::kBgr24, 0, 5));
  try {
    rec.Write(TestFrame(32, 24, PixelFormat::kBgr24, 1, 5));
    FAIL();
  } catch (const CaptureError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 1"), std::string::npos) << e.what();
  }
  // A recording is never overwritten.
  EXPECT_THROW(Recorder(path, 32, 24, PixelFormat::kBgr24), CaptureError);
  rec.Close();
  RecordingReader r(path);
  EXPECT_EQ(r.FrameCount(), 0);  // not opened yet
  r.Open();
  EXPECT_EQ(r.FrameCount(), 1);
}

}  // namespace
}  // namespace artiface::capture

namespace artiface::capture {
namespace {

TEST(Crc32, MatchesTheStandardCheckValue) {
  const std::string check = "123456789";
  EXPECT_EQ(Crc32(reinterpret_cast<const uint8_t*>(check.data()), check.size()), 0xCBF43926u);
  // Incremental over unaligned pieces equals one pass.
  std::vector<uint8_t> data(1000);
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<uint8_t>(i * 31 + 7);
  const uint32_t whole = Crc32(data.data(), data.size());
  EXPECT_EQ(Crc32(data.data() + 333, 667, Crc32(data.data(), 333)), whole);
}

}  // namespace
}  // namespace artiface::capture

namespace artiface::capture {
namespace {

TEST(Recording, CachedFramesAreTheRightOnes) {
  const auto path = testing::TempDir("cache") / "c.afv";
  {
    Recorder rec(path, 64, 48, PixelFormat::kBgr24);
    for (int i = 0; i < 12; ++i)
      rec.Write(testing::TestFrame(64, 48, PixelFormat::kBgr24, i, i * 2));
  }
  RecordingReader r(path);
  r.Open();
  r.set_cache_frames(3);
  for (int64_t i : {1, 5, 1, 7, 9, 1, 5, 11, 5, 0, 0}) {
    Frame f = r.ReadAt(i);
    EXPECT_EQ(f.sequence, 2 * i);
    EXPECT_EQ(cv::norm(f.image, testing::TestFrame(64, 48, PixelFormat::kBgr24, i, 0).image,
                       cv::NORM_INF),
              0)
        << i;
    f.image.setTo(cv::Scalar(0, 0, 0));  // the caller's copy: must not alter the cache
  }
  EXPECT_EQ(cv::norm(r.ReadAt(0).image, testing::TestFrame(64, 48, PixelFormat::kBgr24, 0, 0).image,
                     cv::NORM_INF),
            0);
}

}  // namespace
}  // namespace artiface::capture
