// Conversion of the pixel layouts cameras deliver to the station's frames (8-bit BGR or grey),
// shared by the V4L2, libcamera and GigE Vision backends. OpenCV does the work (cvtColor for
// YUV and Bayer, imdecode for MJPEG); this file only maps layouts and strides.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "capture/frame_source.h"

namespace artiface::capture {

enum class RawLayout {
  kGray8,
  kGray16Le,   // 16-bit little-endian grey; the station keeps the high byte
  kRgb24,      // R, G, B bytes
  kBgr24,      // B, G, R bytes
  kBgrx32,     // B, G, R, X bytes (V4L2 XRGB32/BGR32 "BGR4", libcamera XRGB8888)
  kXbgr32Rgb,  // R, G, B, X bytes (V4L2 XBGR32 "XB24" is R,G,B,X; libcamera XBGR8888)
  kYuyv,
  kUyvy,
  kYvyu,
  kVyuy,
  kNv12,
  kNv21,
  kYuv420,  // planar Y, U, V (I420)
  kYvu420,  // planar Y, V, U (YV12)
  kBayerRggb8,
  kBayerBggr8,
  kBayerGrbg8,
  kBayerGbrg8,
  kMjpeg,
};

const char* RawLayoutName(RawLayout layout);
/// The station format a layout converts to: grey layouts to gray8, the others to bgr24.
PixelFormat StationFormatOf(RawLayout layout);

/// Converts one image. `stride` is the bytes per row of the first plane (0: packed). `size`
/// bounds what is read. Returns a new image (never shares `data`). Throws CaptureError
/// (`context` names the camera and frame) if the buffer is too small or MJPEG does not decode.
cv::Mat ConvertToStation(const uint8_t* data, size_t size, int width, int height, size_t stride,
                         RawLayout layout, const std::string& context);

}  // namespace artiface::capture
