#include "capture/v4l2_source.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <opencv2/core.hpp>

namespace artiface::capture {

namespace {

int Xioctl(int fd, unsigned long request, void* arg) {
  int r;
  do {
    r = ioctl(fd, request, arg);
  } while (r == -1 && errno == EINTR);
  return r;
}

std::string Errno() { return std::strerror(errno); }

// The order in which formats are chosen when none is asked for: what converts cheapest and
// keeps the most information first.
const uint32_t kPreference[] = {V4L2_PIX_FMT_BGR24,  V4L2_PIX_FMT_RGB24,  V4L2_PIX_FMT_YUYV,
                                V4L2_PIX_FMT_UYVY,   V4L2_PIX_FMT_NV12,   V4L2_PIX_FMT_MJPEG,
                                V4L2_PIX_FMT_SRGGB8, V4L2_PIX_FMT_SBGGR8, V4L2_PIX_FMT_SGRBG8,
                                V4L2_PIX_FMT_SGBRG8, V4L2_PIX_FMT_GREY};

}  // namespace

std::string FourccName(uint32_t f) {
  std::string s;
  for (int i = 0; i < 4; ++i) s += static_cast<char>((f >> (8 * i)) & 0xFF);
  return s;
}

uint32_t FourccFromName(const std::string& n) {
  if (n.size() != 4) return 0;
  return v4l2_fourcc(n[0], n[1], n[2], n[3]);
}

bool V4l2LayoutOf(uint32_t f, RawLayout* l) {
  switch (f) {
    case V4L2_PIX_FMT_GREY:
      *l = RawLayout::kGray8;
      return true;
    case V4L2_PIX_FMT_Y16:
      *l = RawLayout::kGray16Le;
      return true;
    case V4L2_PIX_FMT_RGB24:
      *l = RawLayout::kRgb24;
      return true;
    case V4L2_PIX_FMT_BGR24:
      *l = RawLayout::kBgr24;
      return true;
    // Memory order B, G, R, X/A.
    case V4L2_PIX_FMT_BGR32:
    case V4L2_PIX_FMT_ABGR32:
    case V4L2_PIX_FMT_XBGR32:
      *l = RawLayout::kBgrx32;
      return true;
    // Memory order R, G, B, X/A.
    case V4L2_PIX_FMT_RGBA32:
    case V4L2_PIX_FMT_RGBX32:
      *l = RawLayout::kXbgr32Rgb;
      return true;
    case V4L2_PIX_FMT_YUYV:
      *l = RawLayout::kYuyv;
      return true;
    case V4L2_PIX_FMT_UYVY:
      *l = RawLayout::kUyvy;
      return true;
    case V4L2_PIX_FMT_YVYU:
      *l = RawLayout::kYvyu;
      return true;
    case V4L2_PIX_FMT_VYUY:
      *l = RawLayout::kVyuy;
      return true;
    case V4L2_PIX_FMT_NV12:
      *l = RawLayout::kNv12;
      return true;
    case V4L2_PIX_FMT_NV21:
      *l = RawLayout::kNv21;
      return true;
    case V4L2_PIX_FMT_YUV420:
      *l = RawLayout::kYuv420;
      return true;
    case V4L2_PIX_FMT_YVU420:
      *l = RawLayout::kYvu420;
      return true;
    case V4L2_PIX_FMT_SRGGB8:
      *l = RawLayout::kBayerRggb8;
      return true;
    case V4L2_PIX_FMT_SBGGR8:
      *l = RawLayout::kBayerBggr8;
      return true;
    case V4L2_PIX_FMT_SGRBG8:
      *l = RawLayout::kBayerGrbg8;
      return true;
    case V4L2_PIX_FMT_SGBRG8:
      *l = RawLayout::kBayerGbrg8;
      return true;
    case V4L2_PIX_FMT_MJPEG:
    case V4L2_PIX_FMT_JPEG:
      *l = RawLayout::kMjpeg;
      return true;
    default:
      return false;
  }
}

std::vector<DeviceInfo> ListV4l2Devices() {
  std::vector<DeviceInfo> out;
  std::vector<std::string> nodes;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev", ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("video", 0) == 0) nodes.push_back(e.path().string());
  }
  std::sort(nodes.begin(), nodes.end());
  for (const auto& node : nodes) {
    const int fd = open(node.c_str(), O_RDWR | O_NONBLOCK);
    if (fd < 0) continue;
    v4l2_capability cap{};
    if (Xioctl(fd, VIDIOC_QUERYCAP, &cap) == 0) {
      const uint32_t caps =
          (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
      if ((caps & V4L2_CAP_VIDEO_CAPTURE) && (caps & V4L2_CAP_STREAMING)) {
        DeviceInfo d;
        d.spec = "v4l2:" + node;
        d.backend = "v4l2";
        d.name = reinterpret_cast<const char*>(cap.card);
        std::string formats;
        v4l2_fmtdesc fd_desc{};
        fd_desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        for (fd_desc.index = 0; Xioctl(fd, VIDIOC_ENUM_FMT, &fd_desc) == 0; ++fd_desc.index) {
          RawLayout l;
          formats += (formats.empty() ? "" : " ") + FourccName(fd_desc.pixelformat) +
                     (V4l2LayoutOf(fd_desc.pixelformat, &l) ? "" : "(unsupported)");
        }
        d.details = std::string("driver ") + reinterpret_cast<const char*>(cap.driver) +
                    ", formats " + formats;
        out.push_back(std::move(d));
      }
    }
    close(fd);
  }
  return out;
}

V4l2Source::V4l2Source(std::string device, CameraControls controls, V4l2SourceOptions options)
    : device_(std::move(device)), controls_(std::move(controls)), options_(options) {}

V4l2Source::~V4l2Source() { Close(); }

std::string V4l2Source::Describe() const {
  return "V4L2 device '" + device_ + "'" + (card_.empty() ? "" : " (" + card_ + ")");
}

void V4l2Source::SetControl(uint32_t id, int64_t value, const std::string& what) {
  v4l2_queryctrl q{};
  q.id = id;
  if (Xioctl(fd_, VIDIOC_QUERYCTRL, &q) != 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED)) {
    throw CaptureError(Describe() + ": the device has no " + what + " control");
  }
  if (value < q.minimum || value > q.maximum) {
    throw CaptureError(Describe() + ": " + what + " " + std::to_string(value) +
                       " is outside the device's range " + std::to_string(q.minimum) + ".." +
                       std::to_string(q.maximum));
  }
  v4l2_control c{};
  c.id = id;
  c.value = static_cast<int32_t>(value);
  if (Xioctl(fd_, VIDIOC_S_CTRL, &c) != 0) {
    throw CaptureError(Describe() + ": setting " + what + ": " + Errno());
  }
}

void V4l2Source::Open() {
  if (fd_ >= 0) return;
  ClearDisconnected();
  fd_ = open(device_.c_str(), O_RDWR | O_NONBLOCK);
  if (fd_ < 0) throw CaptureError(Describe() + ": cannot open: " + Errno());
  try {
    v4l2_capability cap{};
    if (Xioctl(fd_, VIDIOC_QUERYCAP, &cap) != 0) {
      throw CaptureError(Describe() + ": not a V4L2 device: " + Errno());
    }
    card_ = reinterpret_cast<const char*>(cap.card);
    const uint32_t caps =
        (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
      throw CaptureError(Describe() + ": not a (single-planar) video capture device");
    }
    if (!(caps & V4L2_CAP_STREAMING)) {
      throw CaptureError(Describe() + ": does not stream (no mmap I/O)");
    }
    offered_.clear();
    v4l2_fmtdesc desc{};
    desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    for (desc.index = 0; Xioctl(fd_, VIDIOC_ENUM_FMT, &desc) == 0; ++desc.index)
      offered_.push_back(desc.pixelformat);

    uint32_t want = 0;
    if (controls_.pixel_format) {
      want = FourccFromName(*controls_.pixel_format);
      RawLayout l;
      if (!want || !V4l2LayoutOf(want, &l)) {
        throw CaptureError(Describe() + ": pixel format '" + *controls_.pixel_format +
                           "' is not one the station converts");
      }
      if (std::find(offered_.begin(), offered_.end(), want) == offered_.end()) {
        std::string list;
        for (uint32_t f : offered_) list += " " + FourccName(f);
        throw CaptureError(Describe() + ": pixel format '" + *controls_.pixel_format +
                           "' is not offered (the device offers" + list + ")");
      }
    } else {
      for (uint32_t f : kPreference) {
        if (std::find(offered_.begin(), offered_.end(), f) != offered_.end()) {
          want = f;
          break;
        }
      }
      if (!want) throw CaptureError(Describe() + ": offers no pixel format the station converts");
    }
    v4l2_format fmt{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (Xioctl(fd_, VIDIOC_G_FMT, &fmt) != 0)
      throw CaptureError(Describe() + ": G_FMT: " + Errno());
    fmt.fmt.pix.pixelformat = want;
    if (controls_.width) fmt.fmt.pix.width = static_cast<uint32_t>(*controls_.width);
    if (controls_.height) fmt.fmt.pix.height = static_cast<uint32_t>(*controls_.height);
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
    fmt.fmt.pix.bytesperline = 0;
    if (Xioctl(fd_, VIDIOC_S_FMT, &fmt) != 0) {
      throw CaptureError(Describe() + ": setting the format " + FourccName(want) + ": " + Errno());
    }
    if (fmt.fmt.pix.pixelformat != want) {
      throw CaptureError(Describe() + ": asked for " + FourccName(want) + ", the driver chose " +
                         FourccName(fmt.fmt.pix.pixelformat));
    }
    fourcc_ = want;
    V4l2LayoutOf(fourcc_, &layout_);
    width_ = static_cast<int>(fmt.fmt.pix.width);
    height_ = static_cast<int>(fmt.fmt.pix.height);
    stride_ = fmt.fmt.pix.bytesperline;
    image_size_ = fmt.fmt.pix.sizeimage;
    // Grey frames are taken as full range unless the driver says limited (V4L2's default
    // for luma formats is limited in theory, but vivid and UVC grey cameras send full range:
    // measured in the VM test). OpenCV's Y'CbCr conversions assume limited range BT.601.
    expand_limited_grey_ = StationFormatOf(layout_) == PixelFormat::kGray8 &&
                           fmt.fmt.pix.quantization == V4L2_QUANTIZATION_LIM_RANGE;

    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (controls_.fps) {
      if (Xioctl(fd_, VIDIOC_G_PARM, &parm) != 0 ||
          !(parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
        throw CaptureError(Describe() + ": the frame rate cannot be set");
      }
      parm.parm.capture.timeperframe.numerator = 1000;
      parm.parm.capture.timeperframe.denominator =
          static_cast<uint32_t>(std::lround(*controls_.fps * 1000));
      if (Xioctl(fd_, VIDIOC_S_PARM, &parm) != 0) {
        throw CaptureError(Describe() + ": setting the frame rate: " + Errno());
      }
    }
    fps_ = 0;
    if (Xioctl(fd_, VIDIOC_G_PARM, &parm) == 0 && parm.parm.capture.timeperframe.numerator > 0) {
      fps_ = static_cast<double>(parm.parm.capture.timeperframe.denominator) /
             parm.parm.capture.timeperframe.numerator;
    }
    if (controls_.exposure_us) {
      SetControl(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL, "manual exposure");
      // V4L2_CID_EXPOSURE_ABSOLUTE is in units of 100 us.
      SetControl(V4L2_CID_EXPOSURE_ABSOLUTE, std::lround(*controls_.exposure_us / 100.0),
                 "exposure");
    }
    if (controls_.gain) SetControl(V4L2_CID_GAIN, std::lround(*controls_.gain), "gain");
    if (controls_.white_balance_k) {
      SetControl(V4L2_CID_AUTO_WHITE_BALANCE, 0, "automatic white balance");
      SetControl(V4L2_CID_WHITE_BALANCE_TEMPERATURE, std::lround(*controls_.white_balance_k),
                 "white balance temperature");
    }
    if (controls_.trigger || controls_.packet_size || controls_.offset_x || controls_.offset_y) {
      throw CaptureError(Describe() + ": trigger, packet size and ROI offsets are GigE settings");
    }
  } catch (...) {
    close(fd_);
    fd_ = -1;
    throw;
  }
}

void V4l2Source::Start() {
  Open();
  if (streaming_) return;
  v4l2_requestbuffers req{};
  req.count = static_cast<uint32_t>(options_.buffers);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (Xioctl(fd_, VIDIOC_REQBUFS, &req) != 0 || req.count < 2) {
    throw CaptureError(Describe() + ": cannot get mmap buffers: " + Errno());
  }
  buffers_.assign(req.count, {});
  dmabuf_fds_.clear();
  for (uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (Xioctl(fd_, VIDIOC_QUERYBUF, &b) != 0) {
      throw CaptureError(Describe() + ": QUERYBUF: " + Errno());
    }
    void* p = mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
    if (p == MAP_FAILED) throw CaptureError(Describe() + ": mmap: " + Errno());
    buffers_[i] = {p, b.length};
    if (options_.export_dmabuf) {
      v4l2_exportbuffer e{};
      e.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      e.index = i;
      e.flags = O_RDONLY | O_CLOEXEC;
      if (Xioctl(fd_, VIDIOC_EXPBUF, &e) == 0) dmabuf_fds_.push_back(e.fd);
    }
    if (Xioctl(fd_, VIDIOC_QBUF, &b) != 0) throw CaptureError(Describe() + ": QBUF: " + Errno());
  }
  v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Xioctl(fd_, VIDIOC_STREAMON, &type) != 0) {
    throw CaptureError(Describe() + ": STREAMON: " + Errno());
  }
  streaming_ = true;
  unwrap_.Reset();
  stats_ = {};
}

void V4l2Source::Stop() {
  if (!streaming_) return;
  streaming_ = false;
  v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  Xioctl(fd_, VIDIOC_STREAMOFF, &type);
  for (int f : dmabuf_fds_) close(f);
  dmabuf_fds_.clear();
  for (auto& b : buffers_) munmap(b.data, b.length);
  buffers_.clear();
  v4l2_requestbuffers req{};
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  Xioctl(fd_, VIDIOC_REQBUFS, &req);
}

void V4l2Source::Close() {
  if (fd_ < 0) return;
  Stop();
  close(fd_);
  fd_ = -1;
}

bool V4l2Source::Read(Frame& frame) {
  if (!streaming_) throw CaptureError(Describe() + ": Read() before Start()");
  while (true) {
    if (disconnected()) return false;
    pollfd p{fd_, POLLIN, 0};
    const int r = poll(&p, 1, options_.poll_ms);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) throw CaptureError(Describe() + ": poll: " + Errno());
    if (r == 0) continue;
    if (p.revents & (POLLERR | POLLHUP | POLLNVAL)) {
      if (!(p.revents & POLLIN)) {
        MarkDisconnected("the device reported an error or went away");
        return false;
      }
    }
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (Xioctl(fd_, VIDIOC_DQBUF, &b) != 0) {
      if (errno == EAGAIN) continue;
      if (errno == ENODEV || errno == EIO) {
        MarkDisconnected("the device went away (" + Errno() + ")");
        return false;
      }
      throw CaptureError(Describe() + ": DQBUF: " + Errno());
    }
    int64_t gap = 0;
    const int64_t seq = unwrap_.Next(b.sequence, &gap);
    if (b.flags & V4L2_BUF_FLAG_ERROR) {
      ++stats_.frames_incomplete;
      Xioctl(fd_, VIDIOC_QBUF, &b);
      continue;
    }
    const auto* data = static_cast<const uint8_t*>(buffers_[b.index].data);
    const size_t used = b.bytesused ? b.bytesused : buffers_[b.index].length;
    last_raw_.assign(data, data + used);
    // Read the timestamp before QBUF: queueing rewrites `b`.
    const int64_t ts_ns = static_cast<int64_t>(b.timestamp.tv_sec) * 1000000000LL +
                          static_cast<int64_t>(b.timestamp.tv_usec) * 1000LL;
    if (Xioctl(fd_, VIDIOC_QBUF, &b) != 0) throw CaptureError(Describe() + ": QBUF: " + Errno());
    frame.image = ConvertToStation(last_raw_.data(), last_raw_.size(), width_, height_,
                                   layout_ == RawLayout::kMjpeg ? 0 : stride_, layout_,
                                   Describe() + ", frame " + std::to_string(seq));
    if (expand_limited_grey_) {
      static const cv::Mat lut = [] {
        cv::Mat l(1, 256, CV_8UC1);
        for (int i = 0; i < 256; ++i)
          l.at<uint8_t>(i) = cv::saturate_cast<uint8_t>((i - 16) * 255.0 / 219.0);
        return l;
      }();
      cv::LUT(frame.image, lut, frame.image);
    }
    frame.sequence = seq;
    frame.timestamp_ns = ts_ns;
    frame.format = StationFormatOf(layout_);
    stats_.camera_sequence_gaps += gap;
    ++stats_.frames_delivered;
    return true;
  }
}

}  // namespace artiface::capture
