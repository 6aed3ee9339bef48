// The baseline most benchmarks print their figures against: copying one 1280x720 BGR frame
// (the memory-bandwidth limit of touching a frame once), measured in the same run.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstring>
#include <vector>

#include <benchmark/benchmark.h>

namespace artiface::bench {

/// Seconds to memcpy one 1280x720x3 frame, averaged over 200 copies.
inline double MemcpyFrameSeconds() {
  std::vector<uint8_t> a(1280 * 720 * 3, 7), b(a.size());
  const auto t0 = std::chrono::steady_clock::now();
  constexpr int kReps = 200;
  for (int i = 0; i < kReps; ++i) {
    a[static_cast<size_t>(i)] = static_cast<uint8_t>(i);
    std::memcpy(b.data(), a.data(), a.size());
    benchmark::DoNotOptimize(b.data());
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / kReps;
}

/// The counters of a per-frame benchmark that ran `frames` frames in `seconds`: frames/s, the
/// frame memcpy measured now (ms), and the time per frame as a multiple of it.
inline void ReportPerFrame(benchmark::State& state, double seconds, int64_t frames) {
  const double per_frame = seconds / static_cast<double>(frames);
  const double memcpy_s = MemcpyFrameSeconds();
  state.counters["fps"] = 1.0 / per_frame;
  state.counters["memcpy_ms"] = memcpy_s * 1e3;
  state.counters["x_memcpy"] = per_frame / memcpy_s;
}

/// Runs `step(f, k)` once per benchmark iteration for frames f = 1, 2, ... of a take of
/// `frames` frames played forward and back (k, its index in the take: the motion stays
/// continuous), and reports the time per frame (ReportPerFrame).
template <class Step>
void TimeForwardAndBack(benchmark::State& state, size_t frames, Step step) {
  const size_t period = 2 * frames - 2;
  size_t f = 1;
  int64_t n = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    const size_t k = f % period < frames ? f % period : period - f % period;
    step(f, k);
    ++f;
    ++n;
  }
  ReportPerFrame(state,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), n);
}

}  // namespace artiface::bench
