// Recording and reading speed at 1280x720 on realistic frames (the synthetic scene): the
// recorder's throughput per codec as a ratio to a 60 frames/s camera, the file size as a
// ratio to raw, sequential decoding, and frame-exact random access (ours against OpenCV's
// CAP_PROP_POS_FRAMES seek on the same kind of file). Wall-clock times: HuffYUV and FFV1 code
// a frame as two slices on two threads.
#include <chrono>
#include <filesystem>
#include <random>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "capture/recording.h"
#include "capture/video_file_source.h"
#include "synth/scene.h"

namespace artiface::capture {
namespace {

constexpr double kCameraFps = 60;

std::filesystem::path BenchDir() {
  const auto dir = std::filesystem::path(ARTIFACE_BINARY_DIR) / "bench_tmp";
  std::filesystem::create_directories(dir);
  return dir;
}

const std::vector<cv::Mat>& SceneFrames() {
  static const std::vector<cv::Mat> frames = [] {
    cv::setNumThreads(1);
    const synth::SceneRenderer r(synth::DefaultRig(1280, 720), synth::DefaultBeadLayout(), {});
    const auto session = synth::GenerateSession({"a", "i"}, 8, 3);
    std::vector<cv::Mat> out;
    for (size_t i = 0; i < session.size(); ++i) {
      cv::Mat img;
      r.Render(static_cast<int64_t>(i), session[i], img);
      out.push_back(img);
    }
    return out;
  }();
  return frames;
}

void BM_Record(benchmark::State& state) {
  const auto codec = static_cast<Codec>(state.range(0));
  const auto& frames = SceneFrames();
  const auto path = BenchDir() / (std::string("record_") + CodecName(codec) + ".afv");
  int64_t written = 0;
  double seconds = 0;
  int64_t bytes = 0;
  for (auto _ : state) {
    state.PauseTiming();
    std::filesystem::remove(path);
    std::filesystem::remove(Recorder::FrameLogPath(path));
    state.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    {
      RecorderOptions o;
      o.codec = codec;
      Recorder rec(path, 1280, 720, PixelFormat::kBgr24, o);
      for (int i = 0; i < 30; ++i) {
        Frame f;
        f.image = frames[static_cast<size_t>(i) % frames.size()];
        f.sequence = i;
        f.timestamp_ns = i * 16'666'667LL;
        rec.Write(f);
      }
      rec.Close();
      bytes = rec.bytes_written();
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    written += 30;
  }
  const double fps = static_cast<double>(written) / seconds;
  state.counters["fps"] = fps;
  state.counters["x_camera_60fps"] = fps / kCameraFps;
  state.counters["size_vs_raw"] = static_cast<double>(bytes) / (30.0 * 1280 * 720 * 3);
  state.SetLabel(CodecName(codec));
}
BENCHMARK(BM_Record)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(2);

std::filesystem::path MakeRecording(Codec codec, int n) {
  const auto path = BenchDir() / (std::string("random_") + CodecName(codec) + ".afv");
  std::filesystem::remove(path);
  std::filesystem::remove(Recorder::FrameLogPath(path));
  RecorderOptions o;
  o.codec = codec;
  Recorder rec(path, 1280, 720, PixelFormat::kBgr24, o);
  const auto& frames = SceneFrames();
  for (int i = 0; i < n; ++i) {
    Frame f;
    f.image = frames[static_cast<size_t>(i) % frames.size()];
    f.sequence = i;
    f.timestamp_ns = i * 16'666'667LL;
    rec.Write(f);
  }
  return path;
}

void BM_RecordingRandomAccess(benchmark::State& state) {
  const auto codec = static_cast<Codec>(state.range(0));
  const auto path = MakeRecording(codec, 120);
  RecordingReader reader(path);
  reader.set_cache_frames(0);  // measure decoding, not the cache
  const auto t_open = std::chrono::steady_clock::now();
  reader.Open();
  const double open_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_open).count();
  std::mt19937 rng(1);
  std::uniform_int_distribution<int64_t> pick(0, reader.FrameCount() - 1);
  const auto t0 = std::chrono::steady_clock::now();
  int64_t n = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(reader.ReadAt(pick(rng)).image.data);
    ++n;
  }
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() /
      static_cast<double>(n);
  state.counters["x_budget_20ms"] = ms / 20.0;  // below 1: within the labelling budget
  state.counters["open_ms_per_1000_frames"] =
      open_ms * 1000.0 / static_cast<double>(reader.FrameCount());
  state.SetLabel(CodecName(codec));
}
BENCHMARK(BM_RecordingRandomAccess)
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

std::filesystem::path MakeMkv() {
  const auto path = BenchDir() / "random_ffv1_opencv.mkv";
  if (std::filesystem::exists(path)) return path;
  cv::VideoWriter w(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 60,
                    cv::Size(1280, 720));
  const auto& frames = SceneFrames();
  for (int i = 0; i < 60; ++i) w.write(frames[static_cast<size_t>(i) % frames.size()]);
  return path;
}

void BM_VideoFileRandomAccess(benchmark::State& state) {
  VideoFileSource src(MakeMkv());
  src.Open();
  std::mt19937 rng(2);
  std::uniform_int_distribution<int64_t> pick(0, src.FrameCount() - 1);
  for (auto _ : state) benchmark::DoNotOptimize(src.ReadAt(pick(rng)).image.data);
  state.SetLabel("FFmpeg index, FFV1 mkv (GOP 12, OpenCV-written)");
}
BENCHMARK(BM_VideoFileRandomAccess)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_OpenCvSeekBaseline(benchmark::State& state) {
  cv::VideoCapture cap(MakeMkv().string(), cv::CAP_FFMPEG);
  std::mt19937 rng(2);
  std::uniform_int_distribution<int> pick(0, 59);
  cv::Mat img;
  for (auto _ : state) {
    cap.set(cv::CAP_PROP_POS_FRAMES, pick(rng));
    cap.read(img);
    benchmark::DoNotOptimize(img.data);
  }
  state.SetLabel("OpenCV CAP_PROP_POS_FRAMES, same file");
}
BENCHMARK(BM_OpenCvSeekBaseline)->Unit(benchmark::kMillisecond)->Iterations(10)->UseRealTime();

void BM_MemcpyFrameBaseline(benchmark::State& state) {
  std::vector<uint8_t> a(1280 * 720 * 3, 3), b(a.size());
  for (auto _ : state) {
    std::memcpy(b.data(), a.data(), a.size());
    benchmark::DoNotOptimize(b.data());
  }
}
BENCHMARK(BM_MemcpyFrameBaseline)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace artiface::capture

BENCHMARK_MAIN();
