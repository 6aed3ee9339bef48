// `artiface demo`: the station's main job on data that needs no hardware. By default it
// synthesises a whole session (the calibration sequence and one take per corpus item),
// processes it end to end (calibrate, track, representative frames, table, AV and MS
// models), prints the models' tables and compares what was recovered with the generator's
// truth. `--planted` keeps the earlier path: the models of a planted synthetic table.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli/commands.h"
#include "formats/model_io.h"
#include "formats/recipe_io.h"
#include "formats/table_io.h"
#include "model/group_predictor.h"
#include "model/linear_model.h"
#include "model/planted.h"
#include "model/transform.h"
#include "model/validation.h"
#include "pipeline/assemble.h"
#include "pipeline/export.h"
#include "pipeline/process.h"
#include "pipeline/synthetic_session.h"
#include "report/plots.h"
#include "report/tables.h"
#include "session/store.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::cli {
namespace {

namespace fs = std::filesystem;

void PlantedDemo(const std::string& out, unsigned seed) {
  model::PlantedOptions opt;
  opt.seed = seed;
  const model::PlantedTable planted = model::PlantedArticulation(opt);
  const fs::path table = fs::path(out) / "articulation.csv";
  WriteFileAtomically(table, formats::FormatObservations(planted.obs));
  const model::Observations obs = formats::ReadObservations(table);
  std::printf(
      "Planted corpus: %d observations (34 items), %d points in 3D, measures JawHei JawAdv ProTop "
      "LipHei LipTop\n"
      "Table: %s\n\n",
      obs.num_observations(), obs.num_points(), table.c_str());
  model::LinearModel models[2];
  int k = 0;
  for (const char* name : {"av", "ms"}) {
    model::LinearModel m = model::BuildModel(obs, formats::LoadRecipe(name).recipe);
    m.unit = "mm";
    formats::SaveModel(m, fs::path(out) / (std::string(name) + ".json"));
    report::WriteModelPlots(m, fs::path(out) / (std::string(name) + "-plots"), true, true);
    std::printf("== %s model ==\n%s\n", name,
                report::ModelReport(m, report::Format::kTable).c_str());
    models[k++] = std::move(m);
  }
  const model::ParameterTransform t = model::FitTransform(models[1], models[0], obs);
  std::printf("== MS to AV ==\n%s\n",
              report::TransformReport(t, "mm", report::Format::kTable).c_str());
  const model::CrossValidation cv =
      model::LeaveOneOut(obs, formats::LoadRecipe("av").recipe, model::HeldOutMode::kMeasure);
  std::printf("== AV, leave-one-out ==\n%s\n",
              report::CrossValidationReport(models[0], cv, report::Format::kTable).c_str());
  std::printf("Models, plots and the table are in %s\n", out.c_str());
}

void VideoDemo(const std::string& out, unsigned seed, int frames_per_item, int calibration_frames,
               int jobs) {
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path dir = fs::path(out) / "session";
  const fs::path mark = dir / ".artiface-demo";
  if (fs::exists(dir)) {
    if (!fs::exists(mark))
      throw InputError(dir.string() +
                       ": exists and was not written by the demo; choose another --out");
    fs::remove_all(dir);  // a demo folder of an earlier run: written again
  }
  fs::create_directories(dir);
  WriteFileAtomically(mark, "written by artiface demo\n");
  pipeline::SyntheticStudyOptions so;
  so.dir = dir;
  so.frames_per_item = frames_per_item;
  so.calibration_frames = calibration_frames;
  so.seed = seed;
  so.progress = [](const std::string& what, int done, int total) {
    if (done % 6 == 0 || done == total)
      std::fprintf(stderr, "[synthesise] %d/%d %s\n", done, total, what.c_str());
  };
  const pipeline::SyntheticStudy study = pipeline::WriteSyntheticStudy(so);
  const auto t1 = std::chrono::steady_clock::now();
  std::printf(
      "Synthetic session: %zu items, %d frames each (1280x720, HuffYUV), calibration sequence of "
      "%d frames\n"
      "Session database: %s\n",
      study.items.size(), frames_per_item, calibration_frames, study.db.c_str());

  pipeline::ProcessOptions po;
  po.jobs = jobs;
  std::string last;
  int last_done = -1;
  const pipeline::JobContext job([&](const pipeline::Progress& p) {
    if (p.stage == last && p.done != p.total && p.done - last_done < std::max(1, p.total / 10))
      return;
    last = p.stage;
    last_done = p.done;
    std::fprintf(stderr, "[%s] %d/%d %s\n", p.stage.c_str(), p.done, p.total, p.message.c_str());
  });
  const pipeline::ProcessReport rep = pipeline::ProcessSession(study.db.string(), po, job);
  const auto t2 = std::chrono::steady_clock::now();
  std::printf("\n== Processing ==\n");
  for (const auto& d : rep.done) std::printf("%s\n", d.c_str());
  std::printf("decoding %.1f s, tracking %.1f s (summed over threads)\n", rep.seconds_decoding,
              rep.seconds_tracking);

  session::SessionStore s(study.db.string());
  std::printf("\n== Recovered versus true (representative frames, head frame, mm) ==\n");
  const pipeline::TruthComparison cmp = pipeline::CompareWithTruth(s, study);
  std::printf("%d items with a representative frame\n", cmp.items);
  std::printf("%-8s %9s %8s %9s %9s %10s  %s\n", "what", "compared", "missing", "RMS", "max",
              "tolerance", "verdict");
  int failed = 0, missing_rows = 0;
  for (const auto& r : cmp.rows) {
    std::string verdict;
    if (r.compared == 0) {
      verdict = "MISSING: not recovered from video";
      ++missing_rows;
    } else if (r.rms <= pipeline::ComparisonTolerance(r.name)) {
      verdict = r.missing ? "within tolerance where present" : "within tolerance";
    } else {
      verdict = "OUT OF TOLERANCE";
      ++failed;
    }
    std::printf("%-8s %9d %8d %9.3f %9.3f %10.2f  %s\n", r.name.c_str(), r.compared, r.missing,
                r.rms, r.max, pipeline::ComparisonTolerance(r.name), verdict.c_str());
  }
  for (const auto& r : cmp.lip_breakdown)
    std::printf("  of which %-19s %6d values, RMS %.3f, max %.3f mm\n", r.name.c_str(), r.compared,
                r.rms, r.max);
  for (const auto& m : rep.missing) std::printf("missing: %s\n", m.c_str());
  const pipeline::IdentityCheck id = pipeline::CheckIdentities(s, study);
  std::printf(
      "identity over every frame: %d marker points in %d frames of %d takes, %d more than 3 mm "
      "from their truth (a wrong bead); largest error %.3f mm (%s)\n",
      id.points, id.frames, id.takes, id.wrong, id.worst_mm, id.worst_where.c_str());

  // The incisor without the splint: the skin -> incisor predictor (what `artiface track
  // --incisor-predictor` applies) fitted on the recovered table, from the skin beads recovered
  // in every item. Its nested leave-one-out RMS (lambda chosen without the held-out item) is
  // the held-out figure; it is against the table's incisor, the splint's measure.
  {
    const model::Observations table = pipeline::AssembleTable(s).obs;
    std::vector<int> skin;
    for (int p = 0; p < table.num_points(); ++p) {
      if (!table.point_names[static_cast<size_t>(p)].starts_with("skin")) continue;
      if (table.coords.middleCols(3 * p, 3).allFinite()) skin.push_back(p);
    }
    double splint_rms = -1;
    for (const auto& r : cmp.rows)
      if (r.name == "incisor") splint_rms = r.rms;
    std::printf("\n== Incisor without the splint (skin -> incisor, ridge) ==\n");
    try {
      const model::GroupPredictor gp = model::FitGroupPredictor(
          table, skin, {table.PointIndex("incisor")}, "skin", "incisor");
      std::printf(
          "fitted on the recovered table: %d items, %zu skin beads recovered in every item; "
          "nested leave-one-out RMS %.3f mm per coordinate (%.3f mm in 3D) against the splint's "
          "incisor, predicting the mean %.3f mm; the splint's incisor against the truth: %.3f mm "
          "RMS (3D)\n",
          gp.observations, skin.size(), gp.nested_loo_rms, gp.nested_loo_rms * std::sqrt(3.0),
          gp.baseline_rms, splint_rms);
    } catch (const InputError& e) {
      std::printf("not fitted: %s\n", e.what());
    }
  }

  for (const char* name : {"av", "ms"}) {
    std::printf("\n== %s model from the video ==\n", name);
    const auto text = s.LatestModel(name);
    if (!text) {
      for (const auto& m : rep.models)
        if (m.rfind(name, 0) == 0) std::printf("%s\n", m.c_str());
      continue;
    }
    const model::LinearModel m = formats::ParseModel(*text, study.db.string());
    std::printf("%s\n", report::ModelReport(m, report::Format::kTable).c_str());
  }
  // For reference: the same models of the generator's true table at the same frames, what a
  // complete tracking would give. Never stored in the session.
  const model::Observations truth = pipeline::TruthAtRepresentativeFrames(s, study, true);
  for (const char* name : {"av", "ms"}) {
    std::printf(
        "\n== %s model of the generator's TRUE table (reference, NOT from video): %d items at the "
        "pipeline's representative frames, or the middle of the take where it chose none ==\n",
        name, truth.num_observations());
    try {
      model::LinearModel m = model::BuildModel(truth, formats::LoadRecipe(name).recipe);
      m.unit = "mm";
      std::printf("%s\n", report::ModelReport(m, report::Format::kTable).c_str());
    } catch (const InputError& e) {
      std::printf("not built: %s\n", e.what());
    }
  }
  const fs::path html = fs::path(out) / "session-report.html";
  WriteFileAtomically(html, pipeline::FormatSessionReport(s));
  const auto t3 = std::chrono::steady_clock::now();
  auto sec = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
  std::printf(
      "\nSession report: %s\nTime: synthesis %.1f s, processing %.1f s, comparison and report %.1f "
      "s\n",
      html.c_str(), sec(t0, t1), sec(t1, t2), sec(t2, t3));
  if (cmp.items == 0)
    std::printf(
        "Verdict: NOTHING recovered from video: no item has a representative frame (%s); the AV "
        "and MS "
        "models cannot be built from video yet\n",
        rep.frames_with_head == 0 ? "the tracking gives no head frame in any frame"
                                  : "no usable frames");
  else if (failed || missing_rows)
    std::printf(
        "Verdict: %d comparison(s) out of tolerance, %d not recovered from video (the tracking "
        "does not deliver "
        "them yet)%s\n",
        failed, missing_rows,
        s.LatestModel("av") ? "" : "; the AV and MS models cannot be built from video yet");
  else
    std::printf("Verdict: everything recovered within tolerance\n");
}

}  // namespace

void RegisterDemoCommand(CLI::App& app) {
  auto out = std::make_shared<std::string>("demo-out");
  auto seed = std::make_shared<unsigned>(1);
  auto planted = std::make_shared<bool>(false);
  auto frames = std::make_shared<int>(16);
  auto calib_frames = std::make_shared<int>(10);
  auto jobs = std::make_shared<int>(0);
  CLI::App* c = app.add_subcommand("demo",
                                   "Run the station on embedded synthetic data (no hardware): "
                                   "synthesise a session (calibration sequence and one "
                                   "take per item of the 34-item corpus), process it end to end, "
                                   "print the AV and MS models, compare what was "
                                   "recovered with the generator's truth and fit the incisor's "
                                   "predictor from the skin (held-out RMS). --planted: the models of "
                                   "a planted synthetic table instead");
  c->add_option("--out", *out, "Folder for the session, table, models and report")
      ->capture_default_str();
  c->add_option("--seed", *seed, "Seed of the synthetic data")->capture_default_str();
  c->add_option("--frames-per-item", *frames, "Frames of each take")
      ->capture_default_str()
      ->check(CLI::Range(6, 400));
  c->add_option("--calibration-frames", *calib_frames, "Frames of the calibration sequence")
      ->capture_default_str()
      ->check(CLI::Range(3, 200));
  c->add_option("--jobs", *jobs, "Takes tracked at once (default: the machine's cores)")
      ->check(CLI::Range(0, 256));
  c->add_flag("--planted", *planted,
              "Model a planted synthetic table (known structure) instead of video");
  c->callback([out, seed, planted, frames, calib_frames, jobs] {
    std::error_code ec;
    fs::create_directories(*out, ec);
    if (ec) throw InputError(*out + ": cannot create folder: " + ec.message());
    if (*planted) {
      PlantedDemo(*out, *seed);
    } else {
      VideoDemo(*out, *seed, *frames, *calib_frames, *jobs);
    }
  });
}

}  // namespace artiface::cli
