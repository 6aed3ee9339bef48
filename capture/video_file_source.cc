#include "capture/video_file_source.h"

#include <algorithm>
#include <cmath>
#include <cstring>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/error.h>
#include <libavutil/pixdesc.h>
#include <libswscale/swscale.h>
}

namespace artiface::capture {
namespace {

std::string AvError(int err) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(err, buf, sizeof buf);
  return buf;
}

}  // namespace

struct VideoFileSource::Av {
  AVFormatContext* fmt = nullptr;
  AVCodecContext* dec = nullptr;
  AVPacket* packet = nullptr;
  AVFrame* frame = nullptr;
  SwsContext* sws = nullptr;
  int stream = -1;
  int sws_src_format = -1;
  bool eof_sent = false;
  ~Av() {
    sws_freeContext(sws);
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&dec);
    avformat_close_input(&fmt);
  }
};

VideoFileSource::VideoFileSource(std::filesystem::path path) : path_(std::move(path)) {}
VideoFileSource::~VideoFileSource() = default;

std::string VideoFileSource::Describe() const { return "video file '" + path_.string() + "'"; }

std::string VideoFileSource::Where(int64_t index) const {
  return Describe() + ": frame " + std::to_string(index);
}

void VideoFileSource::Open() {
  if (av_) return;
  auto av = std::make_unique<Av>();
  const std::string name = Describe();
  if (!std::filesystem::exists(path_)) throw CaptureError(name + ": no such file");
  int err = avformat_open_input(&av->fmt, path_.c_str(), nullptr, nullptr);
  if (err < 0) throw CaptureError(name + ": cannot open (" + AvError(err) + ")");
  err = avformat_find_stream_info(av->fmt, nullptr);
  if (err < 0)
    throw CaptureError(name + ": cannot read the stream information (" + AvError(err) + ")");
  const AVCodec* codec = nullptr;
  av->stream = av_find_best_stream(av->fmt, AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0);
  if (av->stream < 0 || codec == nullptr) throw CaptureError(name + ": no decodable video stream");
  AVStream* st = av->fmt->streams[av->stream];
  av->dec = avcodec_alloc_context3(codec);
  avcodec_parameters_to_context(av->dec, st->codecpar);
  av->dec->thread_count = 1;
  err = avcodec_open2(av->dec, codec, nullptr);
  if (err < 0)
    throw CaptureError(name + ": cannot open the " + codec->name + " decoder (" + AvError(err) +
                       ")");
  codec_name_ = codec->name;
  width_ = av->dec->width;
  height_ = av->dec->height;
  const AVPixelFormat pf = av->dec->pix_fmt;
  format_ = (pf == AV_PIX_FMT_GRAY8) ? PixelFormat::kGray8 : PixelFormat::kBgr24;
  if (width_ <= 0 || height_ <= 0)
    throw CaptureError(name + ": the video stream has no frame size");
  const AVRational fr = av_guess_frame_rate(av->fmt, st, nullptr);
  fps_ = fr.den > 0 ? av_q2d(fr) : 0;
  ns_per_tick_ = 1e9 * av_q2d(st->time_base);
  av->packet = av_packet_alloc();
  av->frame = av_frame_alloc();

  // Index: one pass over the packets, no decoding.
  struct Pkt {
    int64_t pts;
    bool key;
  };
  std::vector<Pkt> packets;  // decode order
  int64_t count = 0;
  while (true) {
    err = av_read_frame(av->fmt, av->packet);
    if (err == AVERROR_EOF) break;
    if (err < 0) {
      truncated_ = true;
      end_message_ = name + ": damaged or missing data after frame " + std::to_string(count) +
                     " (" + AvError(err) + "); " + std::to_string(count) + " frames indexed";
      break;
    }
    if (av->packet->stream_index == av->stream) {
      int64_t pts = av->packet->pts != AV_NOPTS_VALUE ? av->packet->pts : av->packet->dts;
      if (pts == AV_NOPTS_VALUE) pts = count;
      const bool key = (av->packet->flags & AV_PKT_FLAG_KEY) != 0;
      if ((av->packet->flags & AV_PKT_FLAG_CORRUPT) != 0) {
        truncated_ = true;
        end_message_ = name + ": frame " + std::to_string(count) +
                       " is incomplete (the file was cut); " + std::to_string(count) +
                       " complete frames are readable";
        av_packet_unref(av->packet);
        break;
      }
      packets.push_back({pts, key});
      intra_only_ &= key;
      ++count;
    }
    av_packet_unref(av->packet);
  }
  if (packets.empty()) throw CaptureError(name + ": no readable video frame");
  if (!packets[0].key) intra_only_ = false;
  // Seek target for each packet: the last keyframe at or before it in decode order.
  std::vector<FrameEntry> entries;
  int64_t last_key = packets[0].pts;
  for (const Pkt& p : packets) {
    if (p.key) last_key = p.pts;
    entries.push_back({p.pts, std::min(last_key, p.pts)});
  }
  std::sort(entries.begin(), entries.end(),
            [](const FrameEntry& a, const FrameEntry& b) { return a.pts < b.pts; });
  frames_ = std::move(entries);
  start_pts_ = frames_.front().pts;
  if (!truncated_)
    end_message_ = name + ": complete, " + std::to_string(frames_.size()) + " frames";
  av_ = std::move(av);
  // Rewind for sequential reading.
  av_seek_frame(av_->fmt, av_->stream, frames_.front().seek_pts, AVSEEK_FLAG_BACKWARD);
  avcodec_flush_buffers(av_->dec);
  decoder_next_ = 0;
}

void VideoFileSource::Convert(Frame& out) {
  AVFrame* f = av_->frame;
  if (f->width != width_ || f->height != height_) {
    throw CaptureError("frame size changed to " + std::to_string(f->width) + "x" +
                       std::to_string(f->height));
  }
  const AVPixelFormat dst = format_ == PixelFormat::kGray8 ? AV_PIX_FMT_GRAY8 : AV_PIX_FMT_BGR24;
  out.image.create(height_, width_, CvType(format_));
  out.format = format_;
  if (f->format == dst) {
    const cv::Mat src(height_, width_, CvType(format_), f->data[0],
                      static_cast<size_t>(f->linesize[0]));
    src.copyTo(out.image);
    return;
  }
  if (av_->sws == nullptr || av_->sws_src_format != f->format) {
    sws_freeContext(av_->sws);
    av_->sws = sws_getContext(width_, height_, static_cast<AVPixelFormat>(f->format), width_,
                              height_, dst, SWS_POINT | SWS_ACCURATE_RND | SWS_FULL_CHR_H_INT,
                              nullptr, nullptr, nullptr);
    av_->sws_src_format = f->format;
    if (av_->sws == nullptr) {
      const char* n = av_get_pix_fmt_name(static_cast<AVPixelFormat>(f->format));
      throw CaptureError(std::string("unsupported pixel format '") + (n ? n : "?") + "'");
    }
  }
  uint8_t* dst_data[4] = {out.image.data, nullptr, nullptr, nullptr};
  int dst_line[4] = {static_cast<int>(out.image.step[0]), 0, 0, 0};
  sws_scale(av_->sws, f->data, f->linesize, 0, height_, dst_data, dst_line);
}

bool VideoFileSource::DecodeUntil(int64_t pts, Frame& out) {
  while (true) {
    int err = avcodec_receive_frame(av_->dec, av_->frame);
    if (err == 0) {
      const int64_t fpts = av_->frame->best_effort_timestamp != AV_NOPTS_VALUE
                               ? av_->frame->best_effort_timestamp
                               : av_->frame->pts;
      if (fpts >= pts) {
        Convert(out);
        av_frame_unref(av_->frame);
        if (fpts != pts)
          throw CaptureError("the decoder skipped this frame (next has pts " +
                             std::to_string(fpts) + ")");
        return true;
      }
      av_frame_unref(av_->frame);
      continue;
    }
    if (err == AVERROR_EOF) return false;
    if (err != AVERROR(EAGAIN)) throw CaptureError("decoding failed (" + AvError(err) + ")");
    // Feed the next packet of the stream.
    while (true) {
      if (av_->eof_sent) return false;
      err = av_read_frame(av_->fmt, av_->packet);
      if (err < 0) {
        avcodec_send_packet(av_->dec, nullptr);
        av_->eof_sent = true;
        break;
      }
      if (av_->packet->stream_index != av_->stream) {
        av_packet_unref(av_->packet);
        continue;
      }
      err = avcodec_send_packet(av_->dec, av_->packet);
      av_packet_unref(av_->packet);
      if (err < 0 && err != AVERROR(EAGAIN))
        throw CaptureError("decoding failed (" + AvError(err) + ")");
      break;
    }
  }
}

Frame VideoFileSource::ReadAt(int64_t index) {
  Open();
  if (index < 0 || index >= FrameCount()) {
    throw CaptureError(Where(index) + ": out of range (" + std::to_string(FrameCount()) +
                       " readable frames" + (truncated_ ? "; " + end_message_ : "") + ")");
  }
  const FrameEntry& e = frames_[static_cast<size_t>(index)];
  Frame out;
  try {
    if (decoder_next_ != index) {
      const int err = av_seek_frame(av_->fmt, av_->stream, e.seek_pts, AVSEEK_FLAG_BACKWARD);
      if (err < 0) throw CaptureError("seek failed (" + AvError(err) + ")");
      avcodec_flush_buffers(av_->dec);
      av_->eof_sent = false;
    }
    if (!DecodeUntil(e.pts, out)) throw CaptureError("the stream ended before this frame");
  } catch (const CaptureError& err) {
    decoder_next_ = -1;
    throw CaptureError(Where(index) + ": " + err.what());
  }
  decoder_next_ = index + 1;
  out.sequence = index;
  out.timestamp_ns = std::llround(static_cast<double>(e.pts - start_pts_) * ns_per_tick_);
  return out;
}

bool VideoFileSource::Read(Frame& frame) {
  Open();
  if (position_ >= FrameCount()) return false;
  const int64_t i = position_++;
  frame = ReadAt(i);
  return true;
}

void VideoFileSource::SeekTo(int64_t index) {
  Open();
  if (index < 0 || index > FrameCount()) {
    throw CaptureError(Describe() + ": cannot seek to frame " + std::to_string(index) + " of " +
                       std::to_string(FrameCount()));
  }
  position_ = index;
}

}  // namespace artiface::capture
