// GigE Vision cameras through Aravis 0.8: discovery, the GenICam features the station sets
// (pixel format, ROI, exposure, gain, frame rate, trigger), the packet size, and streaming
// with loss accounting. A frame with missing packets is counted and discarded, never
// delivered. A camera that stops answering (its control channel lost) ends Read() cleanly
// with disconnected() set; Close() then Open() reconnects once it is back.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "capture/devices.h"
#include "capture/live_camera.h"
#include "capture/pixel_convert.h"

namespace artiface::capture {

/// The GigE Vision cameras Aravis discovers (about 1 s: it broadcasts and waits).
std::vector<DeviceInfo> ListGigeCameras();

struct GigeSourceOptions {
  int stream_buffers = 32;  // buffers queued to the stream (each holds one frame)
  /// Read() waits this long for a frame before checking the camera is still there.
  int poll_ms = 100;
  /// With free-running acquisition, no frame for this long probes the control channel;
  /// a camera that does not answer is reported as gone.
  int stall_ms = 2000;
};

class GigeSource : public LiveCamera {
 public:
  /// `address`: an IP address ("192.168.1.20") or an Aravis device id ("Vendor-Model-SN").
  GigeSource(std::string address, CameraControls controls = {}, GigeSourceOptions options = {});
  ~GigeSource() override;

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
  LiveStats stats() const override;

  /// The camera's pixel format name ("Mono8") and the negotiated packet size.
  const std::string& camera_pixel_format() const { return pixel_format_; }
  int packet_size() const { return packet_size_; }
  /// Fires the software trigger (trigger "software").
  void SoftwareTrigger();
  /// Host time (CLOCK_REALTIME ns) at which the last delivered frame's first packet arrived.
  int64_t last_system_timestamp_ns() const { return last_system_ns_; }

 private:
  struct Impl;
  void ApplyControls();
  void Check(void* gerror, const std::string& what);

  std::string address_;
  CameraControls controls_;
  GigeSourceOptions options_;
  std::unique_ptr<Impl> impl_;
  int width_ = 0, height_ = 0, packet_size_ = 0;
  double fps_ = 0;
  RawLayout layout_ = RawLayout::kGray8;
  std::string pixel_format_, model_;
  bool free_running_ = true;
  SequenceUnwrapper unwrap_{65535};
  LiveStats stats_;
  int64_t last_system_ns_ = 0;
};

}  // namespace artiface::capture
