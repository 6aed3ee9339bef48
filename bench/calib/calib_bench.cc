// Benchmarks of calib/: calibrating from 50 frames (both models) and triangulating one
// point, each with a baseline measured in the same run (OpenCV's calibrateCamera per view
// on the same observations; cv::undistortPoints + cv::triangulatePoints for one point).
// Counters: baseline_us (the baseline's time per call) and ratio (ours / baseline).
#include <chrono>
#include <random>

#include <benchmark/benchmark.h>
#include <opencv2/calib3d.hpp>

#include "calib/calibrate.h"
#include "calib/report.h"
#include "calib/triangulate.h"
#include "synth/calibration/calibration_scene.h"

namespace artiface::calib {
namespace {

struct Data {
  synth::CalibrationScene scene;
  std::vector<FrameObservations> frames;
};

/// The 50-frame dots sequence's exact projections with 0.02 px of Gaussian noise (the
/// detection noise measured on rendered frames), without rendering.
const Data& Sequence50() {
  static const Data d = [] {
    Data out;
    synth::CalibrationSceneOptions o;
    o.kind = DetectionKind::kDots;
    o.num_frames = 50;
    out.scene = synth::MakeCalibrationScene(o);
    std::mt19937 rng(3);
    std::normal_distribution<double> g(0, 0.02);
    out.frames = out.scene.truth;
    for (auto& f : out.frames) {
      for (auto& v : f.views) {
        for (auto& p : v) p.pixel_px += Eigen::Vector2d(g(rng), g(rng));
      }
    }
    return out;
  }();
  return d;
}

template <typename F>
double MicrosecondsPerCall(F&& f, int repeats) {
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < repeats; ++i) f();
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() /
         repeats;
}

void BM_Calibrate50Frames(benchmark::State& state) {
  const Data& d = Sequence50();
  CalibrationResult r;
  for (auto _ : state) {
    r = Calibrate(d.scene.object, Intrinsics{}, d.frames);
    benchmark::DoNotOptimize(r.mirror.sigma_px);
  }
  const double baseline_us = MicrosecondsPerCall(
      [&] {
        benchmark::DoNotOptimize(RunOpenCvBaseline(d.scene.object, d.frames, r, Intrinsics{}));
      },
      2);
  int points = 0;
  for (const auto& f : d.frames) points += static_cast<int>(f.views[0].size() + f.views[1].size());
  state.counters["observations"] = points;
  state.counters["baseline_us"] = baseline_us;
  const double ours_us = MicrosecondsPerCall(
      [&] { benchmark::DoNotOptimize(Calibrate(d.scene.object, Intrinsics{}, d.frames)); }, 2);
  state.counters["ours_us"] = ours_us;
  state.counters["ratio"] = ours_us / baseline_us;
  state.SetLabel("both models (mirror + two-dlt) vs cv::calibrateCamera on each view");
}
BENCHMARK(BM_Calibrate50Frames)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_TriangulatePoint(benchmark::State& state) {
  const MirrorRig rig = synth::DefaultCalibrationRig();
  const auto cams = ViewCamerasOf(rig);
  const Eigen::Vector3d p(-70, 10, 600);
  const Eigen::Vector2d f = *Project(rig, View::kFront, p), s = *Project(rig, View::kProfile, p);
  for (auto _ : state) {
    benchmark::DoNotOptimize(TriangulatePoint(cams, f, s, 0.02));
  }
  // Baseline: what OpenCV needs for the same job (undistort both points, linear DLT).
  cv::Mat k0 = (cv::Mat_<double>(3, 3) << rig.camera.fx_px, 0, rig.camera.cx_px, 0,
                rig.camera.fy_px, rig.camera.cy_px, 0, 0, 1);
  cv::Mat dist = (cv::Mat_<double>(5, 1) << rig.camera.k1, rig.camera.k2, rig.camera.p1,
                  rig.camera.p2, rig.camera.k3);
  cv::Mat p0(3, 4, CV_64F), p1(3, 4, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      p0.at<double>(r, c) = cams[0].cam_from_world(r, c);
      p1.at<double>(r, c) = cams[1].cam_from_world(r, c);
    }
  }
  std::vector<cv::Point2d> fa{{f.x(), f.y()}}, sa{{s.x(), s.y()}}, fu, su;
  cv::Mat x4;
  const double baseline_us = MicrosecondsPerCall(
      [&] {
        cv::undistortPoints(fa, fu, k0, dist);
        cv::undistortPoints(sa, su, k0, dist);
        cv::triangulatePoints(p0, p1, fu, su, x4);
        benchmark::DoNotOptimize(x4.data);
      },
      20000);
  const double ours_us = MicrosecondsPerCall(
      [&] { benchmark::DoNotOptimize(TriangulatePoint(cams, f, s, 0.02)); }, 20000);
  state.counters["baseline_us"] = baseline_us;
  state.counters["ours_us"] = ours_us;
  state.counters["ratio"] = ours_us / baseline_us;
  state.SetLabel(
      "ours: linear + Gauss-Newton + covariance; baseline: cv::undistortPoints x2 + "
      "cv::triangulatePoints (linear only)");
}
BENCHMARK(BM_TriangulatePoint)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace artiface::calib

BENCHMARK_MAIN();
