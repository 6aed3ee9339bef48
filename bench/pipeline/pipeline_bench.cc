// The whole session's processing (calibrate, track every take, representative frames,
// table, models) as a multiple of decoding its video alone, measured in the same run on a
// small synthetic study (6 items of 16 frames, a calibration sequence of 6 frames). The
// study is written once before timing; each processing run starts from a fresh copy of its
// database. Counter `x_decode` = processing time / decoding time of all the takes' frames.
#include <chrono>
#include <filesystem>

#include <benchmark/benchmark.h>

#include "capture/recording.h"
#include "pipeline/process.h"
#include "pipeline/synthetic_session.h"
#include "session/store.h"

namespace artiface::pipeline {
namespace {

namespace fs = std::filesystem;

const SyntheticStudy& Study() {
  static const SyntheticStudy st = [] {
    const fs::path dir = fs::temp_directory_path() / "artiface-bench-pipeline";
    fs::remove_all(dir);
    SyntheticStudyOptions o;
    o.dir = dir;
    o.items = {"a", "i", "u", "apa", "iti", "uku"};
    o.frames_per_item = 16;
    o.calibration_frames = 6;
    return WriteSyntheticStudy(o);
  }();
  return st;
}

double DecodeSeconds() {
  const auto t0 = std::chrono::steady_clock::now();
  for (const fs::path& d : Study().take_dirs) {
    capture::RecordingReader r(d / "session.afv");
    r.Open();
    for (int64_t f = 0; f < r.FrameCount(); ++f) benchmark::DoNotOptimize(r.ReadAt(f).image.data);
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void BM_DecodeAllTakes(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(DecodeSeconds());
}
BENCHMARK(BM_DecodeAllTakes)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_ProcessSession(benchmark::State& state) {
  const fs::path db = Study().db.parent_path() / "bench.db";
  double process = 0, decode = 0;
  for (auto _ : state) {
    state.PauseTiming();
    fs::remove(db);
    fs::remove(db.string() + "-wal");
    fs::remove(db.string() + "-shm");
    fs::copy_file(Study().db, db);
    decode += DecodeSeconds();
    state.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    ProcessOptions o;
    o.jobs = static_cast<int>(state.range(0));
    ProcessSession(db.string(), o);
    process += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  state.counters["x_decode"] = process / decode;
}
BENCHMARK(BM_ProcessSession)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace artiface::pipeline

BENCHMARK_MAIN();
