#include "capture/image_sequence_source.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>

namespace artiface::capture {

ImageSequenceSource::ImageSequenceSource(std::string pattern, int64_t first_index, int64_t count,
                                         double fps)
    : description_("image sequence '" + pattern + "'"), fps_(fps) {
  if (count <= 0) throw CaptureError(description_ + ": the frame count must be positive");
  if (fps <= 0) throw CaptureError(description_ + ": the frame rate must be positive");
  if (std::count(pattern.begin(), pattern.end(), '%') != 1) {
    throw CaptureError(description_ +
                       ": the pattern needs exactly one integer conversion such as %06d");
  }
  for (int64_t i = 0; i < count; ++i) {
    char buf[4096];
    std::snprintf(buf, sizeof buf, pattern.c_str(), static_cast<long long>(first_index + i));
    files_.emplace_back(buf);
  }
}

ImageSequenceSource ImageSequenceSource::FromFolder(const std::filesystem::path& folder,
                                                    const std::string& extension, double fps) {
  ImageSequenceSource s;
  s.description_ = "image sequence '" + (folder / ("*" + extension)).string() + "'";
  s.fps_ = fps;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(folder, ec)) {
    if (e.is_regular_file() && e.path().string().ends_with(extension)) s.files_.push_back(e.path());
  }
  if (ec) throw CaptureError(s.description_ + ": cannot list the folder (" + ec.message() + ")");
  std::sort(s.files_.begin(), s.files_.end());
  if (s.files_.empty()) throw CaptureError(s.description_ + ": no image found");
  return s;
}

std::string ImageSequenceSource::Describe() const { return description_; }

void ImageSequenceSource::Open() {
  if (opened_) return;
  // The first readable image gives the size and format.
  for (size_t i = 0; i < files_.size(); ++i) {
    const cv::Mat img = cv::imread(files_[i].string(), cv::IMREAD_UNCHANGED);
    if (img.empty()) continue;
    format_ = FormatOfMat(
        img, description_ + ": frame " + std::to_string(i) + " ('" + files_[i].string() + "')");
    width_ = img.cols;
    height_ = img.rows;
    opened_ = true;
    return;
  }
  throw CaptureError(description_ + ": none of the " + std::to_string(files_.size()) +
                     " images is readable (first: '" + files_.front().string() + "')");
}

static Frame ReadImage(const std::string& where, const std::filesystem::path& file, int width,
                       int height, PixelFormat format) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) {
    throw CaptureError(where + ": file '" + file.string() + "' is missing");
  }
  Frame f;
  f.image = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  if (f.image.empty()) {
    throw CaptureError(where + ": file '" + file.string() +
                       "' cannot be decoded (corrupt or not an image)");
  }
  f.format = FormatOfMat(f.image, where + " ('" + file.string() + "')");
  if (f.image.cols != width || f.image.rows != height || f.format != format) {
    throw CaptureError(where + ": file '" + file.string() + "' is " + std::to_string(f.image.cols) +
                       "x" + std::to_string(f.image.rows) + " " + PixelFormatName(f.format) +
                       ", the sequence is " + std::to_string(width) + "x" + std::to_string(height) +
                       " " + PixelFormatName(format));
  }
  return f;
}

Frame ImageSequenceSource::ReadAt(int64_t index) {
  Open();
  const std::string where = description_ + ": frame " + std::to_string(index);
  if (index < 0 || index >= FrameCount()) {
    throw CaptureError(where + ": out of range (" + std::to_string(FrameCount()) + " frames)");
  }
  Frame f = ReadImage(where, files_[static_cast<size_t>(index)], width_, height_, format_);
  f.sequence = index;
  f.timestamp_ns = std::llround(static_cast<double>(index) * 1e9 / fps_);
  return f;
}

bool ImageSequenceSource::Read(Frame& frame) {
  Open();
  if (position_ >= FrameCount()) return false;
  const int64_t i = position_++;
  frame = ReadAt(i);
  return true;
}

void ImageSequenceSource::SeekTo(int64_t index) {
  if (index < 0 || index > FrameCount()) {
    throw CaptureError(description_ + ": cannot seek to frame " + std::to_string(index));
  }
  position_ = index;
}

}  // namespace artiface::capture
