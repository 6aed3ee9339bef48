// Lossless recording for live work, and reading it back with frame-exact random access.
//
// A recording is two files (docs/capture.md gives the byte layout and why):
//  - `<name>.afv`: a header (size, pixel format, codec and its configuration) followed by one
//    self-contained chunk per frame (index, sequence number, capture timestamp, CRC-32 of the
//    payload, CRC-32 of the chunk header, then the intra-coded frame). Each frame is handed to
//    the kernel with one write as soon as it is encoded, so a killed recorder leaves every
//    frame written before readable; a damaged or incomplete chunk ends the readable part.
//  - `<name>.afv.frames.csv`: one line per frame, appended and flushed with the frame:
//    index, sequence, timestamp_ns, dropped_before (gap in the sequence numbers before this
//    frame), byte_offset, payload_bytes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "capture/frame_source.h"
#include "capture/lossless_codec.h"

namespace artiface::capture {

struct RecorderOptions {
  Codec codec = Codec::kHuffyuv;
  double nominal_fps = 60;
  /// fsync the files every N frames (0: only at Close). Not needed against a killed process
  /// (the kernel holds the data); it bounds the loss on a power cut.
  int fsync_every_frames = 0;
};

class Recorder {
 public:
  /// Creates `path` and its frame log. Refuses to overwrite an existing file (a recording is
  /// never replaced silently). Throws CaptureError naming the file.
  Recorder(std::filesystem::path path, int width, int height, PixelFormat format,
           RecorderOptions options = {});
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Encodes and appends a frame. Sequence numbers must increase; a jump records the dropped
  /// frames. Throws CaptureError naming the file and the frame (wrong size or format, write
  /// failure such as a full disk); the frames written before stay readable.
  void Write(const Frame& frame);
  /// Syncs and closes both files. Called by the destructor if needed.
  void Close();

  int64_t frames_written() const { return frames_; }
  int64_t frames_dropped() const { return dropped_; }
  int64_t bytes_written() const { return offset_; }
  const std::filesystem::path& path() const { return path_; }
  static std::filesystem::path FrameLogPath(const std::filesystem::path& video);

 private:
  std::filesystem::path path_;
  int width_, height_;
  PixelFormat format_;
  RecorderOptions options_;
  LosslessEncoder encoder_;
  int fd_ = -1, log_fd_ = -1;
  int64_t frames_ = 0, dropped_ = 0, offset_ = 0;
  std::optional<int64_t> last_sequence_;
  std::vector<uint8_t> payload_;
};

/// One line of the frame log.
struct FrameLogRow {
  int64_t index = 0, sequence = 0, timestamp_ns = 0, dropped_before = 0, byte_offset = 0,
          payload_bytes = 0;
};
/// Reads a frame log; a partial last line (a killed recorder) is ignored. Throws
/// CaptureError naming the file and line on a malformed complete line.
std::vector<FrameLogRow> ReadFrameLog(const std::filesystem::path& path);

/// Reads a recording: sequential and frame-exact random access (one pread and one intra
/// decode per frame).
class RecordingReader : public SeekableFrameSource {
 public:
  explicit RecordingReader(std::filesystem::path path);
  ~RecordingReader() override;

  void Open() override;
  void Start() override {}
  void Stop() override {}
  bool Read(Frame& frame) override;
  std::string Describe() const override;
  int width() const override { return width_; }
  int height() const override { return height_; }
  PixelFormat format() const override { return format_; }
  double nominal_fps() const override { return fps_; }

  int64_t FrameCount() const override { return static_cast<int64_t>(index_.size()); }
  Frame ReadAt(int64_t index) override;
  void SeekTo(int64_t index) override;

  Codec codec() const { return codec_; }
  /// True if the file ends inside a frame or a chunk is damaged (e.g. the recorder was
  /// killed); end_message() then says where the readable part ends.
  bool truncated() const { return truncated_; }
  const std::string& end_message() const { return end_message_; }
  /// Keeps the last `frames` decoded frames (default 8): revisiting one while labelling costs
  /// a copy instead of a decode. 0 disables the cache.
  void set_cache_frames(int frames);

  /// Sequence number and timestamp of frame `index` without decoding it.
  int64_t SequenceAt(int64_t index) const { return index_.at(static_cast<size_t>(index)).sequence; }
  int64_t TimestampAt(int64_t index) const {
    return index_.at(static_cast<size_t>(index)).timestamp_ns;
  }

 private:
  struct Entry {
    int64_t offset, sequence, timestamp_ns;
    uint32_t size, crc;
  };
  std::filesystem::path path_;
  int fd_ = -1;
  int width_ = 0, height_ = 0;
  PixelFormat format_ = PixelFormat::kBgr24;
  Codec codec_ = Codec::kRaw;
  double fps_ = 0;
  std::vector<uint8_t> extradata_;
  std::vector<Entry> index_;
  std::unique_ptr<LosslessDecoder> decoder_;
  std::vector<uint8_t> buffer_;
  int64_t position_ = 0;
  int cache_frames_ = 8;
  std::vector<std::pair<int64_t, cv::Mat>> cache_;  // most recent last
  bool truncated_ = false;
  std::string end_message_;
};

}  // namespace artiface::capture
