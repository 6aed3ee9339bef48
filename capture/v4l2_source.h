// V4L2 capture devices (UVC webcams, capture cards, the kernel's vivid test driver):
// memory-mapped streaming (buffers also exported as dmabuf where the driver offers it, for
// zero-copy consumers), format negotiation with conversion of YUYV/UYVY/NV12/..., MJPEG, GREY,
// Bayer and RGB layouts to the station's BGR or grey frames, and the exposure, gain,
// white-balance and frame-rate controls. Single-planar capture devices.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "capture/devices.h"
#include "capture/live_camera.h"
#include "capture/pixel_convert.h"

namespace artiface::capture {

/// The capture devices among /dev/video*.
std::vector<DeviceInfo> ListV4l2Devices();

/// A V4L2 fourcc as text ("YUYV") and back; the layout the station converts it from.
std::string FourccName(uint32_t fourcc);
uint32_t FourccFromName(const std::string& name);  // 0 if not 4 characters
bool V4l2LayoutOf(uint32_t fourcc, RawLayout* layout);

struct V4l2SourceOptions {
  int buffers = 4;
  int poll_ms = 200;
  bool export_dmabuf = true;  // VIDIOC_EXPBUF each buffer where the driver offers it
};

class V4l2Source : public LiveCamera {
 public:
  V4l2Source(std::string device, CameraControls controls = {}, V4l2SourceOptions options = {});
  ~V4l2Source() override;

  void Open() override;
  void Start() override;
  void Stop() override;
  bool Read(Frame& frame) override;
  void Close() override;
  std::string Describe() const override;
  int width() const override { return width_; }
  int height() const override { return height_; }
  PixelFormat format() const override { return StationFormatOf(layout_); }
  double nominal_fps() const override { return fps_; }
  LiveStats stats() const override { return stats_; }

  /// The fourccs the device offers (VIDIOC_ENUM_FMT), and the one negotiated.
  const std::vector<uint32_t>& offered_formats() const { return offered_; }
  uint32_t fourcc() const { return fourcc_; }
  /// The dmabuf file descriptors of the streaming buffers (empty if not offered).
  const std::vector<int>& dmabuf_fds() const { return dmabuf_fds_; }
  /// The raw bytes of the last frame as the driver delivered them (before conversion).
  const std::vector<uint8_t>& last_raw() const { return last_raw_; }

 private:
  void SetControl(uint32_t id, int64_t value, const std::string& what);
  std::string device_;
  CameraControls controls_;
  V4l2SourceOptions options_;
  int fd_ = -1;
  std::string card_;
  std::vector<uint32_t> offered_;
  uint32_t fourcc_ = 0;
  RawLayout layout_ = RawLayout::kYuyv;
  int width_ = 0, height_ = 0;
  size_t stride_ = 0, image_size_ = 0;
  bool expand_limited_grey_ = false;  // GREY/Y16 in limited range (16-235): stretch to 0-255
  double fps_ = 0;
  struct Buffer {
    void* data = nullptr;
    size_t length = 0;
  };
  std::vector<Buffer> buffers_;
  std::vector<int> dmabuf_fds_;
  std::vector<uint8_t> last_raw_;
  bool streaming_ = false;
  SequenceUnwrapper unwrap_{int64_t{1} << 32};
  LiveStats stats_;
};

}  // namespace artiface::capture
