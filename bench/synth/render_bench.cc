// Rendering speed of the synthetic scene at 1280x720 on one core, as frames per second, as a
// ratio to the 30 frames/s target and as a multiple of a frame memcpy measured in the same run.
#include <chrono>
#include <cstring>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "bench/frame_copy.h"
#include "synth/scene.h"

namespace artiface::synth {
namespace {

using bench::MemcpyFrameSeconds;

void BM_RenderFrame1280x720OneCore(benchmark::State& state) {
  cv::setNumThreads(1);
  const SceneRenderer renderer(DefaultRig(1280, 720), DefaultBeadLayout(), SceneOptions{});
  const auto session = GenerateSession({"a", "uSu", "i"}, 20, 1);
  const double memcpy_s = MemcpyFrameSeconds();
  cv::Mat img;
  // Warm the per-jaw-bucket head images (each is ray-cast once, then cached).
  const auto w0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < session.size(); ++i)
    renderer.Render(static_cast<int64_t>(i), session[i], img);
  state.counters["warmup_ms_per_frame"] =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - w0).count() /
      static_cast<double>(session.size());
  size_t f = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        renderer.Render(static_cast<int64_t>(f), session[f % session.size()], img));
    ++f;
  }
  const double per_frame =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() /
      static_cast<double>(f);
  state.counters["fps"] = 1.0 / per_frame;
  state.counters["x_target_30fps"] = (1.0 / per_frame) / 30.0;
  state.counters["memcpy_ms"] = memcpy_s * 1e3;
  state.counters["x_memcpy"] = per_frame / memcpy_s;
}
BENCHMARK(BM_RenderFrame1280x720OneCore)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_TruthOnly(benchmark::State& state) {
  const SceneRenderer renderer(DefaultRig(1280, 720), DefaultBeadLayout(), SceneOptions{});
  const auto session = GenerateSession({"a"}, 20, 1);
  size_t f = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(renderer.Truth(static_cast<int64_t>(f), session[f % session.size()]));
    ++f;
  }
}
BENCHMARK(BM_TruthOnly)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace artiface::synth

BENCHMARK_MAIN();
