// Live capture from a GigE Vision camera (Aravis's fake camera serving the synthetic scene,
// in-process on a private loopback) at 1280x720 RGB8: recording while previewing.
//  - capture_to_disk_x_camera: frames written to disk per second as a ratio to the camera's
//    rate (1.0: the station keeps up; the recorder's own headroom is in bench_capture);
//  - latency_*_ms: from the camera's timestamp to the frame being in the preview slot;
//  - station_drops, camera_gaps, incomplete: who lost frames;
//  - mismatched_frames: recorded frames not byte-identical to what the camera served
//    (every frame is read back and compared).
// The take lasts ARTIFACE_GIGE_SECONDS (default 5; 60 for the must-show run), codec
// ARTIFACE_GIGE_CODEC (huffyuv, raw, ffv1; default huffyuv), pixel format
// ARTIFACE_GIGE_FORMAT (RGB8 or Mono8; default RGB8).
#include <algorithm>
#include <cstdlib>
#include <thread>

#include <benchmark/benchmark.h>

#include "capture/capture_loop.h"
#include "capture/gige_source.h"
#include "capture/recording.h"
#include "tests/capture/gige_scene_camera.h"

namespace artiface::capture {
namespace {

double EnvDouble(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::atof(v) : fallback;
}

void BM_GigeTake(benchmark::State& state) {
  static std::string why;
  static const bool ok = testing::EnterPrivateNetwork(&why);
  if (!ok) {
    state.SkipWithError(why.c_str());
    return;
  }
  const double fps = static_cast<double>(state.range(0));
  const double seconds = EnvDouble("ARTIFACE_GIGE_SECONDS", 5);
  const char* codec_env = std::getenv("ARTIFACE_GIGE_CODEC");
  const Codec codec = ParseCodec(codec_env ? codec_env : "huffyuv", "ARTIFACE_GIGE_CODEC");
  const char* format_env = std::getenv("ARTIFACE_GIGE_FORMAT");
  const std::string format = format_env && *format_env ? format_env : "RGB8";
  const ArvPixelFormat arv_format =
      format == "Mono8" ? ARV_PIXEL_FORMAT_MONO_8 : ARV_PIXEL_FORMAT_RGB_8_PACKED;
  testing::SceneGigeCamera camera(testing::SceneFrames(1280, 720, 8));
  for (auto _ : state) {
    CameraControls c;
    c.pixel_format = format;
    c.width = 1280;
    c.height = 720;
    c.fps = fps;
    GigeSource src("127.0.0.1", c);
    src.Open();
    const auto dir = std::filesystem::path(ARTIFACE_BINARY_DIR) / "bench_tmp" / "gige";
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    const auto take = dir / "take.afv";
    CaptureLoopOptions lo;
    lo.max_seconds = seconds;
    lo.measure_latency = true;
    lo.recorder.recorder.codec = codec;
    lo.recorder.queue_frames = 64;
    CaptureLoop loop(src, take, lo);
    const int64_t served0 = camera.frames_served();
    loop.Start();
    int64_t previewed = 0, last = 0;
    while (loop.running()) {  // a 60 Hz display
      int64_t n = 0;
      if (loop.LatestFrame(nullptr, &n) && n != last) ++previewed;
      last = n;
      std::this_thread::sleep_for(std::chrono::microseconds(16667));
    }
    const auto t_close = std::chrono::steady_clock::now();
    CaptureReport r = loop.Wait();
    const double close_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_close).count();
    const int64_t served = camera.frames_served() - served0;
    // Read back and compare every frame with what the camera served.
    RecordingReader rec(take);
    rec.Open();
    int64_t mismatched = 0;
    for (int64_t i = 0; i < rec.FrameCount(); ++i) {
      const Frame f = rec.ReadAt(i);
      mismatched += testing::PixelsDiffering(f.image, camera.Served(testing::CounterOf(f.image), 0,
                                                                    0, 1280, 720, arv_format)) != 0;
    }
    std::sort(r.latency_ns.begin(), r.latency_ns.end());
    auto pct = [&](double p) {
      if (r.latency_ns.empty()) return 0.0;
      return static_cast<double>(r.latency_ns[std::min(
                 r.latency_ns.size() - 1,
                 static_cast<size_t>(p * static_cast<double>(r.latency_ns.size())))]) *
             1e-6;
    };
    const double camera_rate = static_cast<double>(r.frames_read + r.camera_gaps) / r.seconds;
    state.counters["seconds"] = r.seconds;
    state.counters["camera_fps"] = camera_rate;
    state.counters["capture_to_disk_x_camera"] =
        static_cast<double>(r.frames_recorded) / (r.seconds + close_s) / camera_rate;
    state.counters["recorded_x_served"] =
        static_cast<double>(r.frames_recorded) / static_cast<double>(std::max<int64_t>(1, served));
    state.counters["frames_recorded"] = static_cast<double>(r.frames_recorded);
    state.counters["previewed"] = static_cast<double>(previewed);
    state.counters["station_drops"] =
        static_cast<double>(r.dropped_by_station + r.camera.frames_lost_by_station);
    state.counters["camera_gaps"] = static_cast<double>(r.camera_gaps);
    state.counters["incomplete"] = static_cast<double>(r.camera.frames_incomplete);
    state.counters["mismatched_frames"] = static_cast<double>(mismatched);
    state.counters["latency_p50_ms"] = pct(0.5);
    state.counters["latency_p99_ms"] = pct(0.99);
    state.counters["latency_max_ms"] =
        r.latency_ns.empty() ? 0 : static_cast<double>(r.latency_ns.back()) * 1e-6;
    std::filesystem::remove_all(dir);
  }
}
BENCHMARK(BM_GigeTake)->Arg(60)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace
}  // namespace artiface::capture

BENCHMARK_MAIN();
