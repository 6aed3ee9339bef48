#include "capture/lossless_codec.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <exception>
#include <thread>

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

namespace {

template <typename T>
void PutLe(std::vector<uint8_t>& v, T x) {
  const size_t at = v.size();
  v.resize(at + sizeof x);
  std::memcpy(v.data() + at, &x, sizeof x);
}

template <typename T>
T GetLe(const uint8_t* p, size_t size, size_t& at) {
  if (at + sizeof(T) > size) throw CaptureError("codec data is truncated");
  T x;
  std::memcpy(&x, p + at, sizeof x);
  at += sizeof x;
  return x;
}

// Runs fn(i) for i in [0, n): slices 1.. on their own threads, slice 0 on the caller's;
// rethrows the first exception.
template <typename Fn>
void ForEachSlice(size_t n, Fn fn) {
  std::vector<std::exception_ptr> errors(n);
  std::vector<std::thread> threads;
  for (size_t i = 1; i < n; ++i) {
    threads.emplace_back([&, i] {
      try {
        fn(i);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    });
  }
  try {
    fn(0);
  } catch (...) {
    errors[0] = std::current_exception();
  }
  for (auto& t : threads) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace

struct LosslessEncoder::Slice {
  AVCodecContext* ctx = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  int row0 = 0, rows = 0;
  cv::Mat scratch;
  ~Slice() {
    avcodec_free_context(&ctx);
    av_frame_free(&frame);
    av_packet_free(&packet);
  }
};

LosslessEncoder::LosslessEncoder(Codec codec, int width, int height, PixelFormat format, int slices)
    : codec_(codec), width_(width), height_(height), format_(format) {
  if (width <= 0 || height <= 0) {
    throw CaptureError("encoder: invalid frame size " + std::to_string(width) + "x" +
                       std::to_string(height));
  }
  if (codec == Codec::kRaw) return;
  const AVCodec* enc = avcodec_find_encoder(CodecId(codec));
  if (enc == nullptr) throw CaptureError(std::string("encoder: FFmpeg lacks ") + CodecName(codec));
  // Bands of an even number of rows (HuffYUV and FFV1 accept any, even keeps chroma-safe).
  const int n = std::clamp(slices, 1, std::max(1, height / 16));
  PutLe<uint32_t>(extradata_, static_cast<uint32_t>(n));
  int row = 0;
  for (int i = 0; i < n; ++i) {
    auto sl = std::make_unique<Slice>();
    sl->row0 = row;
    sl->rows = i == n - 1 ? height - row : (height / n) & ~1;
    row += sl->rows;
    sl->ctx = avcodec_alloc_context3(enc);
    sl->ctx->width = width;
    sl->ctx->height = sl->rows;
    sl->ctx->pix_fmt = AvFormat(codec, format);
    sl->ctx->time_base = AVRational{1, 1000};
    sl->ctx->thread_count = 1;
    sl->ctx->gop_size = 1;  // every frame a keyframe (FFV1), so each decodes alone
    const int err = avcodec_open2(sl->ctx, enc, nullptr);
    if (err < 0) {
      throw CaptureError(std::string("encoder: cannot open ") + CodecName(codec) + " for " +
                         PixelFormatName(format) + ": " + AvError(err));
    }
    PutLe<int32_t>(extradata_, sl->row0);
    PutLe<int32_t>(extradata_, sl->rows);
    PutLe<uint32_t>(extradata_, static_cast<uint32_t>(std::max(0, sl->ctx->extradata_size)));
    if (sl->ctx->extradata_size > 0) {
      extradata_.insert(extradata_.end(), sl->ctx->extradata,
                        sl->ctx->extradata + sl->ctx->extradata_size);
    }
    sl->frame = av_frame_alloc();
    sl->packet = av_packet_alloc();
    slices_.push_back(std::move(sl));
  }
  slice_out_.resize(slices_.size());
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
  ForEachSlice(slices_.size(), [&](size_t i) {
    Slice& sl = *slices_[i];
    cv::Mat band = image.rowRange(sl.row0, sl.row0 + sl.rows);
    if (NeedsBgr0(codec_, format_)) {
      cv::cvtColor(band, sl.scratch, cv::COLOR_BGR2BGRA);
      band = sl.scratch;
    }
    AVFrame* f = sl.frame;
    f->format = sl.ctx->pix_fmt;
    f->width = width_;
    f->height = sl.rows;
    f->data[0] = band.data;
    f->linesize[0] = static_cast<int>(band.step[0]);
    f->pts = 0;
    int err = avcodec_send_frame(sl.ctx, f);
    if (err < 0)
      throw CaptureError(std::string("encoder: ") + CodecName(codec_) + ": " + AvError(err));
    std::vector<uint8_t>& o = slice_out_[i];
    o.clear();
    while ((err = avcodec_receive_packet(sl.ctx, sl.packet)) == 0) {
      o.insert(o.end(), sl.packet->data, sl.packet->data + sl.packet->size);
      av_packet_unref(sl.packet);
    }
    if (err != AVERROR(EAGAIN) && err != AVERROR_EOF) {
      throw CaptureError(std::string("encoder: ") + CodecName(codec_) + ": " + AvError(err));
    }
    if (o.empty())
      throw CaptureError(std::string("encoder: ") + CodecName(codec_) + " returned no packet");
  });
  out.clear();
  PutLe<uint32_t>(out, static_cast<uint32_t>(slices_.size()));
  for (const auto& o : slice_out_) PutLe<uint32_t>(out, static_cast<uint32_t>(o.size()));
  for (const auto& o : slice_out_) out.insert(out.end(), o.begin(), o.end());
}

struct LosslessDecoder::Slice {
  AVCodecContext* ctx = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  std::vector<uint8_t> padded;
  cv::Mat scratch;
  int row0 = 0, rows = 0;
  ~Slice() {
    avcodec_free_context(&ctx);
    av_frame_free(&frame);
    av_packet_free(&packet);
  }
};

LosslessDecoder::LosslessDecoder(Codec codec, int width, int height, PixelFormat format,
                                 const std::vector<uint8_t>& extradata)
    : codec_(codec), width_(width), height_(height), format_(format) {
  if (codec == Codec::kRaw) return;
  const AVCodec* dec = avcodec_find_decoder(CodecId(codec));
  if (dec == nullptr) throw CaptureError(std::string("decoder: FFmpeg lacks ") + CodecName(codec));
  size_t at = 0;
  const uint32_t n = GetLe<uint32_t>(extradata.data(), extradata.size(), at);
  if (n == 0 || n > 64) throw CaptureError("decoder: invalid slice count " + std::to_string(n));
  int expected_row = 0;
  for (uint32_t i = 0; i < n; ++i) {
    auto sl = std::make_unique<Slice>();
    sl->row0 = GetLe<int32_t>(extradata.data(), extradata.size(), at);
    sl->rows = GetLe<int32_t>(extradata.data(), extradata.size(), at);
    const uint32_t size = GetLe<uint32_t>(extradata.data(), extradata.size(), at);
    if (sl->row0 != expected_row || sl->rows <= 0 || at + size > extradata.size()) {
      throw CaptureError("decoder: invalid slice layout");
    }
    expected_row += sl->rows;
    sl->ctx = avcodec_alloc_context3(dec);
    sl->ctx->width = width;
    sl->ctx->height = sl->rows;
    sl->ctx->pix_fmt = AvFormat(codec, format);
    sl->ctx->thread_count = 1;
    if (size > 0) {
      sl->ctx->extradata = static_cast<uint8_t*>(av_mallocz(size + AV_INPUT_BUFFER_PADDING_SIZE));
      std::memcpy(sl->ctx->extradata, extradata.data() + at, size);
      sl->ctx->extradata_size = static_cast<int>(size);
    }
    at += size;
    const int err = avcodec_open2(sl->ctx, dec, nullptr);
    if (err < 0)
      throw CaptureError(std::string("decoder: cannot open ") + CodecName(codec) + ": " +
                         AvError(err));
    sl->frame = av_frame_alloc();
    sl->packet = av_packet_alloc();
    slices_.push_back(std::move(sl));
  }
  if (expected_row != height) throw CaptureError("decoder: the slices do not cover the frame");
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
  size_t at = 0;
  const uint32_t n = GetLe<uint32_t>(data, size, at);
  if (n != slices_.size())
    throw CaptureError("frame has " + std::to_string(n) + " slices, expected " +
                       std::to_string(slices_.size()));
  std::vector<size_t> offsets(n), sizes(n);
  size_t pos = at + 4 * static_cast<size_t>(n);
  for (uint32_t i = 0; i < n; ++i) {
    sizes[i] = GetLe<uint32_t>(data, size, at);
    offsets[i] = pos;
    pos += sizes[i];
  }
  if (pos != size) throw CaptureError("slice sizes do not add up to the frame size");
  ForEachSlice(n, [&](size_t i) {
    Slice& sl = *slices_[i];
    sl.padded.assign(data + offsets[i], data + offsets[i] + sizes[i]);
    sl.padded.resize(sizes[i] + AV_INPUT_BUFFER_PADDING_SIZE, 0);
    AVPacket* p = sl.packet;
    p->data = sl.padded.data();
    p->size = static_cast<int>(sizes[i]);
    p->flags = AV_PKT_FLAG_KEY;
    int err = avcodec_send_packet(sl.ctx, p);
    if (err < 0)
      throw CaptureError(std::string(CodecName(codec_)) + " decoding failed: " + AvError(err));
    err = avcodec_receive_frame(sl.ctx, sl.frame);
    if (err < 0)
      throw CaptureError(std::string(CodecName(codec_)) + " decoding failed: " + AvError(err));
    AVFrame* f = sl.frame;
    if (f->width != width_ || f->height != sl.rows) {
      av_frame_unref(f);
      throw CaptureError(std::string(CodecName(codec_)) + " decoded a slice of another size");
    }
    // The decoded layout: what was encoded, or (HuffYUV's rgb24 streams) bgr0, whose bytes
    // are then our R, G, B, 0 because our BGR bytes were labelled rgb24.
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
    cv::Mat band = out.rowRange(sl.row0, sl.row0 + sl.rows);
    if (conversion >= 0 && f->linesize[0] > 0) {
      // Converted straight from the decoder's buffer (a top-down image): no copy of it first.
      const cv::Mat decoded(sl.rows, width_, type, f->data[0], static_cast<size_t>(f->linesize[0]));
      cv::cvtColor(decoded, band, conversion);
      av_frame_unref(f);
      return;
    }
    cv::Mat& dst = conversion < 0 ? band : sl.scratch;
    if (conversion >= 0) dst.create(sl.rows, width_, type);
    // Rows one by one: a decoder may hand out a bottom-up image (negative line size).
    const size_t row_bytes = static_cast<size_t>(width_) * dst.elemSize();
    for (int r = 0; r < sl.rows; ++r) {
      std::memcpy(dst.ptr(r), f->data[0] + static_cast<ptrdiff_t>(r) * f->linesize[0], row_bytes);
    }
    if (conversion >= 0) cv::cvtColor(dst, band, conversion);
    av_frame_unref(f);
  });
}

}  // namespace artiface::capture
