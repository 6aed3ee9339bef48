#include "capture/recording.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <sstream>
#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>

namespace artiface::capture {
namespace {

constexpr char kFileMagic[8] = {'A', 'R', 'T', 'I', 'F', 'A', 'V', '1'};
constexpr char kChunkMagic[4] = {'A', 'F', 'R', 'M'};
constexpr size_t kFileHeaderFixed = 56;
constexpr size_t kChunkHeader = 40;
constexpr uint32_t kVersion = 1;

template <typename T>
void Put(uint8_t* dst, size_t at, T v) {
  std::memcpy(dst + at, &v, sizeof v);
}
template <typename T>
T Get(const uint8_t* src, size_t at) {
  T v;
  std::memcpy(&v, src + at, sizeof v);
  return v;
}

std::string Errno() { return std::strerror(errno); }

// Writes all of `iov`, retrying partial writes.
bool WriteAll(int fd, iovec* iov, int count) {
  while (count > 0) {
    const ssize_t n = ::writev(fd, iov, count);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    size_t left = static_cast<size_t>(n);
    while (count > 0 && left >= iov->iov_len) {
      left -= iov->iov_len;
      ++iov;
      --count;
    }
    if (count > 0) {
      iov->iov_base = static_cast<uint8_t*>(iov->iov_base) + left;
      iov->iov_len -= left;
    }
  }
  return true;
}

bool PreadAll(int fd, uint8_t* dst, size_t size, int64_t offset) {
  while (size > 0) {
    const ssize_t n = ::pread(fd, dst, size, offset);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    dst += n;
    size -= static_cast<size_t>(n);
    offset += n;
  }
  return true;
}

}  // namespace

std::filesystem::path Recorder::FrameLogPath(const std::filesystem::path& video) {
  return std::filesystem::path(video.string() + ".frames.csv");
}

Recorder::Recorder(std::filesystem::path path, int width, int height, PixelFormat format,
                   RecorderOptions options)
    : path_(std::move(path)),
      width_(width),
      height_(height),
      format_(format),
      options_(options),
      encoder_(options.codec, width, height, format) {
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    throw CaptureError("recording '" + path_.string() + "': cannot create (" + Errno() +
                       (errno == EEXIST ? "; a recording is never overwritten" : "") + ")");
  }
  const auto log = FrameLogPath(path_);
  log_fd_ = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (log_fd_ < 0) {
    ::close(fd_);
    throw CaptureError("recording '" + log.string() + "': cannot create (" + Errno() + ")");
  }
  const auto& extra = encoder_.extradata();
  std::vector<uint8_t> header(kFileHeaderFixed + extra.size(), 0);
  std::memcpy(header.data(), kFileMagic, 8);
  Put<uint32_t>(header.data(), 8, static_cast<uint32_t>(header.size()));
  Put<uint32_t>(header.data(), 12, kVersion);
  Put<int32_t>(header.data(), 16, width);
  Put<int32_t>(header.data(), 20, height);
  Put<uint32_t>(header.data(), 24, static_cast<uint32_t>(format));
  Put<uint32_t>(header.data(), 28, static_cast<uint32_t>(options.codec));
  Put<double>(header.data(), 32, options.nominal_fps);
  Put<int64_t>(header.data(), 40,
               std::chrono::duration_cast<std::chrono::nanoseconds>(
                   std::chrono::system_clock::now().time_since_epoch())
                   .count());
  Put<uint32_t>(header.data(), 48, static_cast<uint32_t>(extra.size()));
  if (!extra.empty()) std::memcpy(header.data() + kFileHeaderFixed, extra.data(), extra.size());
  uint32_t crc = Crc32(header.data(), 52);
  crc = Crc32(header.data() + kFileHeaderFixed, extra.size(), crc);
  Put<uint32_t>(header.data(), 52, crc);
  iovec iov{header.data(), header.size()};
  const char* log_header = "index,sequence,timestamp_ns,dropped_before,byte_offset,payload_bytes\n";
  iovec liov{const_cast<char*>(log_header), std::strlen(log_header)};
  if (!WriteAll(fd_, &iov, 1) || !WriteAll(log_fd_, &liov, 1)) {
    const std::string err = Errno();
    ::close(fd_);
    ::close(log_fd_);
    throw CaptureError("recording '" + path_.string() + "': cannot write the header (" + err + ")");
  }
  offset_ = static_cast<int64_t>(header.size());
}

Recorder::~Recorder() {
  try {
    Close();
  } catch (const CaptureError&) {
    // Nothing more can be done in a destructor; the frames written are on disk.
  }
}

void Recorder::Write(const Frame& frame) {
  const std::string where = "recording '" + path_.string() + "': frame " + std::to_string(frames_) +
                            " (sequence " + std::to_string(frame.sequence) + ")";
  if (fd_ < 0) throw CaptureError(where + ": the recorder is closed");
  if (frame.image.cols != width_ || frame.image.rows != height_ ||
      frame.image.type() != CvType(format_) || frame.format != format_) {
    throw CaptureError(where + ": frame is " + std::to_string(frame.image.cols) + "x" +
                       std::to_string(frame.image.rows) + " " + PixelFormatName(frame.format) +
                       ", the recording is " + std::to_string(width_) + "x" +
                       std::to_string(height_) + " " + PixelFormatName(format_));
  }
  int64_t dropped_before = 0;
  if (last_sequence_) {
    if (frame.sequence <= *last_sequence_) {
      throw CaptureError(where + ": sequence number does not increase (previous " +
                         std::to_string(*last_sequence_) + ")");
    }
    dropped_before = frame.sequence - *last_sequence_ - 1;
  }
  try {
    encoder_.Encode(frame.image, payload_);
  } catch (const CaptureError& e) {
    throw CaptureError(where + ": " + e.what());
  }
  uint8_t header[kChunkHeader];
  std::memcpy(header, kChunkMagic, 4);
  Put<uint32_t>(header, 4, static_cast<uint32_t>(payload_.size()));
  Put<int64_t>(header, 8, frames_);
  Put<int64_t>(header, 16, frame.sequence);
  Put<int64_t>(header, 24, frame.timestamp_ns);
  Put<uint32_t>(header, 32, Crc32(payload_.data(), payload_.size()));
  Put<uint32_t>(header, 36, Crc32(header, 36));
  iovec iov[2] = {{header, kChunkHeader}, {payload_.data(), payload_.size()}};
  if (!WriteAll(fd_, iov, 2)) throw CaptureError(where + ": write failed (" + Errno() + ")");
  char line[160];
  const int n = std::snprintf(
      line, sizeof line, "%lld,%lld,%lld,%lld,%lld,%zu\n", static_cast<long long>(frames_),
      static_cast<long long>(frame.sequence), static_cast<long long>(frame.timestamp_ns),
      static_cast<long long>(dropped_before), static_cast<long long>(offset_), payload_.size());
  iovec liov{line, static_cast<size_t>(n)};
  if (!WriteAll(log_fd_, &liov, 1)) {
    throw CaptureError(where + ": writing the frame log failed (" + Errno() + ")");
  }
  offset_ += static_cast<int64_t>(kChunkHeader + payload_.size());
  ++frames_;
  dropped_ += dropped_before;
  last_sequence_ = frame.sequence;
  if (options_.fsync_every_frames > 0 && frames_ % options_.fsync_every_frames == 0) {
    ::fdatasync(fd_);
    ::fdatasync(log_fd_);
  }
}

void Recorder::Close() {
  if (fd_ < 0) return;
  const bool ok = ::fsync(fd_) == 0 && ::fsync(log_fd_) == 0;
  const std::string err = ok ? "" : Errno();
  ::close(fd_);
  ::close(log_fd_);
  fd_ = log_fd_ = -1;
  if (!ok) throw CaptureError("recording '" + path_.string() + "': sync failed (" + err + ")");
}

std::vector<FrameLogRow> ReadFrameLog(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CaptureError("frame log '" + path.string() + "': cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  std::vector<FrameLogRow> rows;
  size_t pos = text.find('\n');
  int line_no = 1;
  while (pos != std::string::npos && pos + 1 < text.size()) {
    const size_t end = text.find('\n', pos + 1);
    if (end == std::string::npos) break;  // partial last line: the recorder was killed
    ++line_no;
    const std::string line = text.substr(pos + 1, end - pos - 1);
    pos = end;
    FrameLogRow r;
    long long v[6];
    char tail;
    if (std::sscanf(line.c_str(), "%lld,%lld,%lld,%lld,%lld,%lld%c", &v[0], &v[1], &v[2], &v[3],
                    &v[4], &v[5], &tail) != 6) {
      throw CaptureError("frame log '" + path.string() + "':" + std::to_string(line_no) +
                         ": malformed line '" + line + "'");
    }
    r.index = v[0];
    r.sequence = v[1];
    r.timestamp_ns = v[2];
    r.dropped_before = v[3];
    r.byte_offset = v[4];
    r.payload_bytes = v[5];
    rows.push_back(r);
  }
  return rows;
}

RecordingReader::RecordingReader(std::filesystem::path path) : path_(std::move(path)) {}

RecordingReader::~RecordingReader() {
  if (fd_ >= 0) ::close(fd_);
}

std::string RecordingReader::Describe() const { return "recording '" + path_.string() + "'"; }

void RecordingReader::Open() {
  if (fd_ >= 0) return;
  const std::string name = Describe();
  fd_ = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) throw CaptureError(name + ": cannot open (" + Errno() + ")");
  struct stat st {};
  ::fstat(fd_, &st);
  const int64_t file_size = st.st_size;
  uint8_t fixed[kFileHeaderFixed];
  if (file_size < static_cast<int64_t>(kFileHeaderFixed) ||
      !PreadAll(fd_, fixed, kFileHeaderFixed, 0)) {
    ::close(fd_);
    fd_ = -1;
    throw CaptureError(name + ": too short for a recording header (" + std::to_string(file_size) +
                       " bytes)");
  }
  auto fail = [&](const std::string& what) {
    ::close(fd_);
    fd_ = -1;
    throw CaptureError(name + ": " + what);
  };
  if (std::memcmp(fixed, kFileMagic, 8) != 0) fail("not an Artiface recording (bad magic)");
  if (Get<uint32_t>(fixed, 12) != kVersion)
    fail("unsupported version " + std::to_string(Get<uint32_t>(fixed, 12)));
  const uint32_t header_size = Get<uint32_t>(fixed, 8);
  const uint32_t extra_size = Get<uint32_t>(fixed, 48);
  if (header_size != kFileHeaderFixed + extra_size || header_size > file_size)
    fail("damaged header");
  extradata_.resize(extra_size);
  if (extra_size > 0 && !PreadAll(fd_, extradata_.data(), extra_size, kFileHeaderFixed))
    fail("damaged header");
  uint32_t crc = Crc32(fixed, 52);
  crc = Crc32(extradata_.data(), extradata_.size(), crc);
  if (crc != Get<uint32_t>(fixed, 52)) fail("header CRC mismatch (damaged header)");
  width_ = Get<int32_t>(fixed, 16);
  height_ = Get<int32_t>(fixed, 20);
  const uint32_t fmt = Get<uint32_t>(fixed, 24);
  const uint32_t codec = Get<uint32_t>(fixed, 28);
  if (fmt > 2) fail("unsupported pixel format code " + std::to_string(fmt));
  if (codec > 2) fail("unsupported codec code " + std::to_string(codec));
  format_ = static_cast<PixelFormat>(fmt);
  codec_ = static_cast<Codec>(codec);
  fps_ = Get<double>(fixed, 32);
  if (width_ <= 0 || height_ <= 0) fail("invalid frame size");

  // Index the chunks; the first incomplete or damaged chunk ends the readable part.
  int64_t offset = header_size;
  uint8_t ch[kChunkHeader];
  while (offset < file_size) {
    const int64_t i = static_cast<int64_t>(index_.size());
    const std::string at = "frame " + std::to_string(i) + " at byte " + std::to_string(offset);
    if (file_size - offset < static_cast<int64_t>(kChunkHeader)) {
      truncated_ = true;
      end_message_ = name + ": the file ends inside " + at + " (incomplete chunk header); " +
                     std::to_string(i) + " complete frames are readable";
      break;
    }
    PreadAll(fd_, ch, kChunkHeader, offset);
    if (std::memcmp(ch, kChunkMagic, 4) != 0 || Crc32(ch, 36) != Get<uint32_t>(ch, 36) ||
        Get<int64_t>(ch, 8) != i) {
      truncated_ = true;
      end_message_ = name + ": damaged chunk header at " + at + "; the " + std::to_string(i) +
                     " frames before are readable";
      break;
    }
    const uint32_t size = Get<uint32_t>(ch, 4);
    if (file_size - offset - static_cast<int64_t>(kChunkHeader) < size) {
      truncated_ = true;
      end_message_ = name + ": the file ends inside " + at + " (" +
                     std::to_string(file_size - offset - kChunkHeader) + " of " +
                     std::to_string(size) + " payload bytes); " + std::to_string(i) +
                     " complete frames are readable";
      break;
    }
    index_.push_back({offset + static_cast<int64_t>(kChunkHeader), Get<int64_t>(ch, 16),
                      Get<int64_t>(ch, 24), size, Get<uint32_t>(ch, 32)});
    offset += static_cast<int64_t>(kChunkHeader) + size;
  }
  if (!truncated_) end_message_ = name + ": complete, " + std::to_string(index_.size()) + " frames";
  try {
    decoder_ = std::make_unique<LosslessDecoder>(codec_, width_, height_, format_, extradata_);
  } catch (const CaptureError& e) {
    fail(e.what());
  }
}

Frame RecordingReader::ReadAt(int64_t index) {
  if (fd_ < 0) Open();
  if (index < 0 || index >= FrameCount()) {
    throw CaptureError(Describe() + ": frame " + std::to_string(index) + " out of range (" +
                       std::to_string(FrameCount()) + " readable frames" +
                       (truncated_ ? "; " + end_message_ : "") + ")");
  }
  const Entry& e = index_[static_cast<size_t>(index)];
  for (size_t c = 0; c < cache_.size(); ++c) {
    if (cache_[c].first != index) continue;
    Frame hit;
    hit.sequence = e.sequence;
    hit.timestamp_ns = e.timestamp_ns;
    hit.format = format_;
    hit.image = cache_[c].second.clone();
    std::rotate(cache_.begin() + static_cast<ptrdiff_t>(c),
                cache_.begin() + static_cast<ptrdiff_t>(c) + 1, cache_.end());
    return hit;
  }
  const std::string where = Describe() + ": frame " + std::to_string(index) + " (sequence " +
                            std::to_string(e.sequence) + ")";
  buffer_.resize(e.size);
  // A short read sets no errno: the file was cut short after it was indexed.
  errno = 0;
  if (!PreadAll(fd_, buffer_.data(), e.size, e.offset)) {
    throw CaptureError(where + (errno != 0 ? ": read failed (" + Errno() + ")"
                                           : ": the file ends inside this frame (cut short "
                                             "after it was opened)"));
  }
  if (Crc32(buffer_.data(), e.size) != e.crc)
    throw CaptureError(where + ": payload CRC mismatch (corrupt frame)");
  Frame f;
  f.sequence = e.sequence;
  f.timestamp_ns = e.timestamp_ns;
  f.format = format_;
  try {
    decoder_->Decode(buffer_.data(), buffer_.size(), f.image);
  } catch (const CaptureError& err) {
    throw CaptureError(where + ": " + err.what());
  }
  if (cache_frames_ > 0) {
    if (static_cast<int>(cache_.size()) >= cache_frames_) cache_.erase(cache_.begin());
    cache_.emplace_back(index, f.image.clone());
  }
  return f;
}

void RecordingReader::set_cache_frames(int frames) {
  cache_frames_ = std::max(0, frames);
  while (static_cast<int>(cache_.size()) > cache_frames_) cache_.erase(cache_.begin());
}

bool RecordingReader::Read(Frame& frame) {
  if (fd_ < 0) Open();
  if (position_ >= FrameCount()) return false;
  frame = ReadAt(position_);
  ++position_;
  return true;
}

void RecordingReader::SeekTo(int64_t index) {
  if (fd_ < 0) Open();
  if (index < 0 || index > FrameCount()) {
    throw CaptureError(Describe() + ": cannot seek to frame " + std::to_string(index) + " of " +
                       std::to_string(FrameCount()));
  }
  position_ = index;
}

}  // namespace artiface::capture
