// An image sequence (PNG, TIFF, BMP, JPEG... anything OpenCV's imgcodecs reads) as a frame
// source: either a printf pattern with a frame range ("take/frame_%06d.png", 0..N-1) or every
// file with an extension in a folder, in name order. A missing or unreadable image is an
// error naming the file and the frame; the other frames stay readable.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "capture/frame_source.h"

namespace artiface::capture {

class ImageSequenceSource : public SeekableFrameSource {
 public:
  /// Frames first_index .. first_index + count - 1 of `pattern` (one printf integer
  /// conversion such as %06d). Timestamps are frame / fps.
  ImageSequenceSource(std::string pattern, int64_t first_index, int64_t count, double fps);
  /// Every file of `folder` whose name ends with `extension` (".png"), sorted by name.
  static ImageSequenceSource FromFolder(const std::filesystem::path& folder,
                                        const std::string& extension, double fps);

  void Open() override;
  void Start() override {}
  void Stop() override {}
  /// The next frame. A missing or undecodable image throws CaptureError; the position still
  /// advances, so the caller may skip it and go on.
  bool Read(Frame& frame) override;
  std::string Describe() const override;
  int width() const override { return width_; }
  int height() const override { return height_; }
  PixelFormat format() const override { return format_; }
  double nominal_fps() const override { return fps_; }

  int64_t FrameCount() const override { return static_cast<int64_t>(files_.size()); }
  Frame ReadAt(int64_t index) override;
  void SeekTo(int64_t index) override;
  const std::filesystem::path& FileOf(int64_t index) const {
    return files_.at(static_cast<size_t>(index));
  }

 private:
  ImageSequenceSource() = default;
  std::string description_;
  std::vector<std::filesystem::path> files_;
  double fps_ = 0;
  int width_ = 0, height_ = 0;
  PixelFormat format_ = PixelFormat::kBgr24;
  bool opened_ = false;
  int64_t position_ = 0;
};

}  // namespace artiface::capture
