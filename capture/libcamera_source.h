// Cameras behind libcamera (0.0.3): one process-wide camera manager, a stream configured for
// the station's size and pixel format (validated; what the pipeline adjusts is reported, not
// assumed), requests recycled through a completion queue, and the exposure, gain, colour
// temperature and frame-duration controls.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "capture/devices.h"
#include "capture/live_camera.h"
#include "capture/pixel_convert.h"

namespace artiface::capture {

std::vector<DeviceInfo> ListLibcameraCameras();

struct LibcameraSourceOptions {
  int buffers = 4;
  int poll_ms = 200;
};

class LibcameraSource : public LiveCamera {
 public:
  /// `id`: a camera id as ListLibcameraCameras() gives it, or "" / "0" for the first camera.
  LibcameraSource(std::string id, CameraControls controls = {},
                  LibcameraSourceOptions options = {});
  ~LibcameraSource() override;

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

  /// The libcamera pixel format negotiated ("BGR888") and whether validate() adjusted the
  /// configuration asked for.
  const std::string& camera_pixel_format() const { return pixel_format_; }
  bool configuration_adjusted() const { return adjusted_; }

 private:
  struct Impl;
  std::string id_;
  CameraControls controls_;
  LibcameraSourceOptions options_;
  std::unique_ptr<Impl> impl_;
  int width_ = 0, height_ = 0;
  size_t stride_ = 0;
  double fps_ = 0;
  RawLayout layout_ = RawLayout::kBgr24;
  std::string pixel_format_;
  bool adjusted_ = false;
  SequenceUnwrapper unwrap_{int64_t{1} << 32};
  LiveStats stats_;
};

}  // namespace artiface::capture
