#include "pipeline/process.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <thread>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "calib/calib_io.h"
#include "calib/calibrate_job.h"
#include "formats/model_io.h"
#include "formats/recipe_io.h"
#include "model/linear_model.h"
#include "pipeline/assemble.h"
#include "pipeline/station.h"
#include "pipeline/track_take_adapter.h"
#include "report/tables.h"
#include "session/store.h"
#include "util/atomic_file.h"
#include "util/error.h"
#include "util/file_hash.h"

namespace artiface::pipeline {
namespace {

namespace fs = std::filesystem;
using session::SessionStore;
using session::SqliteError;
using session::Transaction;

// A database error as the researcher should read it.
[[noreturn]] void ThrowStoreError(const std::string& db_path, const SqliteError& e) {
  if (e.disk_full() || (e.code() & 0xff) == 10 /* SQLITE_IOERR */)
    throw InputError(
        db_path +
        ": cannot write to the session database, the disk is full or the file may not grow (" +
        e.what() +
        "). Everything committed before stays and the file is readable; free some space and "
        "run the same command again to resume.");
  if (e.corrupt())
    throw InputError(db_path + ": the session database is corrupt (" + e.what() +
                     "); it was not modified");
  throw InputError(e.what());
}

// Opens the database read-only first to check it, so that a damaged file is never written.
void CheckDatabase(const std::string& db_path) {
  if (!fs::exists(db_path))
    throw InputError(db_path +
                     ": no such session database (create it with `artiface session new`)");
  try {
    session::Database db(db_path, false);
    session::Statement& s = db.Prepare("PRAGMA quick_check");
    std::string first;
    if (s.Step()) first = s.Text(0);
    s.Reset();
    if (first != "ok")
      throw InputError(db_path + ": the session database is corrupt (quick_check: " + first +
                       "); it was not modified");
  } catch (const SqliteError& e) {
    throw InputError(db_path + ": not a readable session database, or corrupt (" + e.what() +
                     "); it was not modified");
  }
}

std::string ItemCode(SessionStore& s, std::int64_t item_id) {
  for (const auto& it : s.Corpus())
    if (it.id == item_id) return it.code;
  return "?";
}

std::string TakeName(SessionStore& s, const session::Take& t) {
  return "take " + std::to_string(t.id) + " (" + ItemCode(s, t.item_id) + ", attempt " +
         std::to_string(t.attempt) + ")";
}

// Step 1: every input is there and unchanged, before any work.
void CheckInputs(SessionStore& s, const std::string& db_path) {
  for (const char* kind : {"rig", "bead_layout"})
    if (!s.StationFile(kind))
      throw InputError(db_path + ": the session has no station file '" + kind +
                       "' (add it with `artiface session set-station`)");
  // The incisor predictor, if the station has one, bound to the bead layout it will be used
  // with, before any work.
  if (const auto predictor = s.StationFile("incisor_predictor"))
    CheckIncisorPredictor(*predictor, db_path + ": station file 'incisor_predictor'",
                          *s.StationFile("bead_layout"), db_path + ": station file 'bead_layout'");
  if (!s.StepDone("calibrate") && !s.StationFile("calibration_sequence") && !s.CurrentCalibration())
    throw InputError(db_path +
                     ": the session has neither a calibration nor a calibration sequence "
                     "(add one with `artiface session add-calibration`)");
  const auto takes = s.Takes();
  if (takes.empty())
    throw InputError(db_path +
                     ": the session has no take (add them with `artiface session add-take`)");
  for (const session::Take& t : takes) {
    const std::string name = TakeName(s, t);
    if (!fs::exists(t.video_path))
      throw InputError(name + ": its video " + t.video_path + " is missing");
    const std::string h = FileContentHash(t.video_path);
    if (h != t.content_hash)
      throw InputError(name + ": its video " + t.video_path +
                       " changed since it was added (content hash " + t.content_hash + ", now " +
                       h + "); nothing was processed");
  }
  // A take without its own labelling is tracked from another take's references' clicks
  // (LabellingFor); with no labelled take at all there is nothing to start from.
  bool any_labelled = false;
  for (const session::Take& t : takes) any_labelled = any_labelled || !s.TakeLabels(t.id).empty();
  if (!any_labelled)
    for (const session::Take& t : takes)
      if (t.status != "tracked")
        throw InputError(TakeName(s, t) +
                         ": no initial labelling, and no take of the session has one (clicks on "
                         "the first frame's markers, the three references in both views "
                         "suffice: `session set-labels`, `session add-take --labels` or the "
                         "Studio's Label page)");
}

// The initial labelling a take is tracked from: its own, else the references' clicks of the
// nearest labelled take in the session's order (the earlier one of two as near). The speaker sits
// where they sat: the references are then found within the re-acquisition radius, and the
// tracker finds the other markers from them (a take whose head moved more is reported by
// TrackTakes: few frames with a head frame). `from` gets that take's name, empty for its own.
std::vector<session::MarkerLabel> LabellingFor(SessionStore& s,
                                               const std::vector<session::Take>& takes,
                                               const session::Take& take, std::string& from) {
  from.clear();
  std::vector<session::MarkerLabel> own = s.TakeLabels(take.id);
  if (!own.empty()) return own;
  size_t at = 0;
  while (at < takes.size() && takes[at].id != take.id) ++at;
  auto references_of = [&](size_t k) {
    std::vector<session::MarkerLabel> refs;
    for (const session::MarkerLabel& l : s.TakeLabels(takes[k].id))
      if (l.marker.rfind("ref", 0) == 0) refs.push_back(l);
    return refs;
  };
  for (size_t d = 1; d <= takes.size(); ++d) {
    for (const size_t k : {at - d, at + d}) {  // before, then after (at - d wraps when d > at)
      if (k >= takes.size()) continue;
      std::vector<session::MarkerLabel> refs = references_of(k);
      if (refs.empty()) continue;
      from = TakeName(s, takes[k]);
      return refs;
    }
  }
  return {};
}

// Step 2: the calibration, from the session's calibration sequence.
std::string Calibrate(SessionStore& s, const std::string& db_path, const JobContext& job) {
  const auto seq = s.StationFile("calibration_sequence");
  if (!seq) {
    Transaction t(s.db());
    s.MarkStepDone("calibrate", R"({"source": "given"})");
    t.Commit();
    return "calibrate: the session's calibration was given, no sequence to run";
  }
  nlohmann::json j;
  calib::CalibrateJob cj;
  try {
    j = nlohmann::json::parse(*seq);
    cj.rig = j.at("rig").get<std::string>();
    cj.object = j.at("object").get<std::string>();
    if (j.contains("images")) cj.images = j["images"].get<std::string>();
    if (j.contains("video")) cj.video = j["video"].get<std::string>();
    if (j.contains("seeds")) cj.seeds = j["seeds"].get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(db_path + ": station file 'calibration_sequence' is damaged (" + e.what() +
                     ")");
  }
  job.Report("calibrate", 0, 1, "detecting the calibration object");
  std::error_code ec;
  const fs::path tmp =
      fs::temp_directory_path() /
      ("artiface-calib-" + std::to_string(::getpid()) + "-" +
       std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
  fs::create_directories(tmp, ec);
  if (ec) throw InputError(tmp.string() + ": cannot create a scratch folder: " + ec.message());
  cj.out = tmp / "calibration.json";
  cj.report = tmp / "report";
  std::ostringstream log;
  calib::CalibrateJobResult r;
  try {
    r = calib::RunCalibrateJob(cj, log);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  const std::string content = ReadFile(cj.out);
  const calib::ModelFit& used = r.calibration.Used();
  nlohmann::json summary;
  summary["used"] = r.calibration.used;
  summary["choice_reason"] = r.calibration.choice_reason;
  summary["sigma_px"] = used.sigma_px;
  summary["rms_px"] = {{"front", used.rms_px[0]}, {"profile", used.rms_px[1]}};
  summary["points"] = {{"front", used.num_points[0]}, {"profile", used.num_points[1]}};
  summary["frames_read"] = r.frames_read;
  summary["frames_used"] = used.frame_indices.size();
  summary["mirror_to_axis_deg"] = r.calibration.mirror_to_axis_deg;
  summary["warnings"] = r.calibration.warnings;
  if (r.baseline.ran)
    summary["opencv_baseline_rms_px"] = {{"front", r.baseline.rms_px[0]},
                                         {"profile", r.baseline.rms_px[1]}};
  // The residuals themselves, for the report's plots: (view, dx, dy) of each inlier.
  nlohmann::json res = nlohmann::json::array();
  for (const calib::ObservationResidual& o : used.residuals)
    if (!o.outlier)
      res.push_back({o.view == calib::View::kFront ? 0 : 1, o.residual_px.x(), o.residual_px.y()});
  summary["residuals"] = res;
  if (fs::exists(cj.report / "report.md")) summary["report_md"] = ReadFile(cj.report / "report.md");
  fs::remove_all(tmp, ec);
  Transaction t(s.db());
  s.AddCalibration(content, summary.dump());
  s.MarkStepDone("calibrate",
                 nlohmann::json{{"source", "sequence"}, {"sigma_px", used.sigma_px}}.dump());
  t.Commit();
  job.Report("calibrate", 1, 1);
  char b[200];
  std::snprintf(
      b, sizeof b,
      "calibrate: %s model, residual sigma %.3f px, RMS front %.3f px, profile %.3f px, %zu frames",
      r.calibration.used.c_str(), used.sigma_px, used.rms_px[0], used.rms_px[1],
      used.frame_indices.size());
  return b;
}

// Step 3: every take not yet tracked, on `jobs` threads; this thread is the only writer.
void TrackTakes(SessionStore& s, const ProcessOptions& opt, const JobContext& job,
                ProcessReport& rep) {
  std::vector<session::Take> todo;
  for (const session::Take& t : s.Takes())
    if (t.status != "tracked") todo.push_back(t);
  if (todo.empty()) {
    rep.skipped.push_back("track: every take is tracked already");
    return;
  }
  {
    Transaction t(s.db());
    PutResultLayout(s, TrackedResultLayout());
    // Later steps depend on the tracked results: they run again.
    s.ClearSteps("propose-frames");
    s.ClearSteps("models");
    t.Commit();
  }
  std::vector<TakeTrackingInput> inputs;
  const std::string cal = *s.CurrentCalibration(), rig = *s.StationFile("rig"),
                    beads = *s.StationFile("bead_layout"),
                    predictor = s.StationFile("incisor_predictor").value_or("");
  int total_frames = 0;
  const std::vector<session::Take> all_takes = s.Takes();
  std::vector<std::string> labelled_from(todo.size());  // another take's name, if borrowed
  auto input_of = [&](const session::Take& t, std::string& from) {
    return TakeTrackingInput{
        t.video_path,   cal, rig,      beads, LabellingFor(s, all_takes, t, from),
        TakeName(s, t), {},  predictor};
  };
  for (size_t k = 0; k < todo.size(); ++k) {
    inputs.push_back(input_of(todo[k], labelled_from[k]));
    total_frames += todo[k].frame_count;
  }
  // The lamps, once for the session, from its first take (whether or not it is tracked
  // already: a resumed run uses the same lamps); every take's tracker uses them.
  std::string lamps_from;
  if (!opt.track_take) {
    std::string from;
    const TakeTrackingInput in = input_of(all_takes.front(), from);
    const auto lamps = EstimateSessionLamps(in);
    for (TakeTrackingInput& i : inputs) i.lamps = lamps;
    lamps_from = lamps[0] ? "; the lamps from " + in.name : "; no lamp found in " + in.name;
  }
  int jobs =
      opt.jobs > 0 ? opt.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  jobs = std::min(jobs, static_cast<int>(todo.size()));

  struct Batch {
    std::int64_t take_id;
    std::vector<session::FrameResult> results;
    bool last;
  };
  std::mutex mu;
  std::condition_variable cv_items, cv_space;
  std::deque<Batch> queue;
  constexpr size_t kMaxQueued = 64;
  std::exception_ptr error;
  std::atomic<size_t> next{0};
  int running = jobs;
  CancelToken stop;
  const JobContext worker_job({}, &stop);
  std::vector<TakeTrackingSummary> sums(todo.size());

  const auto track = opt.track_take ? opt.track_take : decltype(opt.track_take)(TrackTake);
  auto worker = [&] {
    for (;;) {
      const size_t k = next.fetch_add(1);
      if (k >= todo.size() || stop.cancelled()) break;
      try {
        sums[k] = track(
            inputs[k], opt.batch_frames,
            [&](std::vector<session::FrameResult>&& b, bool last) {
              std::unique_lock<std::mutex> l(mu);
              cv_space.wait(l, [&] { return queue.size() < kMaxQueued || stop.cancelled(); });
              if (stop.cancelled()) throw Cancelled();
              queue.push_back({todo[k].id, std::move(b), last});
              cv_items.notify_one();
            },
            worker_job);
      } catch (const Cancelled&) {
        break;
      } catch (...) {
        std::lock_guard<std::mutex> l(mu);
        if (!error) error = std::current_exception();
        stop.Cancel();
        cv_space.notify_all();
        break;
      }
    }
    std::lock_guard<std::mutex> l(mu);
    --running;
    cv_items.notify_one();
  };
  std::vector<std::thread> threads;
  for (int i = 0; i < jobs; ++i) threads.emplace_back(worker);

  int frames_done = 0, takes_done = 0;
  auto finish = [&] {
    {
      std::lock_guard<std::mutex> l(mu);
      stop.Cancel();
    }
    cv_space.notify_all();
    for (auto& th : threads) th.join();
  };
  try {
    for (;;) {
      Batch b;
      {
        std::unique_lock<std::mutex> l(mu);
        cv_items.wait_for(l, std::chrono::milliseconds(100),
                          [&] { return !queue.empty() || running == 0; });
        if (queue.empty()) {
          if (running == 0) break;
          l.unlock();
          job.CheckCancelled();
          continue;
        }
        b = std::move(queue.front());
        queue.pop_front();
        cv_space.notify_one();
      }
      job.CheckCancelled();
      s.PutResults(b.take_id, b.results, b.last ? "tracked" : "");
      frames_done += static_cast<int>(b.results.size());
      if (b.last) ++takes_done;
      job.Report("track", frames_done, total_frames,
                 std::to_string(takes_done) + " of " + std::to_string(todo.size()) + " takes");
    }
  } catch (...) {
    finish();
    throw;
  }
  finish();
  if (error) std::rethrow_exception(error);
  for (const auto& sm : sums) {
    rep.frames_with_head += sm.head_frames;
    rep.frames_with_jaw += sm.jaw_frames;
    rep.frames_with_predicted_incisor += sm.predicted_incisor_frames;
    rep.frames_with_lips += sm.lip_frames;
    rep.seconds_decoding += sm.seconds_decoding;
    rep.seconds_tracking += sm.seconds_tracking;
    rep.seconds_waiting += sm.seconds_waiting;
  }
  rep.takes_tracked = takes_done;
  rep.frames_tracked = frames_done;
  rep.done.push_back(
      "track: " + std::to_string(takes_done) + " takes, " + std::to_string(frames_done) +
      " frames on " + std::to_string(jobs) + " threads; head frame in " +
      std::to_string(rep.frames_with_head) + ", jaw in " + std::to_string(rep.frames_with_jaw) +
      (predictor.empty() ? std::string()
                         : " (the incisor predicted from the skin in " +
                               std::to_string(rep.frames_with_predicted_incisor) + " more)") +
      ", lips in " + std::to_string(rep.frames_with_lips) + " frames" + lamps_from);
  // The takes tracked from another take's clicks, and those of them that lost the head.
  int borrowed = 0;
  std::string short_of_head;
  for (size_t k = 0; k < todo.size(); ++k) {
    if (labelled_from[k].empty()) continue;
    ++borrowed;
    if (sums[k].head_frames < sums[k].frames)
      short_of_head += std::string(short_of_head.empty() ? "" : ", ") + inputs[k].name + " (from " +
                       labelled_from[k] + ": a head frame in " +
                       std::to_string(sums[k].head_frames) + " of " +
                       std::to_string(sums[k].frames) + " frames)";
  }
  if (borrowed > 0)
    rep.done.push_back(
        "track: " + std::to_string(borrowed) +
        " takes without a labelling of their own were tracked from the references' clicks of "
        "the nearest labelled take" +
        (short_of_head.empty() ? std::string("; each has a head frame in every frame")
                               : "; without a head frame in some frames: " + short_of_head +
                                     " (label their first frame and process them again)"));
}

// Which columns of the table have no value at all.
std::vector<std::string> MissingColumns(const model::Observations& obs) {
  std::vector<std::string> out;
  std::vector<std::string> pts;
  for (int p = 0; p < obs.num_points(); ++p) {
    bool any = false;
    for (Eigen::Index i = 0; i < obs.coords.rows() && !any; ++i)
      for (int a = 0; a < 3; ++a) any = any || std::isfinite(obs.coords(i, 3 * p + a));
    if (!any) pts.push_back(obs.point_names[static_cast<size_t>(p)]);
  }
  if (!pts.empty()) {
    std::string lips, others;
    int nl = 0;
    for (const auto& p : pts) {
      if (p.rfind("lip", 0) == 0) {
        lips = lips.empty() ? p : lips.substr(0, lips.find("..")) + ".." + p;
        ++nl;
      } else {
        others += (others.empty() ? "" : " ") + p;
      }
    }
    if (nl)
      out.push_back("points " + lips + " (" + std::to_string(nl) +
                    " lip points): the lips were measured in no representative frame");
    if (!others.empty())
      out.push_back("points " + others + ": never measured in a representative frame");
  }
  for (int m = 0; m < static_cast<int>(obs.measure_names.size()); ++m) {
    bool any = false;
    for (Eigen::Index i = 0; i < obs.measures.rows(); ++i)
      any = any || std::isfinite(obs.measures(i, m));
    if (!any) {
      const std::string& n = obs.measure_names[static_cast<size_t>(m)];
      out.push_back("measure " + n +
                    (n.rfind("Lip", 0) == 0 || n == "ProTop"
                         ? ": the lips were measured in no representative frame"
                         : ": never measured in a representative frame"));
    }
  }
  return out;
}

// Why a recipe cannot be built from the table: a group or measure it uses has no value at
// all (e.g. the lips, when they were measured in no representative frame); empty if it can.
std::string MissingForRecipe(const model::Recipe& recipe, const model::Observations& obs) {
  auto point_has_value = [&](int p) {
    for (Eigen::Index i = 0; i < obs.coords.rows(); ++i)
      for (int a = 0; a < 3; ++a)
        if (std::isfinite(obs.coords(i, 3 * p + a))) return true;
    return false;
  };
  for (const model::StepSpec& st : recipe.steps) {
    if (st.kind == model::StepSpec::Kind::kMeasure) {
      const int m = obs.MeasureIndex(st.column);
      bool any = false;
      for (Eigen::Index i = 0; m >= 0 && i < obs.measures.rows(); ++i)
        any = any || std::isfinite(obs.measures(i, m));
      if (!any) return st.Describe() + ": the measure " + st.column + " has no value in the table";
    } else if (st.kind == model::StepSpec::Kind::kPca) {
      for (const model::GroupSpec& g : recipe.groups) {
        if (g.name != st.group) continue;
        bool any = false;
        for (int p = 0; p < obs.num_points() && !any; ++p) {
          const std::string& n = obs.point_names[static_cast<size_t>(p)];
          const bool in = g.all || (!g.prefix.empty() && n.rfind(g.prefix, 0) == 0) ||
                          std::find(g.points.begin(), g.points.end(), n) != g.points.end();
          any = in && point_has_value(p);
        }
        if (!any)
          return st.Describe() + ": no point of the group '" + g.name +
                 "' has a value in the table";
      }
    }
  }
  return "";
}

// Step 5: the AV and MS models from the assembled table, stored with their reports.
void BuildModels(SessionStore& s, const JobContext& job, ProcessReport& rep) {
  const AssembledTable t = AssembleTable(s);
  rep.missing = MissingColumns(t.obs);
  nlohmann::json info;
  info["items"] = t.obs.num_observations();
  info["skipped"] = t.skipped;
  info["notes"] = t.notes;
  info["missing"] = rep.missing;
  for (const std::string& n : t.notes) rep.done.push_back("table: " + n);
  struct Built {
    std::string recipe, model, report;
  };
  std::vector<Built> built;
  int k = 0;
  for (const char* name : {"av", "ms"}) {
    job.CheckCancelled();
    job.Report("build-models", k++, 2, name);
    if (t.obs.num_observations() < 3) {
      rep.models.push_back(std::string(name) + ": not built: only " +
                           std::to_string(t.obs.num_observations()) +
                           " items have a representative frame");
      info["models"][name] = rep.models.back();
      continue;
    }
    const model::Recipe recipe = formats::LoadRecipe(name).recipe;
    const std::string lacks = MissingForRecipe(recipe, t.obs);
    if (!lacks.empty()) {
      rep.models.push_back(std::string(name) + ": not built: " + lacks);
      info["models"][name] = rep.models.back();
      continue;
    }
    try {
      model::LinearModel m = model::BuildModel(t.obs, recipe);
      m.unit = "mm";
      built.push_back(
          {name, formats::FormatModel(m), report::ModelReport(m, report::Format::kJson)});
      rep.models.push_back(std::string(name) + ": built from " +
                           std::to_string(t.obs.num_observations()) + " items");
    } catch (const InputError& e) {
      rep.models.push_back(std::string(name) + ": not built: " + e.what());
    }
    info["models"][name] = rep.models.back();
  }
  Transaction tr(s.db());
  for (const Built& b : built) s.AddModel(b.recipe, b.model, b.report);
  s.MarkStepDone("models", info.dump());
  tr.Commit();
  job.Report("build-models", 2, 2);
  rep.done.push_back("models: " + std::to_string(built.size()) + " of 2 built");
}

}  // namespace

ProcessReport ProcessSession(const std::string& db_path, const ProcessOptions& opt,
                             const JobContext& job) {
  CheckDatabase(db_path);
  ProcessReport rep;
  try {
    SessionStore s(db_path);
    if (opt.max_page_count > 0)
      s.db().Exec("PRAGMA max_page_count = " + std::to_string(opt.max_page_count));
    job.Report("check", 0, 1, "videos and station files");
    CheckInputs(s, db_path);
    job.CheckCancelled();
    if (s.StepDone("calibrate")) {
      rep.skipped.push_back("calibrate: done already");
    } else {
      rep.done.push_back(Calibrate(s, db_path, job));
    }
    job.CheckCancelled();
    TrackTakes(s, opt, job, rep);
    job.CheckCancelled();
    if (s.StepDone("propose-frames")) {
      rep.skipped.push_back("propose-frames: done already");
    } else {
      Transaction t(s.db());
      const auto none = ProposeRepresentativeFrames(s, opt.window, job);
      s.MarkStepDone("propose-frames", nlohmann::json{{"items_without", none}}.dump());
      t.Commit();
      rep.done.push_back("propose-frames: " + std::to_string(s.Corpus().size() - none.size()) +
                         " items have one, " + std::to_string(none.size()) + " have none");
    }
    job.CheckCancelled();
    if (const auto info = s.StepDone("models")) {
      rep.skipped.push_back("models: done already");
      const auto j = nlohmann::json::parse(*info, nullptr, false);
      if (j.is_object()) {
        if (j.contains("missing")) rep.missing = j["missing"].get<std::vector<std::string>>();
        if (j.contains("models"))
          for (const auto& el : j["models"].items())
            rep.models.push_back(el.value().get<std::string>());
      }
    } else {
      BuildModels(s, job, rep);
    }
  } catch (const SqliteError& e) {
    ThrowStoreError(db_path, e);
  }
  return rep;
}

}  // namespace artiface::pipeline
