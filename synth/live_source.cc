#include "synth/live_source.h"

#include <cmath>
#include <thread>

namespace artiface::synth {

SyntheticCameraSource::SyntheticCameraSource(std::shared_ptr<const SceneRenderer> renderer,
                                             std::vector<FrameArticulation> session,
                                             LiveSourceOptions options)
    : renderer_(std::move(renderer)), session_(std::move(session)), options_(options) {
  if (!renderer_) throw capture::CaptureError("synthetic scene: no renderer");
  if (options_.fps <= 0)
    throw capture::CaptureError("synthetic scene: the frame rate must be positive");
}

void SyntheticCameraSource::Start() {
  started_ = true;
  start_time_ = std::chrono::steady_clock::now();
}

capture::Frame SyntheticCameraSource::ReadAt(int64_t index) {
  if (index < 0 || index >= FrameCount()) {
    throw capture::CaptureError("synthetic scene: frame " + std::to_string(index) +
                                " out of range (" + std::to_string(FrameCount()) + " frames)");
  }
  capture::Frame f;
  truth_ = renderer_->Render(index, session_[static_cast<size_t>(index)], f.image);
  f.sequence = index;
  f.timestamp_ns = std::llround(static_cast<double>(index) * 1e9 / options_.fps);
  f.format = capture::PixelFormat::kBgr24;
  return f;
}

bool SyntheticCameraSource::Read(capture::Frame& frame) {
  if (!started_) Start();
  if (options_.drop_every > 0 && delivered_ > 0 && delivered_ % options_.drop_every == 0 &&
      last_drop_at_ != delivered_) {
    ++scene_frame_;  // the camera lost this one
    last_drop_at_ = delivered_;
  }
  if (scene_frame_ >= FrameCount()) return false;
  if (options_.real_time) {
    std::this_thread::sleep_until(
        start_time_ + std::chrono::nanoseconds(
                          std::llround(static_cast<double>(scene_frame_) * 1e9 / options_.fps)));
  }
  frame = ReadAt(scene_frame_);
  ++scene_frame_;
  ++delivered_;
  return true;
}

void SyntheticCameraSource::SeekTo(int64_t index) {
  if (index < 0 || index > FrameCount()) {
    throw capture::CaptureError("synthetic scene: cannot seek to frame " + std::to_string(index));
  }
  scene_frame_ = index;
  delivered_ = 0;
  last_drop_at_ = -1;
}

}  // namespace artiface::synth
