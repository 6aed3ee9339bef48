// Tracking speed at 1280x720 on one core, both views, all 38 markers: the tracker locked on,
// the tracker from a cold start (a new tracker per frame, labelled by clicks), all of a
// frame's steps (beads, 3D, head and jaw, lips and the frame's record, as TrackTake does)
// locked on and from a cold start, and one bead measure (front-view beads) beside the two
// baselines; with (/1) and without (/0) the shaded-sphere fit, or with each view's lamp known
// (/2); each as a multiple of a frame memcpy measured in the same run. Frames are rendered
// once before timing (decoding is not included).
#include <array>
#include <chrono>
#include <cstring>
#include <map>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "bench/frame_copy.h"
#include "calib/view_camera.h"
#include "synth/articulation.h"
#include "synth/scene.h"
#include "tracking/beads.h"
#include "tracking/lips.h"
#include "tracking/track_take.h"
#include "tracking/tracker.h"

namespace artiface::tracking {
namespace {

using bench::ReportPerFrame;
using bench::TimeForwardAndBack;

struct Fixture {
  synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  synth::SceneRenderer scene{synth::DefaultRig(), synth_layout, synth::SceneOptions{}};
  TrackingLayout layout = TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "default");
  std::vector<cv::Mat> frames;
  std::vector<synth::FrameTruth> truths;
  std::vector<MarkerImages> clicks;
  std::array<calib::ViewCamera, 2> cameras = calib::ViewCamerasOf(scene.rig());
  std::array<cv::Rect, 2> regions;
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
    clicks.resize(layout.markers.size());
    for (const auto& p : truths[0].points) {
      const int i = layout.IndexOf(p.name);
      if (i < 0) continue;
      for (int v = 0; v < 2; ++v)
        if (p.visible[v])
          clicks[static_cast<size_t>(i)].image_px[static_cast<size_t>(v)] = p.image_px[v];
    }
  }
  /// From clicks on every marker visible in frame 0, or on the three references only (the
  /// tracker then finds the others from them).
  Tracker MakeTracker(TrackerOptions options = {}, bool references_only = false) const {
    Tracker t(cameras, regions, layout, synth::DefaultWorldFromHead(), options);
    std::vector<MarkerImages> c = clicks;
    if (references_only)
      for (size_t i = 0; i < c.size(); ++i)
        if (layout.markers[i].kind != MarkerKind::kReference) c[i] = MarkerImages{};
    t.SetInitialImages(c);
    return t;
  }
};

const Fixture& GetFixture() {
  static const Fixture fixture;
  return fixture;
}

// state.range(0): 1 = the shaded-sphere fit where the chroma contrast is low (front view),
// 0 = the chroma fit only, 2 = as 1 and every locked-on bead refined by its shading with each
// view's lamp (TrackerOptions::estimate_light; the lamps are estimated on the first frame,
// before the timing starts).
TrackerOptions OptionsFor(const benchmark::State& state) {
  TrackerOptions options;
  options.shaded_fit = {state.range(0) != 0, false};
  options.estimate_light = state.range(0) == 2;
  return options;
}

void BM_TrackLockedOn(benchmark::State& state) {
  cv::setNumThreads(1);
  const Fixture& fx = GetFixture();
  Tracker tracker = fx.MakeTracker(OptionsFor(state));
  tracker.Track(0, fx.frames[0]);
  TimeForwardAndBack(state, fx.frames.size(), [&](size_t f, size_t k) {
    benchmark::DoNotOptimize(tracker.Track(static_cast<int64_t>(f), fx.frames[k]));
  });
}
BENCHMARK(BM_TrackLockedOn)->Arg(1)->Arg(0)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_TrackColdStart(benchmark::State& state) {
  cv::setNumThreads(1);
  const Fixture& fx = GetFixture();
  int64_t n = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    Tracker tracker = fx.MakeTracker(OptionsFor(state));
    benchmark::DoNotOptimize(tracker.Track(0, fx.frames[0]));
    ++n;
  }
  ReportPerFrame(state,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), n);
}
BENCHMARK(BM_TrackColdStart)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// All of a frame's steps, as TrackTake runs them: the tracker (beads, 3D, head and jaw), the
// lips in the head frame (from the previous frame's lips once locked on) and the frame's
// record.
struct AllSteps {
  explicit AllSteps(Tracker t) : tracker(std::move(t)) {}
  Tracker tracker;
  LipResult lips;
  bool have_lips = false;
  FrameRecord Run(const Fixture& fx, int64_t frame, const cv::Mat& bgr) {
    const TrackedFrame tracked = tracker.Track(frame, bgr);
    FrameRecord record = MakeFrameRecord(tracked);
    if (tracked.geometry.head_valid) {
      LipResult result = MeasureLips(bgr, fx.cameras, fx.regions, tracked.geometry.world_from_head,
                                     LipOptions{}, have_lips ? &lips : nullptr);
      have_lips = result.status == LipStatus::kOk;
      record.lips.emplace().pro_top_mm = result.pro_top;
      if (have_lips) lips = std::move(result);
    } else {
      have_lips = false;
    }
    return record;
  }
};

void BM_AllStepsLockedOn(benchmark::State& state) {
  cv::setNumThreads(1);
  const Fixture& fx = GetFixture();
  AllSteps steps(fx.MakeTracker(OptionsFor(state)));
  steps.Run(fx, 0, fx.frames[0]);
  TimeForwardAndBack(state, fx.frames.size(), [&](size_t f, size_t k) {
    benchmark::DoNotOptimize(steps.Run(fx, static_cast<int64_t>(f), fx.frames[k]));
  });
}
BENCHMARK(BM_AllStepsLockedOn)->Arg(1)->Arg(0)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_AllStepsColdStart(benchmark::State& state) {
  cv::setNumThreads(1);
  const Fixture& fx = GetFixture();
  int64_t n = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    AllSteps steps(fx.MakeTracker(OptionsFor(state)));
    benchmark::DoNotOptimize(steps.Run(fx, 0, fx.frames[0]));
    ++n;
  }
  ReportPerFrame(state,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), n);
}
BENCHMARK(BM_AllStepsColdStart)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// The cold start from the references' six clicks alone: every other marker is found by
// growing out from them (TrackerOptions::grow_unlabelled), one after another.
void BM_AllStepsColdStartFromTheReferences(benchmark::State& state) {
  cv::setNumThreads(1);
  const Fixture& fx = GetFixture();
  int64_t n = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    AllSteps steps(fx.MakeTracker(OptionsFor(state), /*references_only=*/true));
    benchmark::DoNotOptimize(steps.Run(fx, 0, fx.frames[0]));
    ++n;
  }
  ReportPerFrame(state,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), n);
}
BENCHMARK(BM_AllStepsColdStartFromTheReferences)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

template <typename Measure>
void BeadBench(benchmark::State& state, Measure measure, bool shaded = false) {
  const Fixture& fx = GetFixture();
  const auto& rig = fx.scene.rig();
  std::vector<BeadPrior> priors;
  for (const auto& p : fx.truths[0].points) {
    if (!p.drawn || !p.visible[0]) continue;
    BeadPrior prior;
    prior.predicted_px = p.image_px[0] + Eigen::Vector2d(0.7, -0.5);
    prior.radius_px = 3.0;
    prior.region = cv::Rect(rig.front.x, rig.front.y, rig.front.width, rig.front.height);
    prior.shaded_fit = shaded;
    priors.push_back(prior);
  }
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(measure(fx.frames[0], priors[i % priors.size()]));
    ++i;
  }
  state.counters["beads_per_s"] =
      benchmark::Counter(static_cast<double>(i), benchmark::Counter::kIsRate);
}

void BM_BeadSilhouetteFit(benchmark::State& state) {
  BeadBench(
      state, [](const cv::Mat& m, const BeadPrior& p) { return MeasureBead(m, p).centre_px; },
      state.range(0) != 0);
}
BENCHMARK(BM_BeadSilhouetteFit)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

void BM_BeadThresholdMoments(benchmark::State& state) {
  BeadBench(state,
            [](const cv::Mat& m, const BeadPrior& p) { return ThresholdMomentsCentroid(m, p); });
}
BENCHMARK(BM_BeadThresholdMoments)->Unit(benchmark::kMicrosecond);

void BM_BeadSimpleBlobDetector(benchmark::State& state) {
  BeadBench(state, [](const cv::Mat& m, const BeadPrior& p) { return SimpleBlobCentroid(m, p); });
}
BENCHMARK(BM_BeadSimpleBlobDetector)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace artiface::tracking

BENCHMARK_MAIN();
