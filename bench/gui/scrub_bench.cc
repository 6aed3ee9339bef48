// Scrubbing in the Label page: a random jump to any frame of a 1280x720 take, through the
// page (decode, convert, database look-ups, the points of the frame projected and drawn)
// beside the recording reader alone and a frame copy (the memory floor). And the Record
// page's preview: a frame of a source converted and drawn in the preview (the synthetic
// camera's rendering and a recording's decoding measured apart, since they are the
// source's cost, not the preview's).
#include <cstring>
#include <filesystem>
#include <map>
#include <random>
#include <unistd.h>

#include <Eigen/Geometry>
#include <QApplication>
#include <QElapsedTimer>
#include <benchmark/benchmark.h>

#include "calib/rig_io.h"
#include "capture/recording.h"
#include "gui/frame_overlay.h"
#include "gui/image_convert.h"
#include "gui/label_page.h"
#include "gui/record_page.h"
#include "gui/sources.h"
#include "pipeline/assemble.h"
#include "session/store.h"
#include "synth/ground_truth.h"
#include "synth/session_writer.h"
#include "util/atomic_file.h"
#include "util/file_hash.h"

namespace {

namespace fs = std::filesystem;
using namespace artiface;

struct Fixture {
  fs::path video;
  std::string db;       // rig and tracked results
  std::string db_live;  // rig and bead layout: the Record page tracks the preview live
  int frames = 0;
};

const Fixture& Data() {
  static Fixture fx = [] {
    Fixture f;
    const fs::path dir =
        fs::temp_directory_path() / ("artiface-scrub-bench-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    synth::SessionSpec spec;
    spec.out_dir = dir;
    spec.items = {"a", "i"};
    spec.frames_per_item = 60;
    const synth::SessionSummary sum = synth::WriteSyntheticSession(spec);
    f.video = sum.video;
    f.frames = static_cast<int>(sum.frames);
    f.db = (dir / "s.db").string();
    session::SessionStore s(f.db);
    s.EnsureReferenceCorpus();
    s.PutStationFile(
        "rig", calib::RigToJson({synth::RigFromJson(ReadFile(dir / "rig.json"), "rig.json"), true,
                                 "synthetic"}));
    const auto take = s.AddTake(
        {0, s.FindItem("a")->id, 1, f.video.string(), FileContentHash(f.video), f.frames, "", ""},
        {});
    // Every frame tracked (the truth as results), so that each step draws its points.
    std::vector<std::string> names;
    std::map<int64_t, std::vector<synth::TruthPointRow>> by_frame;
    for (auto& r : synth::ReadTruthPoints(dir / "truth_points.csv")) {
      if (r.frame == 0) names.push_back(r.name);
      by_frame[r.frame].push_back(r);
    }
    pipeline::PutResultLayout(s, {names, {}});
    std::vector<session::FrameResult> results;
    for (auto& [frame, rows] : by_frame) {
      session::FrameResult fr;
      fr.frame_index = static_cast<int>(frame);
      Eigen::Matrix3Xd head(3, static_cast<Eigen::Index>(rows.size())),
          world(3, static_cast<Eigen::Index>(rows.size()));
      for (size_t k = 0; k < rows.size(); ++k) {
        head.col(static_cast<Eigen::Index>(k)) = rows[k].head_mm;
        world.col(static_cast<Eigen::Index>(k)) = rows[k].world_mm;
        for (int c = 0; c < 3; ++c) fr.points.push_back(rows[k].head_mm(c));
      }
      const Eigen::Matrix4d m = Eigen::umeyama(head, world, false);
      calib::Rigid3 pose;
      pose.rotation = m.topLeftCorner<3, 3>();
      pose.translation = m.topRightCorner<3, 1>();
      fr.quality_json = gui::QualityWithPose(pose);
      results.push_back(fr);
    }
    s.PutResults(take, results);
    f.db_live = (dir / "live.db").string();
    session::SessionStore live(f.db_live);
    live.PutStationFile("rig", *s.StationFile("rig"));
    live.PutStationFile("bead_layout", ReadFile(dir / "beads.json"));
    return f;
  }();
  return fx;
}

void BM_CopyFrame(benchmark::State& state) {
  std::vector<unsigned char> a(1280 * 720 * 3, 7), b(a.size());
  for (auto _ : state) {
    std::memcpy(b.data(), a.data(), a.size());
    benchmark::DoNotOptimize(b.data());
  }
}

void BM_ReaderRandomAccess(benchmark::State& state) {
  capture::RecordingReader reader(Data().video);
  reader.Open();
  reader.set_cache_frames(0);
  std::mt19937 rng(1);
  for (auto _ : state) {
    capture::Frame f =
        reader.ReadAt(static_cast<int64_t>(rng() % static_cast<unsigned>(Data().frames)));
    benchmark::DoNotOptimize(f.image.data);
  }
}

// One scrub step as the user sees it: go to a random frame and paint the page.
void BM_LabelPageScrub(benchmark::State& state) {
  gui::LabelPage page;
  page.resize(1280, 800);
  page.show();  // a hidden widget does not paint
  page.OpenSession(QString::fromStdString(Data().db));
  std::mt19937 rng(2);
  size_t drawn = 0;
  for (auto _ : state) {
    page.GoToFrame(static_cast<int>(rng() % static_cast<unsigned>(Data().frames)));
    page.repaint();  // draw the frame and its points, as the screen would
    drawn += page.view()->points().size();
  }
  state.counters["points_per_step"] =
      static_cast<double>(drawn) / static_cast<double>(state.iterations());
}

// One preview frame of the Record page: convert and draw a 1280x720 frame (the source's own
// cost excluded: measured below).
void BM_PreviewDraw(benchmark::State& state) {
  capture::RecordingReader reader(Data().video);
  reader.Open();
  const cv::Mat frame = reader.ReadAt(3).image;
  gui::FrameView view;
  view.resize(960, 540);
  view.show();
  view.SetRegions({{0, 0, 640, 720}, {640, 0, 640, 720}});
  for (auto _ : state) {
    view.SetFrame(gui::ToQImage(frame));
    view.repaint();
  }
}

// The sources behind the preview: the synthetic camera's rendering and a recording's
// sequential decoding, frames per second a preview of them can reach at most.
void BM_SourceSynthetic(benchmark::State& state) {
  gui::SourceOptions o;
  o.real_time = false;
  auto src = gui::OpenSource("synthetic", o);
  src->Start();
  capture::Frame f;
  for (auto _ : state) src->Read(f);
}

void BM_SourceRecording(benchmark::State& state) {
  auto src = gui::OpenSource("file:" + Data().video.string());
  src->Start();
  capture::Frame f;
  for (auto _ : state)
    if (!src->Read(f)) {
      state.PauseTiming();
      src = gui::OpenSource("file:" + Data().video.string());
      src->Start();
      state.ResumeTiming();
    }
}

// The Record page's whole preview loop on a recording played as fast as it decodes: capture
// thread (decode), hand-over, conversion and drawing; with arg 1 the live bead and lip overlay
// on its own thread. Counters: frames captured, drawn and overlaid per second of wall time.
void BM_RecordPagePreview(benchmark::State& state) {
  for (auto _ : state) {
    gui::RecordPage page;
    page.resize(1280, 800);
    page.show();
    page.OpenSession(QString::fromStdString(state.range(0) ? Data().db_live : Data().db));
    if (state.range(0) && !page.live_overlay())
      state.SkipWithError(page.overlay_state().toStdString().c_str());
    QElapsedTimer t;
    t.start();
    page.StartSource(QString::fromStdString("file:" + Data().video.string()));
    while (page.previewing()) QApplication::processEvents(QEventLoop::AllEvents, 5);
    QApplication::processEvents();
    const double s = static_cast<double>(t.nsecsElapsed()) / 1e9;
    state.counters["captured_fps"] = static_cast<double>(page.frames_captured()) / s;
    state.counters["shown_fps"] = static_cast<double>(page.preview_frames()) / s;
    state.counters["overlay_fps"] = static_cast<double>(page.overlay_frames()) / s;
    state.counters["lip_overlay_fps"] = static_cast<double>(page.overlay_lip_frames()) / s;
  }
}

BENCHMARK(BM_CopyFrame)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReaderRandomAccess)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LabelPageScrub)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PreviewDraw)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SourceSynthetic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SourceRecording)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RecordPagePreview)->Arg(0)->Arg(1)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  qputenv("QT_QPA_PLATFORM", "offscreen");
  QApplication app(argc, argv);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  fs::remove_all(Data().video.parent_path());
  return 0;
}
