// Lip measurement speed at 1280x720 on one core, both views: locked on (the search window
// around the previous frame's lips) and from a cold start (a coarse key scan of both view
// regions), each as a multiple of a frame memcpy measured in the same run. Frames are
// rendered once before timing (decoding is not included).
#include <chrono>
#include <cstring>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "bench/frame_copy.h"
#include "calib/view_camera.h"
#include "synth/articulation.h"
#include "synth/scene.h"
#include "tracking/lips.h"

namespace artiface::tracking {
namespace {

using bench::ReportPerFrame;

struct Fixture {
  synth::SceneRenderer scene{synth::DefaultRig(), synth::DefaultBeadLayout(),
                             synth::SceneOptions{}};
  std::array<calib::ViewCamera, 2> cameras = calib::ViewCamerasOf(scene.rig());
  std::array<cv::Rect, 2> regions;
  std::vector<cv::Mat> frames;
  std::vector<synth::FrameTruth> truths;
  Fixture() {
    const auto& rig = scene.rig();
    regions = {cv::Rect(rig.front.x, rig.front.y, rig.front.width, rig.front.height),
               cv::Rect(rig.profile.x, rig.profile.y, rig.profile.width, rig.profile.height)};
    const auto session = synth::GenerateSession({"a", "u"}, 20, 3);
    for (size_t f = 0; f < session.size(); ++f) {
      cv::Mat bgr;
      truths.push_back(scene.Render(static_cast<int64_t>(f), session[f], bgr));
      frames.push_back(bgr);
    }
  }
};

const Fixture& GetFixture() {
  static const Fixture fixture;
  return fixture;
}

void BM_LipsLockedOn(benchmark::State& state) {
  cv::setNumThreads(1);
  const Fixture& fx = GetFixture();
  LipResult previous =
      MeasureLips(fx.frames[0], fx.cameras, fx.regions, fx.truths[0].world_from_head, LipOptions{});
  bench::TimeForwardAndBack(state, fx.frames.size(), [&](size_t, size_t k) {
    previous = MeasureLips(fx.frames[k], fx.cameras, fx.regions, fx.truths[k].world_from_head,
                           LipOptions{}, &previous);
    benchmark::DoNotOptimize(previous.pro_top);
  });
}
BENCHMARK(BM_LipsLockedOn)->Unit(benchmark::kMillisecond);

void BM_LipsColdStart(benchmark::State& state) {
  cv::setNumThreads(1);
  const Fixture& fx = GetFixture();
  size_t f = 0;
  int64_t n = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    const size_t k = f++ % fx.frames.size();
    benchmark::DoNotOptimize(MeasureLips(fx.frames[k], fx.cameras, fx.regions,
                                         fx.truths[k].world_from_head, LipOptions{})
                                 .pro_top);
    ++n;
  }
  ReportPerFrame(state,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), n);
}
BENCHMARK(BM_LipsColdStart)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace artiface::tracking

BENCHMARK_MAIN();
