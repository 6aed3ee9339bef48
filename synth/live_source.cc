#include "synth/live_source.h"

#include <cmath>
#include <cstdio>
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

namespace artiface::synth {

namespace {

// The synthetic camera as a live camera: the scene rendered at the frame rate, forever.
class LiveSyntheticCamera : public capture::LiveCamera {
 public:
  LiveSyntheticCamera(int width, int height, double fps) : fps_(fps) {
    SceneOptions so;
    renderer_ =
        std::make_shared<const SceneRenderer>(DefaultRig(width, height), DefaultBeadLayout(), so);
    std::vector<std::string> items;
    for (const auto& it : ReferenceCorpus()) items.push_back(it.id);
    session_ = GenerateSession(items, 6, 1);
  }
  void Open() override {}
  void Start() override {
    start_ = std::chrono::steady_clock::now();
    next_ = 0;
  }
  void Stop() override {}
  void Close() override {}
  bool Read(capture::Frame& frame) override {
    std::this_thread::sleep_until(
        start_ + std::chrono::nanoseconds(std::llround(static_cast<double>(next_) * 1e9 / fps_)));
    const auto k = static_cast<size_t>(next_) % session_.size();
    renderer_->Render(static_cast<int64_t>(k), session_[k], frame.image);
    frame.sequence = next_;
    frame.timestamp_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
    frame.format = capture::PixelFormat::kBgr24;
    ++next_;
    ++stats_.frames_delivered;
    return true;
  }
  std::string Describe() const override { return "synthetic scene (live)"; }
  int width() const override { return renderer_->rig().camera.width_px; }
  int height() const override { return renderer_->rig().camera.height_px; }
  capture::PixelFormat format() const override { return capture::PixelFormat::kBgr24; }
  double nominal_fps() const override { return fps_; }
  capture::LiveStats stats() const override { return stats_; }

 private:
  double fps_;
  std::shared_ptr<const SceneRenderer> renderer_;
  std::vector<FrameArticulation> session_;
  std::chrono::steady_clock::time_point start_;
  int64_t next_ = 0;
  capture::LiveStats stats_;
};

}  // namespace

void RegisterSyntheticSourceScheme() {
  capture::RegisterSourceScheme(
      "synthetic",
      [](const std::string& target, const capture::CameraControls& c) {
        int w = c.width.value_or(1280), h = c.height.value_or(720);
        if (!target.empty() && std::sscanf(target.c_str(), "%dx%d", &w, &h) != 2) {
          throw InputError("source 'synthetic:" + target + "': expected WIDTHxHEIGHT");
        }
        if (w < 64 || h < 36 || w > 8192 || h > 8192) {
          throw InputError("source 'synthetic': size " + std::to_string(w) + "x" +
                           std::to_string(h) + " out of range (64x36 .. 8192x8192)");
        }
        const double fps = c.fps.value_or(60);
        if (!(fps > 0)) throw InputError("source 'synthetic': the frame rate must be positive");
        return std::unique_ptr<capture::FrameSource>(
            std::make_unique<LiveSyntheticCamera>(w, h, fps));
      },
      [] {
        capture::DeviceInfo d;
        d.spec = "synthetic";
        d.backend = "synthetic";
        d.name = "synthetic mirrored-face scene";
        d.details = "1280x720 BGR at 60 frames/s by default; synthetic:WxH for another size";
        return std::vector<capture::DeviceInfo>{d};
      });
}

}  // namespace artiface::synth
