#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "capture/image_sequence_source.h"
#include "capture/video_file_source.h"
#include "tests/capture/test_frames.h"

namespace artiface::capture {
namespace {

using testing::TempDir;
using testing::TestImage;

// Writes `n` test frames with OpenCV's FFmpeg writer.
void WriteVideo(const std::filesystem::path& path, const char fourcc[4], int n, int w, int h) {
  cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG,
                         cv::VideoWriter::fourcc(fourcc[0], fourcc[1], fourcc[2], fourcc[3]), 25,
                         cv::Size(w, h));
  ASSERT_TRUE(writer.isOpened()) << path;
  for (int i = 0; i < n; ++i) writer.write(TestImage(w, h, 3, i));
}

TEST(VideoFile, Ffv1MatroskaIsFrameExactAndLossless) {
  const auto path = TempDir("video_ffv1") / "take.mkv";
  WriteVideo(path, "FFV1", 30, 160, 96);
  VideoFileSource src(path);
  src.Open();
  ASSERT_EQ(src.FrameCount(), 30) << src.end_message();
  // OpenCV's writer makes FFV1 with keyframes every 12 frames: random access still exact.
  EXPECT_FALSE(src.truncated());
  EXPECT_NEAR(src.nominal_fps(), 25, 1e-6);
  for (int64_t i : {17, 3, 29, 0, 18, 18, 5}) {
    const Frame f = src.ReadAt(i);
    EXPECT_EQ(cv::norm(f.image, TestImage(160, 96, 3, i), cv::NORM_INF), 0) << "frame " << i;
    EXPECT_EQ(f.sequence, i);
    EXPECT_EQ(f.timestamp_ns, i * 40'000'000LL);
  }
  Frame f;
  int n = 0;
  while (src.Read(f)) EXPECT_EQ(cv::norm(f.image, TestImage(160, 96, 3, n++), cv::NORM_INF), 0);
  EXPECT_EQ(n, 30);
}

TEST(VideoFile, InterFrameCodecRandomAccessMatchesSequentialDecoding) {
  const auto path = TempDir("video_mpeg4") / "take.avi";
  WriteVideo(path, "MJPG", 5, 64, 48);
  VideoFileSource mjpeg(path);
  mjpeg.Open();
  EXPECT_TRUE(mjpeg.intra_only());  // every MJPEG frame is a keyframe
  EXPECT_EQ(mjpeg.FrameCount(), 5);
  const auto path2 = TempDir("video_mpeg4b") / "take.mp4";
  WriteVideo(path2, "mp4v", 40, 160, 96);
  VideoFileSource seq(path2), rnd(path2);
  seq.Open();
  ASSERT_EQ(seq.FrameCount(), 40);
  EXPECT_FALSE(seq.intra_only());
  std::vector<cv::Mat> frames;
  Frame f;
  while (seq.Read(f)) frames.push_back(f.image.clone());
  ASSERT_EQ(frames.size(), 40u);
  for (int64_t i : {33, 7, 8, 39, 0, 21}) {
    EXPECT_EQ(cv::norm(rnd.ReadAt(i).image, frames[static_cast<size_t>(i)], cv::NORM_INF), 0) << i;
  }
}

TEST(VideoFile, TruncatedFileKeepsItsFramesAndUnreadableFilesAreClearErrors) {
  const auto dir = TempDir("video_bad");
  const auto path = dir / "cut.mkv";
  WriteVideo(path, "FFV1", 20, 160, 96);
  const auto full = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, full * 55 / 100);
  VideoFileSource src(path);
  src.Open();
  EXPECT_GT(src.FrameCount(), 5);
  EXPECT_LT(src.FrameCount(), 20);
  for (int64_t i = 0; i < src.FrameCount(); ++i) {
    EXPECT_EQ(cv::norm(src.ReadAt(i).image, TestImage(160, 96, 3, i), cv::NORM_INF), 0) << i;
  }
  try {
    src.ReadAt(src.FrameCount());
    FAIL();
  } catch (const CaptureError& e) {
    EXPECT_NE(std::string(e.what()).find("cut.mkv"), std::string::npos) << e.what();
  }
  // Not a video / missing file.
  std::ofstream(dir / "garbage.mkv") << std::string(5000, 'x');
  for (const char* name : {"garbage.mkv", "missing.mkv"}) {
    try {
      VideoFileSource bad(dir / name);
      bad.Open();
      FAIL() << name;
    } catch (const CaptureError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}

TEST(ImageSequence, ReadsFramesAndNamesAMissingImage) {
  const auto dir = TempDir("imgseq");
  for (int i = 0; i < 6; ++i) {
    if (i == 3) continue;  // a missing image
    char name[64];
    std::snprintf(name, sizeof name, "frame_%04d.png", i + 10);
    cv::imwrite((dir / name).string(), TestImage(48, 32, 3, i));
  }
  std::ofstream(dir / "frame_0015.png") << "not a png";  // a corrupt image (frame 5)
  ImageSequenceSource src((dir / "frame_%04d.png").string(), 10, 6, 50);
  src.Open();
  EXPECT_EQ(src.FrameCount(), 6);
  EXPECT_EQ(src.width(), 48);
  EXPECT_EQ(cv::norm(src.ReadAt(4).image, TestImage(48, 32, 3, 4), cv::NORM_INF), 0);
  EXPECT_EQ(src.ReadAt(4).timestamp_ns, 80'000'000);
  try {
    src.ReadAt(3);
    FAIL();
  } catch (const CaptureError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("frame 3"), std::string::npos) << m;
    EXPECT_NE(m.find("frame_0013.png"), std::string::npos) << m;
    EXPECT_NE(m.find("missing"), std::string::npos) << m;
  }
  try {
    src.ReadAt(5);
    FAIL();
  } catch (const CaptureError& e) {
    EXPECT_NE(std::string(e.what()).find("frame_0015.png"), std::string::npos) << e.what();
  }
  // Sequential reading: the missing frame throws, reading goes on after it.
  Frame f;
  int ok = 0, errors = 0;
  while (true) {
    try {
      if (!src.Read(f)) break;
      ++ok;
    } catch (const CaptureError&) {
      ++errors;
    }
  }
  EXPECT_EQ(ok, 4);
  EXPECT_EQ(errors, 2);
  // From a folder.
  auto folder = ImageSequenceSource::FromFolder(dir, ".png", 25);
  EXPECT_EQ(folder.FrameCount(), 5);  // the five files present
}

}  // namespace
}  // namespace artiface::capture
