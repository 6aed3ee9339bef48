#include "capture/frame_source.h"

namespace artiface::capture {

const char* PixelFormatName(PixelFormat format) {
  switch (format) {
    case PixelFormat::kBgr24:
      return "bgr24";
    case PixelFormat::kGray8:
      return "gray8";
    case PixelFormat::kBgra32:
      return "bgra32";
  }
  return "unknown";
}

int ChannelCount(PixelFormat format) {
  switch (format) {
    case PixelFormat::kBgr24:
      return 3;
    case PixelFormat::kGray8:
      return 1;
    case PixelFormat::kBgra32:
      return 4;
  }
  return 0;
}

int CvType(PixelFormat format) { return CV_MAKETYPE(CV_8U, ChannelCount(format)); }

PixelFormat FormatOfMat(const cv::Mat& image, const std::string& context) {
  if (image.depth() == CV_8U) {
    if (image.channels() == 3) return PixelFormat::kBgr24;
    if (image.channels() == 1) return PixelFormat::kGray8;
    if (image.channels() == 4) return PixelFormat::kBgra32;
  }
  throw CaptureError(context + ": unsupported pixel format (OpenCV type " +
                     std::to_string(image.type()) + "; supported: 8-bit gray, BGR, BGRA)");
}

}  // namespace artiface::capture
