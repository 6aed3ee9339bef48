// Deterministic test images for the capture tests: textured (so that compression is not
// trivial) and different per frame (so that a wrong frame is detected).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

#include "capture/frame_source.h"

namespace artiface::capture::testing {

inline cv::Mat TestImage(int width, int height, int channels, int64_t index) {
  cv::Mat img(height, width, CV_MAKETYPE(CV_8U, channels));
  cv::RNG rng(static_cast<uint64_t>(index) * 7919 + 17);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  // A smooth gradient plus the noise, and the frame number burnt into the first pixels.
  for (int r = 0; r < height; ++r) {
    uint8_t* p = img.ptr(r);
    for (int c = 0; c < width * channels; ++c) {
      p[c] = static_cast<uint8_t>((p[c] / 8) + ((r + c + index * 3) % 200));
    }
  }
  img.ptr(0)[0] = static_cast<uint8_t>(index & 0xFF);
  return img;
}

inline Frame TestFrame(int width, int height, PixelFormat format, int64_t index, int64_t sequence) {
  Frame f;
  f.image = TestImage(width, height, ChannelCount(format), index);
  f.format = format;
  f.sequence = sequence;
  f.timestamp_ns = 1'000'000'000LL + sequence * 16'666'667LL;
  return f;
}

inline std::filesystem::path TempDir(const std::string& name) {
  const auto dir = std::filesystem::path(ARTIFACE_BINARY_DIR) / "test_tmp" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace artiface::capture::testing
