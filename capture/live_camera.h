// What every live camera backend (V4L2, libcamera, GigE Vision) adds to the frame-source
// interface: the controls asked for at Open(), the loss accounting, the camera going away and
// coming back, without restarting the program.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>

#include "capture/frame_source.h"

namespace artiface::capture {

/// Settings applied by Open(). Unset fields keep the camera's current value. A setting the
/// camera does not offer, or a value out of its range, is a CaptureError naming the camera
/// and the setting (never silently ignored); values the camera adjusts (a size rounded to its
/// step) are reported by width()/height()/nominal_fps() after Open().
struct CameraControls {
  std::optional<int> width, height;       // image size (GigE: ROI size)
  std::optional<int> offset_x, offset_y;  // ROI offset (GigE)
  std::optional<double> fps;              // frame rate
  std::optional<double> exposure_us;      // exposure time, microseconds (auto off)
  std::optional<double> gain;             // gain in the camera's unit (dB for GigE)
  std::optional<double> white_balance_k;  // colour temperature (V4L2, libcamera)
  /// The camera's own name of a pixel format: GigE "Mono8", "RGB8", "BayerRG8"...;
  /// V4L2 a fourcc "YUYV", "MJPG", "GREY", "RGGB", "RGB3"...; libcamera "YUYV", "BGR888"...
  std::optional<std::string> pixel_format;
  /// GigE: "off" (free running), "software", or a trigger source such as "Line1".
  std::optional<std::string> trigger;
  /// GigE: packet size in bytes; 0 negotiates the largest the path carries.
  std::optional<int> packet_size;
};

/// Losses, by who lost the frame.
struct LiveStats {
  int64_t frames_delivered = 0;
  /// Frames the camera or the link lost: incomplete frames (missing packets, a corrupt
  /// buffer) that were discarded, never delivered, and gaps in the camera's frame counter.
  int64_t frames_incomplete = 0;
  int64_t camera_sequence_gaps = 0;  // frames missing between consecutive delivered frames
  /// Frames the station lost because no buffer was free when they arrived (the reader was
  /// late); 0 on a station that keeps up.
  int64_t frames_lost_by_station = 0;
};

class LiveCamera : public FrameSource {
 public:
  /// Releases the device. Open() (then Start()) may follow: a camera that went away and came
  /// back is reopened this way.
  virtual void Close() = 0;
  virtual LiveStats stats() const = 0;
  /// True once the camera went away (unplugged, powered off, the link lost); Read() then
  /// returns false and disconnect_reason() says what happened. Cleared by Open().
  bool disconnected() const { return disconnected_.load(); }
  std::string disconnect_reason() const {
    std::lock_guard lock(reason_mutex_);
    return reason_;
  }

 protected:
  void MarkDisconnected(const std::string& reason) {
    {
      std::lock_guard lock(reason_mutex_);
      if (disconnected_.load()) return;
      reason_ = reason;
    }
    disconnected_.store(true);
  }
  void ClearDisconnected() {
    std::lock_guard lock(reason_mutex_);
    reason_.clear();
    disconnected_.store(false);
  }

 private:
  std::atomic<bool> disconnected_{false};
  mutable std::mutex reason_mutex_;
  std::string reason_;
};

/// Turns a camera's wrapping frame counter into an increasing sequence number and counts the
/// gaps. `modulus` is the counter's period (GigE Vision 1.x block ids: 65535, zero skipped;
/// V4L2 and libcamera: 2^32).
class SequenceUnwrapper {
 public:
  explicit SequenceUnwrapper(int64_t modulus, int64_t first_value = 0)
      : modulus_(modulus), first_(first_value) {}
  /// The sequence number of a frame with counter `raw`; `gap` receives the frames missing
  /// since the previous call (0 for the first frame).
  int64_t Next(int64_t raw, int64_t* gap) {
    int64_t g = 0;
    if (!last_raw_) {
      sequence_ = 0;
    } else {
      int64_t delta = raw - *last_raw_;
      if (delta <= 0) delta += modulus_;
      g = delta - 1;
      sequence_ += delta;
    }
    last_raw_ = raw;
    if (gap) *gap = g;
    return sequence_;
  }
  void Reset() { last_raw_.reset(); }

 private:
  int64_t modulus_, first_;
  std::optional<int64_t> last_raw_;
  int64_t sequence_ = 0;
};

}  // namespace artiface::capture
