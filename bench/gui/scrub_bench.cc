// Scrubbing in the Label page: a random jump to any frame of a 1280x720 take, through the
// page (decode, convert, draw, database look-ups) beside the recording reader alone and a
// frame copy (the memory floor).
#include <QApplication>

#include <benchmark/benchmark.h>

#include <cstring>
#include <filesystem>
#include <random>

#include <unistd.h>

#include "capture/recording.h"
#include "gui/label_page.h"
#include "session/store.h"
#include "synth/session_writer.h"
#include "util/file_hash.h"

namespace {

namespace fs = std::filesystem;
using namespace artiface;

struct Fixture {
  fs::path video;
  std::string db;
  int frames = 0;
};

const Fixture& Data() {
  static Fixture fx = [] {
    Fixture f;
    const fs::path dir = fs::temp_directory_path() / ("artiface-scrub-bench-" + std::to_string(::getpid()));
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
    s.AddTake({0, s.FindItem("a")->id, 1, f.video.string(), FileContentHash(f.video), f.frames, "", ""}, {});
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
  std::mt19937 rng(1);
  for (auto _ : state) {
    capture::Frame f = reader.ReadAt(static_cast<int64_t>(rng() % static_cast<unsigned>(Data().frames)));
    benchmark::DoNotOptimize(f.image.data);
  }
}

void BM_LabelPageScrub(benchmark::State& state) {
  gui::LabelPage page;
  page.resize(1280, 800);
  page.OpenSession(QString::fromStdString(Data().db));
  std::mt19937 rng(2);
  for (auto _ : state) {
    page.GoToFrame(static_cast<int>(rng() % static_cast<unsigned>(Data().frames)));
    page.repaint();  // draw the frame, as the screen would
  }
}

BENCHMARK(BM_CopyFrame)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReaderRandomAccess)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LabelPageScrub)->Unit(benchmark::kMillisecond);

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
