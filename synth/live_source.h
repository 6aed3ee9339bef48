// The synthetic scene as a live virtual camera: a capture::FrameSource that renders the
// session's frames on demand, optionally paced to the frame rate, optionally dropping frames
// (gaps in the sequence numbers, as a USB or GigE camera does under load). The truth of the
// last frame delivered is kept for the caller.
#pragma once

#include <chrono>
#include <memory>
#include <vector>

#include "capture/devices.h"
#include "capture/frame_source.h"
#include "synth/scene.h"

namespace artiface::synth {

struct LiveSourceOptions {
  double fps = 60;
  bool real_time = false;  // sleep until each frame is due
  int drop_every = 0;      // if > 0, the camera drops one frame after every `drop_every`
};

class SyntheticCameraSource : public capture::SeekableFrameSource {
 public:
  SyntheticCameraSource(std::shared_ptr<const SceneRenderer> renderer,
                        std::vector<FrameArticulation> session, LiveSourceOptions options = {});

  void Open() override {}
  void Start() override;
  void Stop() override { started_ = false; }
  bool Read(capture::Frame& frame) override;
  std::string Describe() const override { return "synthetic scene"; }
  int width() const override { return renderer_->rig().camera.width_px; }
  int height() const override { return renderer_->rig().camera.height_px; }
  capture::PixelFormat format() const override { return capture::PixelFormat::kBgr24; }
  double nominal_fps() const override { return options_.fps; }

  int64_t FrameCount() const override { return static_cast<int64_t>(session_.size()); }
  /// Frame `index` of the session (sequence = scene frame number, no drops).
  capture::Frame ReadAt(int64_t index) override;
  void SeekTo(int64_t index) override;

  /// The truth of the last frame Read() or ReadAt() delivered.
  const FrameTruth& last_truth() const { return truth_; }

 private:
  std::shared_ptr<const SceneRenderer> renderer_;
  std::vector<FrameArticulation> session_;
  LiveSourceOptions options_;
  int64_t scene_frame_ = 0;  // next scene frame (drops skip some)
  int64_t delivered_ = 0;
  int64_t last_drop_at_ = -1;
  bool started_ = false;
  std::chrono::steady_clock::time_point start_time_;
  FrameTruth truth_;
};

}  // namespace artiface::synth

namespace artiface::synth {

/// Registers the spec "synthetic" (and "synthetic:WIDTHxHEIGHT") with capture/devices.h:
/// the synthetic scene as a live camera paced at its frame rate (controls: width, height,
/// fps), endless (the session repeats). Idempotent.
void RegisterSyntheticSourceScheme();

}  // namespace artiface::synth
