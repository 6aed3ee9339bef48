// Intra-only lossless coding of single frames with FFmpeg's libavcodec (HuffYUV in FFmpeg's
// "ffvhuff" variant, FFV1 with every frame a keyframe) or no coding at all (raw). Every
// encoded frame decodes on its own, which is what makes frame-exact random access and
// crash-safe recording simple. A frame is cut into horizontal slices coded independently,
// one thread each, so that coding and decoding use both cores. See docs/capture.md for the
// measured speeds.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "capture/frame_source.h"

namespace artiface::capture {

enum class Codec { kRaw = 0, kHuffyuv = 1, kFfv1 = 2 };
const char* CodecName(Codec codec);
/// "raw", "huffyuv", "ffv1"; throws CaptureError naming `what` otherwise.
Codec ParseCodec(const std::string& name, const std::string& what);

class LosslessEncoder {
 public:
  /// `slices` horizontal bands coded in parallel (1 = one thread).
  LosslessEncoder(Codec codec, int width, int height, PixelFormat format, int slices = 2);
  ~LosslessEncoder();
  LosslessEncoder(const LosslessEncoder&) = delete;
  LosslessEncoder& operator=(const LosslessEncoder&) = delete;

  /// Codec configuration the decoder needs (slice layout and each slice's codec
  /// configuration); empty for raw.
  const std::vector<uint8_t>& extradata() const { return extradata_; }
  /// Encodes one image (the encoder's size and format) into `out` (replaced).
  void Encode(const cv::Mat& image, std::vector<uint8_t>& out);

 private:
  struct Slice;
  Codec codec_;
  int width_, height_;
  PixelFormat format_;
  std::vector<uint8_t> extradata_;
  std::vector<std::unique_ptr<Slice>> slices_;
  std::vector<std::vector<uint8_t>> slice_out_;
  cv::Mat scratch_;
};

class LosslessDecoder {
 public:
  LosslessDecoder(Codec codec, int width, int height, PixelFormat format,
                  const std::vector<uint8_t>& extradata);
  ~LosslessDecoder();
  LosslessDecoder(const LosslessDecoder&) = delete;
  LosslessDecoder& operator=(const LosslessDecoder&) = delete;

  /// Decodes one encoded frame into `out` (allocated to the size and format). Throws
  /// CaptureError (without file context; the caller adds it) on a decoding failure.
  void Decode(const uint8_t* data, size_t size, cv::Mat& out);

 private:
  struct Slice;
  Codec codec_;
  int width_, height_;
  PixelFormat format_;
  std::vector<std::unique_ptr<Slice>> slices_;
};

/// CRC-32 (IEEE 802.3) of a byte range.
uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc = 0);

}  // namespace artiface::capture
