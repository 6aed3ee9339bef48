// A video file in any container and codec FFmpeg reads (Matroska, AVI, MP4, ...), read with
// libavformat/libavcodec directly. Opening indexes every video packet once (no decoding),
// so that any frame is reached by one seek to the nearest preceding keyframe and the decoding
// of the frames between: a single decode for intra-only codecs (HuffYUV, FFV1, raw).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame_source.h"

namespace artiface::capture {

class VideoFileSource : public SeekableFrameSource {
 public:
  explicit VideoFileSource(std::filesystem::path path);
  ~VideoFileSource() override;

  void Open() override;
  void Start() override {}
  void Stop() override {}
  bool Read(Frame& frame) override;
  std::string Describe() const override;
  int width() const override { return width_; }
  int height() const override { return height_; }
  /// kGray8 for grey sources, kBgr24 for everything else (converted with libswscale).
  PixelFormat format() const override { return format_; }
  double nominal_fps() const override { return fps_; }

  int64_t FrameCount() const override { return static_cast<int64_t>(frames_.size()); }
  Frame ReadAt(int64_t index) override;
  void SeekTo(int64_t index) override;

  /// True if indexing stopped at damaged or missing data before the container's end;
  /// end_message() says after which frame.
  bool truncated() const { return truncated_; }
  const std::string& end_message() const { return end_message_; }
  /// True if every frame is a keyframe (random access decodes one frame).
  bool intra_only() const { return intra_only_; }
  std::string codec_name() const { return codec_name_; }

 private:
  struct FrameEntry {
    int64_t pts;       // presentation timestamp (stream time base)
    int64_t seek_pts;  // pts of the keyframe to seek to before decoding this frame
  };
  struct Av;
  // Decodes forward until the frame with presentation time `pts`; false at end of stream.
  bool DecodeUntil(int64_t pts, Frame& out);
  void Convert(Frame& out);
  std::string Where(int64_t index) const;

  std::filesystem::path path_;
  std::unique_ptr<Av> av_;
  std::vector<FrameEntry> frames_;
  int width_ = 0, height_ = 0;
  PixelFormat format_ = PixelFormat::kBgr24;
  double fps_ = 0;
  int64_t start_pts_ = 0;
  double ns_per_tick_ = 0;
  int64_t position_ = 0;       // next frame Read() returns
  int64_t decoder_next_ = -1;  // frame index the decoder will output next if known
  bool truncated_ = false, intra_only_ = true;
  std::string end_message_, codec_name_;
};

}  // namespace artiface::capture
