#include "capture/lossless_codec.h"

#include <array>
#include <cstring>

#include <opencv2/imgproc.hpp>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavutil/error.h>
#include <libavutil/frame.h>
#include <libavutil/imgutils.h>
#include <libavutil/mem.h>
}

namespace artiface::capture {
namespace {

std::string AvError(int err) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(err, buf, sizeof buf);
  return buf;
}

AVCodecID CodecId(Codec codec) {
  return codec == Codec::kHuffyuv ? AV_CODEC_ID_FFVHUFF : AV_CODEC_ID_FFV1;
}

// The libavcodec pixel format holding our bytes. HuffYUV stores BGR bytes in its rgb24 layout
// (the transform is lossless whatever the channels mean); FFV1 has no 8-bit packed 24-bit
// RGB, so BGR frames go through bgr0.
AVPixelFormat AvFormat(Codec codec, PixelFormat f) {
  switch (f) {
    case PixelFormat::kGray8:
      return AV_PIX_FMT_GRAY8;
    case PixelFormat::kBgr24:
      return codec == Codec::kHuffyuv ? AV_PIX_FMT_RGB24 : AV_PIX_FMT_BGR0;
    case PixelFormat::kBgra32:
      return AV_PIX_FMT_BGRA;
  }
  return AV_PIX_FMT_NONE;
}

bool NeedsBgr0(Codec codec, PixelFormat f) {
  return codec == Codec::kFfv1 && f == PixelFormat::kBgr24;
}

}  // namespace

const char* CodecName(Codec codec) {
  switch (codec) {
    case Codec::kRaw:
      return "raw";
    case Codec::kHuffyuv:
      return "huffyuv";
    case Codec::kFfv1:
      return "ffv1";
  }
  return "unknown";
}

Codec ParseCodec(const std::string& name, const std::string& what) {
  if (name == "raw") return Codec::kRaw;
  if (name == "huffyuv") return Codec::kHuffyuv;
  if (name == "ffv1") return Codec::kFfv1;
  throw CaptureError(what + ": unknown codec '" + name + "' (choose raw, huffyuv or ffv1)");
}

uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc) {
  // Slicing-by-8: eight bytes per step through eight 256-entry tables (about 2 GB/s here,
  // so that checking a 1280x720 frame costs well under a millisecond).
  static const std::array<std::array<uint32_t, 256>, 8> t = [] {
    std::array<std::array<uint32_t, 256>, 8> tab{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      tab[0][i] = c;
    }
    for (uint32_t i = 0; i < 256; ++i) {
      for (int s = 1; s < 8; ++s) tab[s][i] = (tab[s - 1][i] >> 8) ^ tab[0][tab[s - 1][i] & 0xFF];
    }
    return tab;
  }();
  crc = ~crc;
  while (size >= 8) {
    uint32_t lo, hi;
    std::memcpy(&lo, data, 4);
    std::memcpy(&hi, data + 4, 4);
    lo ^= crc;  // little-endian
    crc = t[7][lo & 0xFF] ^ t[6][(lo >> 8) & 0xFF] ^ t[5][(lo >> 16) & 0xFF] ^ t[4][lo >> 24] ^
          t[3][hi & 0xFF] ^ t[2][(hi >> 8) & 0xFF] ^ t[1][(hi >> 16) & 0xFF] ^ t[0][hi >> 24];
    data += 8;
    size -= 8;
  }
  while (size-- > 0) crc = t[0][(crc ^ *data++) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

struct LosslessEncoder::Impl {
  AVCodecContext* ctx = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  cv::Mat scratch;
  ~Impl() {
    avcodec_free_context(&ctx);
    av_frame_free(&frame);
    av_packet_free(&packet);
  }
};

LosslessEncoder::LosslessEncoder(Codec codec, int width, int height, PixelFormat format)
    : codec_(codec), width_(width), height_(height), format_(format) {
  if (width <= 0 || height <= 0) {
    throw CaptureError("encoder: invalid frame size " + std::to_string(width) + "x" +
                       std::to_string(height));
  }
  if (codec == Codec::kRaw) return;
  impl_ = std::make_unique<Impl>();
  const AVCodec* enc = avcodec_find_encoder(CodecId(codec));
  if (enc == nullptr) throw CaptureError(std::string("encoder: FFmpeg lacks ") + CodecName(codec));
  impl_->ctx = avcodec_alloc_context3(enc);
  impl_->ctx->width = width;
  impl_->ctx->height = height;
  impl_->ctx->pix_fmt = AvFormat(codec, format);
  impl_->ctx->time_base = AVRational{1, 1000};
  impl_->ctx->thread_count = 1;
  impl_->ctx->gop_size = 1;  // every frame a keyframe (FFV1), so each decodes alone
  const int err = avcodec_open2(impl_->ctx, enc, nullptr);
  if (err < 0) {
    throw CaptureError(std::string("encoder: cannot open ") + CodecName(codec) + " for " +
                       PixelFormatName(format) + ": " + AvError(err));
  }
  if (impl_->ctx->extradata_size > 0) {
    extradata_.assign(impl_->ctx->extradata, impl_->ctx->extradata + impl_->ctx->extradata_size);
  }
  impl_->frame = av_frame_alloc();
  impl_->packet = av_packet_alloc();
}

LosslessEncoder::~LosslessEncoder() = default;

void LosslessEncoder::Encode(const cv::Mat& image, std::vector<uint8_t>& out) {
  if (image.cols != width_ || image.rows != height_ || image.type() != CvType(format_)) {
    throw CaptureError("encoder: frame is " + std::to_string(image.cols) + "x" +
                       std::to_string(image.rows) + " type " + std::to_string(image.type()) +
                       ", expected " + std::to_string(width_) + "x" + std::to_string(height_) +
                       " " + PixelFormatName(format_));
  }
  if (codec_ == Codec::kRaw) {
    const size_t row = static_cast<size_t>(image.cols) * image.elemSize();
    out.resize(row * image.rows);
    if (image.isContinuous()) {
      std::memcpy(out.data(), image.data, out.size());
    } else {
      for (int r = 0; r < image.rows; ++r) std::memcpy(out.data() + r * row, image.ptr(r), row);
    }
    return;
  }
  const cv::Mat* src = &image;
  if (NeedsBgr0(codec_, format_)) {
    cv::cvtColor(image, impl_->scratch, cv::COLOR_BGR2BGRA);
    src = &impl_->scratch;
  }
  AVFrame* f = impl_->frame;
  f->format = impl_->ctx->pix_fmt;
  f->width = width_;
  f->height = height_;
  f->data[0] = const_cast<uint8_t*>(src->data);
  f->linesize[0] = static_cast<int>(src->step[0]);
  f->pts = 0;
  int err = avcodec_send_frame(impl_->ctx, f);
  if (err < 0) throw CaptureError(std::string("encoder: ") + CodecName(codec_) + ": " + AvError(err));
  out.clear();
  while ((err = avcodec_receive_packet(impl_->ctx, impl_->packet)) == 0) {
    out.insert(out.end(), impl_->packet->data, impl_->packet->data + impl_->packet->size);
    av_packet_unref(impl_->packet);
  }
  if (err != AVERROR(EAGAIN) && err != AVERROR_EOF) {
    throw CaptureError(std::string("encoder: ") + CodecName(codec_) + ": " + AvError(err));
  }
  if (out.empty()) throw CaptureError(std::string("encoder: ") + CodecName(codec_) + " returned no packet");
}

struct LosslessDecoder::Impl {
  AVCodecContext* ctx = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  std::vector<uint8_t> padded;
  cv::Mat scratch;
  ~Impl() {
    avcodec_free_context(&ctx);
    av_frame_free(&frame);
    av_packet_free(&packet);
  }
};

LosslessDecoder::LosslessDecoder(Codec codec, int width, int height, PixelFormat format,
                                 const std::vector<uint8_t>& extradata)
    : codec_(codec), width_(width), height_(height), format_(format) {
  if (codec == Codec::kRaw) return;
  impl_ = std::make_unique<Impl>();
  const AVCodec* dec = avcodec_find_decoder(CodecId(codec));
  if (dec == nullptr) throw CaptureError(std::string("decoder: FFmpeg lacks ") + CodecName(codec));
  impl_->ctx = avcodec_alloc_context3(dec);
  impl_->ctx->width = width;
  impl_->ctx->height = height;
  impl_->ctx->pix_fmt = AvFormat(codec, format);
  impl_->ctx->thread_count = 1;
  if (!extradata.empty()) {
    impl_->ctx->extradata =
        static_cast<uint8_t*>(av_mallocz(extradata.size() + AV_INPUT_BUFFER_PADDING_SIZE));
    std::memcpy(impl_->ctx->extradata, extradata.data(), extradata.size());
    impl_->ctx->extradata_size = static_cast<int>(extradata.size());
  }
  const int err = avcodec_open2(impl_->ctx, dec, nullptr);
  if (err < 0) throw CaptureError(std::string("decoder: cannot open ") + CodecName(codec) + ": " + AvError(err));
  impl_->frame = av_frame_alloc();
  impl_->packet = av_packet_alloc();
}

LosslessDecoder::~LosslessDecoder() = default;

void LosslessDecoder::Decode(const uint8_t* data, size_t size, cv::Mat& out) {
  out.create(height_, width_, CvType(format_));
  if (codec_ == Codec::kRaw) {
    const size_t expected = out.total() * out.elemSize();
    if (size != expected) {
      throw CaptureError("raw frame has " + std::to_string(size) + " bytes, expected " +
                         std::to_string(expected));
    }
    std::memcpy(out.data, data, size);
    return;
  }
  impl_->padded.assign(data, data + size);
  impl_->padded.resize(size + AV_INPUT_BUFFER_PADDING_SIZE, 0);
  AVPacket* p = impl_->packet;
  p->data = impl_->padded.data();
  p->size = static_cast<int>(size);
  p->flags = AV_PKT_FLAG_KEY;
  int err = avcodec_send_packet(impl_->ctx, p);
  if (err < 0) throw CaptureError(std::string(CodecName(codec_)) + " decoding failed: " + AvError(err));
  err = avcodec_receive_frame(impl_->ctx, impl_->frame);
  if (err < 0) throw CaptureError(std::string(CodecName(codec_)) + " decoding failed: " + AvError(err));
  AVFrame* f = impl_->frame;
  if (f->width != width_ || f->height != height_) {
    av_frame_unref(f);
    throw CaptureError(std::string(CodecName(codec_)) + " decoded a frame of another size");
  }
  // The decoded layout: what was encoded, or (HuffYUV's rgb24 streams) bgr0, whose bytes are
  // then our R, G, B, 0 because our BGR bytes were labelled rgb24.
  int type = CvType(format_);
  int conversion = -1;
  if (NeedsBgr0(codec_, format_)) {
    type = CV_8UC4;
    conversion = cv::COLOR_BGRA2BGR;
  } else if (codec_ == Codec::kHuffyuv && format_ == PixelFormat::kBgr24 &&
             f->format == AV_PIX_FMT_BGR0) {
    type = CV_8UC4;
    conversion = cv::COLOR_RGBA2BGR;
  } else if (f->format != AvFormat(codec_, format_)) {
    const int got = f->format;
    av_frame_unref(f);
    throw CaptureError(std::string(CodecName(codec_)) + " decoded an unexpected pixel format (" +
                       std::to_string(got) + ")");
  }
  // Rows one by one: a decoder may hand out a bottom-up image (negative line size).
  cv::Mat& dst = conversion < 0 ? out : impl_->scratch;
  dst.create(height_, width_, type);
  const size_t row_bytes = static_cast<size_t>(width_) * dst.elemSize();
  for (int r = 0; r < height_; ++r) {
    std::memcpy(dst.ptr(r), f->data[0] + static_cast<ptrdiff_t>(r) * f->linesize[0], row_bytes);
  }
  if (conversion >= 0) cv::cvtColor(dst, out, conversion);
  av_frame_unref(f);
}

}  // namespace artiface::capture
