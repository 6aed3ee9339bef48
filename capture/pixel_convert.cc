#include "capture/pixel_convert.h"

#include <cstring>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace artiface::capture {

const char* RawLayoutName(RawLayout layout) {
  switch (layout) {
    case RawLayout::kGray8:
      return "grey 8";
    case RawLayout::kGray16Le:
      return "grey 16";
    case RawLayout::kRgb24:
      return "RGB 24";
    case RawLayout::kBgr24:
      return "BGR 24";
    case RawLayout::kBgrx32:
      return "BGRX 32";
    case RawLayout::kXbgr32Rgb:
      return "RGBX 32";
    case RawLayout::kYuyv:
      return "YUYV";
    case RawLayout::kUyvy:
      return "UYVY";
    case RawLayout::kYvyu:
      return "YVYU";
    case RawLayout::kVyuy:
      return "VYUY";
    case RawLayout::kNv12:
      return "NV12";
    case RawLayout::kNv21:
      return "NV21";
    case RawLayout::kYuv420:
      return "YUV 4:2:0 planar";
    case RawLayout::kYvu420:
      return "YVU 4:2:0 planar";
    case RawLayout::kBayerRggb8:
      return "Bayer RGGB 8";
    case RawLayout::kBayerBggr8:
      return "Bayer BGGR 8";
    case RawLayout::kBayerGrbg8:
      return "Bayer GRBG 8";
    case RawLayout::kBayerGbrg8:
      return "Bayer GBRG 8";
    case RawLayout::kMjpeg:
      return "MJPEG";
  }
  return "?";
}

PixelFormat StationFormatOf(RawLayout layout) {
  return layout == RawLayout::kGray8 || layout == RawLayout::kGray16Le ? PixelFormat::kGray8
                                                                       : PixelFormat::kBgr24;
}

namespace {

// Bytes per pixel of the first plane and the rows of all planes, relative to `height`.
void Geometry(RawLayout layout, int width, size_t* bpp_num, size_t* bpp_den, double* rows) {
  *bpp_den = 1;
  *rows = 1;
  switch (layout) {
    case RawLayout::kGray8:
    case RawLayout::kBayerRggb8:
    case RawLayout::kBayerBggr8:
    case RawLayout::kBayerGrbg8:
    case RawLayout::kBayerGbrg8:
      *bpp_num = 1;
      break;
    case RawLayout::kGray16Le:
    case RawLayout::kYuyv:
    case RawLayout::kUyvy:
    case RawLayout::kYvyu:
    case RawLayout::kVyuy:
      *bpp_num = 2;
      break;
    case RawLayout::kRgb24:
    case RawLayout::kBgr24:
      *bpp_num = 3;
      break;
    case RawLayout::kBgrx32:
    case RawLayout::kXbgr32Rgb:
      *bpp_num = 4;
      break;
    case RawLayout::kNv12:
    case RawLayout::kNv21:
    case RawLayout::kYuv420:
    case RawLayout::kYvu420:
      *bpp_num = 1;
      *rows = 1.5;
      break;
    case RawLayout::kMjpeg:
      *bpp_num = 0;
      break;
  }
  (void)width;
}

}  // namespace

cv::Mat ConvertToStation(const uint8_t* data, size_t size, int width, int height, size_t stride,
                         RawLayout layout, const std::string& context) {
  if (layout == RawLayout::kMjpeg) {
    const cv::Mat bytes(1, static_cast<int>(size), CV_8UC1, const_cast<uint8_t*>(data));
    cv::Mat img = cv::imdecode(bytes, cv::IMREAD_COLOR);
    if (img.empty()) throw CaptureError(context + ": the MJPEG frame does not decode");
    if (img.cols != width || img.rows != height) {
      throw CaptureError(context + ": the MJPEG frame is " + std::to_string(img.cols) + "x" +
                         std::to_string(img.rows) + ", expected " + std::to_string(width) + "x" +
                         std::to_string(height));
    }
    return img;
  }
  size_t num = 0, den = 1;
  double rows = 1;
  Geometry(layout, width, &num, &den, &rows);
  const size_t packed = static_cast<size_t>(width) * num / den;
  if (stride == 0) stride = packed;
  const size_t planar_rows = static_cast<size_t>(height * rows + 0.5);
  const size_t needed = stride * (planar_rows - 1) + packed;
  if (size < needed || stride < packed) {
    throw CaptureError(context + ": the " + std::string(RawLayoutName(layout)) + " buffer holds " +
                       std::to_string(size) + " bytes, " + std::to_string(width) + "x" +
                       std::to_string(height) + " needs " + std::to_string(needed));
  }
  uint8_t* p = const_cast<uint8_t*>(data);
  cv::Mat out;
  switch (layout) {
    case RawLayout::kGray8:
      cv::Mat(height, width, CV_8UC1, p, stride).copyTo(out);
      break;
    case RawLayout::kGray16Le: {
      cv::Mat g16(height, width, CV_16UC1, p, stride);
      g16.convertTo(out, CV_8U, 1.0 / 256.0);
      // convertTo rounds; keep the high byte exactly (no rounding up to 256).
      for (int r = 0; r < height; ++r) {
        const uint16_t* s = g16.ptr<uint16_t>(r);
        uint8_t* d = out.ptr(r);
        for (int c = 0; c < width; ++c) d[c] = static_cast<uint8_t>(s[c] >> 8);
      }
      break;
    }
    case RawLayout::kRgb24:
      cv::cvtColor(cv::Mat(height, width, CV_8UC3, p, stride), out, cv::COLOR_RGB2BGR);
      break;
    case RawLayout::kBgr24:
      cv::Mat(height, width, CV_8UC3, p, stride).copyTo(out);
      break;
    case RawLayout::kBgrx32:
      cv::cvtColor(cv::Mat(height, width, CV_8UC4, p, stride), out, cv::COLOR_BGRA2BGR);
      break;
    case RawLayout::kXbgr32Rgb:
      cv::cvtColor(cv::Mat(height, width, CV_8UC4, p, stride), out, cv::COLOR_RGBA2BGR);
      break;
    case RawLayout::kYuyv:
      cv::cvtColor(cv::Mat(height, width, CV_8UC2, p, stride), out, cv::COLOR_YUV2BGR_YUYV);
      break;
    case RawLayout::kUyvy:
      cv::cvtColor(cv::Mat(height, width, CV_8UC2, p, stride), out, cv::COLOR_YUV2BGR_UYVY);
      break;
    case RawLayout::kYvyu:
      cv::cvtColor(cv::Mat(height, width, CV_8UC2, p, stride), out, cv::COLOR_YUV2BGR_YVYU);
      break;
    case RawLayout::kVyuy: {
      // VYUY is UYVY with U and V swapped: swap them back, then convert.
      cv::Mat tmp(height, width, CV_8UC2);
      for (int r = 0; r < height; ++r) {
        const uint8_t* s = p + stride * static_cast<size_t>(r);
        uint8_t* d = tmp.ptr(r);
        for (int c = 0; c < width * 2; c += 4) {
          d[c] = s[c + 2];
          d[c + 1] = s[c + 1];
          d[c + 2] = s[c];
          d[c + 3] = s[c + 3];
        }
      }
      cv::cvtColor(tmp, out, cv::COLOR_YUV2BGR_UYVY);
      break;
    }
    case RawLayout::kNv12:
    case RawLayout::kNv21:
    case RawLayout::kYuv420:
    case RawLayout::kYvu420: {
      // OpenCV wants the planes contiguous with the luma stride: repack if padded.
      cv::Mat planes(static_cast<int>(planar_rows), width, CV_8UC1);
      if (stride == static_cast<size_t>(width)) {
        std::memcpy(planes.data, p, static_cast<size_t>(width) * planar_rows);
      } else if (layout == RawLayout::kNv12 || layout == RawLayout::kNv21) {
        for (size_t r = 0; r < planar_rows; ++r)
          std::memcpy(planes.ptr(static_cast<int>(r)), p + stride * r, static_cast<size_t>(width));
      } else {
        throw CaptureError(context + ": padded planar YUV 4:2:0 rows are not supported");
      }
      const int code = layout == RawLayout::kNv12     ? cv::COLOR_YUV2BGR_NV12
                       : layout == RawLayout::kNv21   ? cv::COLOR_YUV2BGR_NV21
                       : layout == RawLayout::kYuv420 ? cv::COLOR_YUV2BGR_I420
                                                      : cv::COLOR_YUV2BGR_YV12;
      cv::cvtColor(planes, out, code);
      break;
    }
    // OpenCV names a Bayer pattern by the second row's second and third pixels: an RGGB
    // sensor is COLOR_BayerBG2BGR.
    case RawLayout::kBayerRggb8:
      cv::cvtColor(cv::Mat(height, width, CV_8UC1, p, stride), out, cv::COLOR_BayerBG2BGR);
      break;
    case RawLayout::kBayerBggr8:
      cv::cvtColor(cv::Mat(height, width, CV_8UC1, p, stride), out, cv::COLOR_BayerRG2BGR);
      break;
    case RawLayout::kBayerGrbg8:
      cv::cvtColor(cv::Mat(height, width, CV_8UC1, p, stride), out, cv::COLOR_BayerGB2BGR);
      break;
    case RawLayout::kBayerGbrg8:
      cv::cvtColor(cv::Mat(height, width, CV_8UC1, p, stride), out, cv::COLOR_BayerGR2BGR);
      break;
    case RawLayout::kMjpeg:
      break;
  }
  return out;
}

}  // namespace artiface::capture
