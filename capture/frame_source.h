// The frame-source interface every camera backend implements (V4L2, libcamera, GigE, video
// files, image sequences, the synthetic scene), and the frame it delivers.
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "util/error.h"

namespace artiface::capture {

/// Pixel layouts a source can deliver (8 bits per channel).
enum class PixelFormat { kBgr24 = 0, kGray8 = 1, kBgra32 = 2 };
const char* PixelFormatName(PixelFormat format);
int ChannelCount(PixelFormat format);
/// The OpenCV type of an image in that format (CV_8UC3, CV_8UC1, CV_8UC4).
int CvType(PixelFormat format);
/// The format of an OpenCV 8-bit image with 1, 3 or 4 channels; throws CaptureError otherwise.
PixelFormat FormatOfMat(const cv::Mat& image, const std::string& context);

/// One frame: the image, the source's sequence number (consecutive unless frames were
/// dropped), the capture time in nanoseconds (the source's clock; a file's presentation time)
/// and the pixel format of `image`.
struct Frame {
  cv::Mat image;
  int64_t sequence = 0;
  int64_t timestamp_ns = 0;
  PixelFormat format = PixelFormat::kBgr24;
};

/// A failure of a source or a recorder: the message names the device or file, the frame
/// (when one is concerned) and what failed.
class CaptureError : public InputError {
 public:
  using InputError::InputError;
};

/// A source of frames. Usage: Open(), Start(), Read() until it returns false, Stop().
/// Errors throw CaptureError.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Opens the device or file and learns its format. Idempotent.
  virtual void Open() = 0;
  /// Starts delivering frames (a camera starts streaming; a file rewinds nothing).
  virtual void Start() = 0;
  /// Stops delivering frames; Start() may follow.
  virtual void Stop() = 0;
  /// The next frame. Returns false at the end of a finite stream. Throws CaptureError on a
  /// failure (the frames before stay valid).
  virtual bool Read(Frame& frame) = 0;
  /// What this source is, for messages: "video file 'x.mkv'", "synthetic scene".
  virtual std::string Describe() const = 0;

  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual PixelFormat format() const = 0;
  /// Nominal frame rate (frames per second), 0 if unknown.
  virtual double nominal_fps() const = 0;
};

/// A finite source with frame-exact random access (recordings, image sequences).
class SeekableFrameSource : public FrameSource {
 public:
  /// Number of readable frames (for a truncated file: the complete frames before the damage).
  virtual int64_t FrameCount() const = 0;
  /// Frame `index` (0-based, in presentation order). Throws CaptureError naming the file and
  /// the frame if it is out of range or cannot be decoded. Does not move Read()'s position.
  virtual Frame ReadAt(int64_t index) = 0;
  /// Moves Read()'s position to `index`.
  virtual void SeekTo(int64_t index) = 0;
};

}  // namespace artiface::capture
