// The whole session's processing (calibrate, track every take, representative frames,
// table, models) as a multiple of decoding its video alone, measured in the same run on a
// small synthetic study (6 items of 16 frames, a calibration sequence of 6 frames). The
// study is written once before timing; each processing run starts from a fresh copy of its
// database. Counter `x_decode` = processing time / decoding time of all the takes' frames.
//
// BM_TakeDecodeAndTrack: one take of the study (apa, 16 frames) through the tracking adapter
// four ways, in the same iteration so that they share the machine's load: (a) decoding its
// frames alone, (b) tracking alone on frames decoded beforehand, (c) decoding and tracking in
// turn on one thread, (d) TrackTake, which decodes ahead on a thread of its own. Counters, per
// frame in ms: decode_ms, track_ms, sequential_ms, overlapped_ms, and wait_ms (the tracking
// waiting for a frame in (d)); `x_sequential` = overlapped / sequential, `x_ideal` =
// overlapped / max(decode, track) (1.0 = the decoding entirely hidden); `cores_sequential`
// and `cores_overlapped` = the process's CPU time / wall time in (c) and (d): how much of the
// two cores the run got (the overlap can only gain if the machine has a core to spare);
// `decode_cpu_ms`, `track_cpu_ms` and `overlapped_cpu_ms` = the process's CPU time a frame in
// (a), (b) and (d), all threads (the decoder decodes a frame's slices in parallel), and
// `cores_decode` its cores in (a).
#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <functional>
#include <vector>

#include <benchmark/benchmark.h>

#include "capture/recording.h"
#include "pipeline/process.h"
#include "pipeline/synthetic_session.h"
#include "pipeline/track_take_adapter.h"
#include "session/store.h"
#include "util/error.h"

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

// The tracking input of the study's take "apa", with the calibration of a processed copy of
// the study (processed once, before any timing).
const TakeTrackingInput& OverlapTake() {
  static const TakeTrackingInput in = [] {
    const fs::path db = Study().db.parent_path() / "overlap.db";
    for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db.string() + suffix);
    fs::copy_file(Study().db, db);
    ProcessSession(db.string(), ProcessOptions{});
    session::SessionStore s(db.string());
    const std::vector<session::Take> takes = s.Takes();
    const auto it = std::find_if(takes.begin(), takes.end(), [](const session::Take& t) {
      return fs::path(t.video_path).parent_path().filename() == "apa";
    });
    if (it == takes.end()) throw InputError("bench: the study has no take 'apa'");
    auto input_of = [&](const session::Take& t) {
      return TakeTrackingInput{t.video_path,
                               *s.CurrentCalibration(),
                               *s.StationFile("rig"),
                               *s.StationFile("bead_layout"),
                               s.TakeLabels(t.id),
                               "take " + std::to_string(t.id),
                               {},
                               {}};
    };
    // As `session process` does: the lamps once, from the session's first take.
    TakeTrackingInput apa = input_of(*it);
    apa.lamps = EstimateSessionLamps(input_of(takes.front()));
    return apa;
  }();
  return in;
}

double ProcessCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Wall-clock seconds of `run`; adds the process's CPU seconds meanwhile to `*cpu` if given.
double SecondsOf(const std::function<void()>& run, double* cpu = nullptr) {
  const double c0 = ProcessCpuSeconds();
  const auto t0 = std::chrono::steady_clock::now();
  run();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (cpu) *cpu += ProcessCpuSeconds() - c0;
  return wall;
}

void BM_TakeDecodeAndTrack(benchmark::State& state) {
  const TakeTrackingInput& in = OverlapTake();
  const auto discard = [](std::vector<session::FrameResult>&& b, bool) {
    benchmark::DoNotOptimize(b.data());
  };
  const JobContext job;
  double decode = 0, track = 0, sequential = 0, overlapped = 0, waiting = 0;
  double cpu_decode = 0, cpu_track = 0, cpu_sequential = 0, cpu_overlapped = 0;
  int64_t frames = 0;
  for (auto _ : state) {
    // (a) Decoding alone, each frame once in order (as the tracking reads them).
    std::vector<capture::Frame> decoded;
    decode += SecondsOf(
        [&] {
          capture::RecordingReader r(in.video);
          r.Open();
          r.set_cache_frames(0);
          capture::Frame f;
          while (r.Read(f)) decoded.push_back(std::move(f));
        },
        &cpu_decode);
    const auto n = static_cast<int64_t>(decoded.size());
    frames = n;
    // (b) Tracking alone, on the frames decoded in (a).
    track += SecondsOf(
        [&] {
          size_t next = 0;
          TrackTakeFrames(
              in, n,
              [&](capture::Frame& f) {
                f = std::move(decoded[next++]);
                return true;
              },
              8, discard, job);
        },
        &cpu_track);
    // (c) Decoding and tracking in turn on this thread.
    sequential += SecondsOf(
        [&] {
          capture::RecordingReader r(in.video);
          r.Open();
          r.set_cache_frames(0);
          TrackTakeFrames(
              in, r.FrameCount(), [&](capture::Frame& f) { return r.Read(f); }, 8, discard, job);
        },
        &cpu_sequential);
    // (d) The adapter: decoding ahead on a thread of its own, overlapped with the tracking.
    overlapped += SecondsOf([&] { waiting += TrackTake(in, 8, discard, job).seconds_waiting; },
                            &cpu_overlapped);
  }
  const double per_frame_ms = 1e3 / static_cast<double>(frames * state.iterations());
  state.counters["frames"] = static_cast<double>(frames);
  state.counters["decode_ms"] = decode * per_frame_ms;
  state.counters["track_ms"] = track * per_frame_ms;
  state.counters["sequential_ms"] = sequential * per_frame_ms;
  state.counters["overlapped_ms"] = overlapped * per_frame_ms;
  state.counters["wait_ms"] = waiting * per_frame_ms;
  state.counters["x_sequential"] = overlapped / sequential;
  state.counters["x_ideal"] = overlapped / std::max(decode, track);
  state.counters["cores_sequential"] = cpu_sequential / sequential;
  // The process's CPU time a frame (all its threads): what the cores must give, whatever
  // else runs on them. On two free cores the overlapped take needs at least
  // max(decode_ms, (decode_cpu_ms + track_cpu_ms) / 2) a frame.
  state.counters["decode_cpu_ms"] = cpu_decode * per_frame_ms;
  state.counters["track_cpu_ms"] = cpu_track * per_frame_ms;
  state.counters["overlapped_cpu_ms"] = cpu_overlapped * per_frame_ms;
  state.counters["cores_decode"] = cpu_decode / decode;
  state.counters["cores_overlapped"] = cpu_overlapped / overlapped;
}
BENCHMARK(BM_TakeDecodeAndTrack)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace artiface::pipeline

BENCHMARK_MAIN();
