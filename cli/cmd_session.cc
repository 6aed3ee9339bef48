// `artiface session ...`: create a session database, store its station files, calibration
// sequence and takes, see where it stands, process it end to end (pipeline/process.h) and
// export its table, markers (CSV, TRC) and report (HTML).
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "capture/recording.h"
#include "cli/commands.h"
#include "formats/csv.h"
#include "formats/table_io.h"
#include "pipeline/assemble.h"
#include "pipeline/export.h"
#include "pipeline/labelling.h"
#include "pipeline/process.h"
#include "pipeline/station.h"
#include "session/store.h"
#include "util/atomic_file.h"
#include "util/error.h"
#include "util/file_hash.h"

namespace artiface::cli {
namespace {

namespace fs = std::filesystem;

// Opens an existing session, with a message that names the file.
std::unique_ptr<session::SessionStore> OpenExisting(const std::string& db) {
  if (!fs::exists(db)) throw InputError(db + ": no such session database (create it with `artiface session new`)");
  try {
    return std::make_unique<session::SessionStore>(db);
  } catch (const session::SqliteError& e) {
    throw InputError(e.what());
  }
}

// Reads a labelling CSV: marker,view,x,y (view: front, profile, 0 or 1); `lines`, if given,
// gets each click's line in the file.
std::vector<session::MarkerLabel> ReadLabels(const std::string& path,
                                             std::vector<int>* lines = nullptr) {
  const auto recs = formats::ParseCsv(ReadFile(path), path);
  if (recs.empty() || recs[0].fields.size() < 4 || recs[0].fields[0] != "marker")
    throw InputError(path + ":1: the header must be marker,view,x,y");
  std::vector<session::MarkerLabel> out;
  for (size_t r = 1; r < recs.size(); ++r) {
    const auto& f = recs[r].fields;
    const std::string where = path + ":" + std::to_string(recs[r].line);
    if (f.size() < 4) throw InputError(where + ": expected marker,view,x,y");
    session::MarkerLabel l;
    l.marker = f[0];
    if (f[1] == "front" || f[1] == "0") l.view = 0;
    else if (f[1] == "profile" || f[1] == "1") l.view = 1;
    else throw InputError(where + ": view must be front or profile, got '" + f[1] + "'");
    try {
      size_t used = 0;
      l.x = std::stod(f[2], &used);
      if (used != f[2].size()) throw std::invalid_argument("x");
      l.y = std::stod(f[3], &used);
      if (used != f[3].size()) throw std::invalid_argument("y");
    } catch (const std::logic_error&) {
      throw InputError(where + ": x and y must be numbers");
    }
    out.push_back(l);
    if (lines) lines->push_back(static_cast<int>(recs[r].line));
  }
  return out;
}

void PrintProcessReport(const pipeline::ProcessReport& r) {
  for (const auto& d : r.done) std::printf("%s\n", d.c_str());
  for (const auto& d : r.skipped) std::printf("skipped %s\n", d.c_str());
  for (const auto& m : r.missing) std::printf("missing: %s\n", m.c_str());
  for (const auto& m : r.models) std::printf("model %s\n", m.c_str());
}

}  // namespace

void RegisterSessionCommands(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("session", "Session databases: create, station files, calibration sequence, takes and their labelling, status, process, export");
  cmd->require_subcommand(1);

  {
    auto db = std::make_shared<std::string>();
    auto speaker = std::make_shared<std::string>();
    auto corpus = std::make_shared<std::string>();
    CLI::App* c = cmd->add_subcommand("new", "Create a session database with the 34-item reference corpus (or --corpus)");
    c->add_option("--db", *db, "Session database to create (SQLite)")->required();
    c->add_option("--speaker", *speaker, "The speaker's name or code");
    c->add_option("--corpus", *corpus, "Corpus CSV with columns code, description (default: the 34 reference items)")
        ->check(CLI::ExistingFile);
    c->callback([db, speaker, corpus] {
      if (fs::exists(*db)) throw InputError(*db + ": already exists; a new session needs a new file");
      // Validate the corpus before creating anything.
      std::vector<std::pair<std::string, std::string>> items;
      if (!corpus->empty()) {
        const auto recs = formats::ParseCsv(ReadFile(*corpus), *corpus);
        if (recs.empty() || recs[0].fields.empty() || recs[0].fields[0] != "code")
          throw InputError(*corpus + ":1: the header must start with 'code'");
        for (size_t r = 1; r < recs.size(); ++r) {
          if (recs[r].fields[0].empty()) throw InputError(*corpus + ":" + std::to_string(recs[r].line) + ": empty code");
          items.emplace_back(recs[r].fields[0], recs[r].fields.size() > 1 ? recs[r].fields[1] : "");
        }
        if (items.empty()) throw InputError(*corpus + ": no item");
      }
      session::SessionStore s(*db);
      if (!speaker->empty()) s.SetSpeaker(*speaker, "");
      if (items.empty()) {
        s.EnsureReferenceCorpus();
      } else {
        session::Transaction t(s.db());
        for (const auto& [code, desc] : items) s.AddCorpusItem(code, desc);
        t.Commit();
      }
      std::printf("created %s with %zu corpus items\n", db->c_str(), s.Corpus().size());
    });
  }
  {
    auto db = std::make_shared<std::string>();
    auto item = std::make_shared<std::string>();
    auto video = std::make_shared<std::string>();
    auto labels = std::make_shared<std::string>();
    CLI::App* c = cmd->add_subcommand("add-take", "Add a recorded take (an .afv recording) of a corpus item");
    c->add_option("--db", *db, "Session database")->required();
    c->add_option("--item", *item, "Corpus item code, e.g. apa")->required();
    c->add_option("--video", *video, "The take's recording (.afv) with its frame log")->required()->check(CLI::ExistingFile);
    c->add_option("--labels", *labels,
                  "Initial labelling: CSV marker,view,x,y of clicks on the first frame's markers (view front or profile); "
                  "the three references in both views suffice")
        ->check(CLI::ExistingFile);
    c->callback([db, item, video, labels] {
      const std::vector<session::MarkerLabel> clicks = labels->empty() ? std::vector<session::MarkerLabel>{} : ReadLabels(*labels);
      auto s = OpenExisting(*db);
      const auto it = s->FindItem(*item);
      if (!it) throw InputError(*db + ": no corpus item '" + *item + "'");
      capture::RecordingReader reader(*video);
      reader.Open();
      std::vector<session::FrameInfo> frames;
      std::vector<capture::FrameLogRow> log;
      const fs::path log_path = capture::Recorder::FrameLogPath(*video);
      if (fs::exists(log_path)) log = capture::ReadFrameLog(log_path);
      for (int64_t f = 0; f < reader.FrameCount(); ++f) {
        session::FrameInfo fi;
        fi.frame_index = static_cast<int>(f);
        fi.sequence = reader.SequenceAt(f);
        fi.timestamp_ns = reader.TimestampAt(f);
        if (static_cast<size_t>(f) < log.size()) fi.dropped_before = static_cast<int>(log[static_cast<size_t>(f)].dropped_before);
        frames.push_back(fi);
      }
      int attempt = 1;
      for (const auto& t : s->Takes())
        if (t.item_id == it->id) attempt = std::max(attempt, t.attempt + 1);
      session::Take take;
      take.item_id = it->id;
      take.attempt = attempt;
      take.video_path = fs::absolute(*video).string();
      take.content_hash = FileContentHash(*video);
      take.frame_count = static_cast<int>(frames.size());
      if (reader.truncated()) take.notes = reader.end_message();
      const auto id = s->AddTake(take, frames);
      if (!clicks.empty()) s->SetTakeLabels(id, clicks);
      std::printf("take %lld: item %s attempt %d, %d frames%s%s\n", static_cast<long long>(id), item->c_str(), attempt,
                  take.frame_count, reader.truncated() ? "; " : "", reader.truncated() ? reader.end_message().c_str() : "");
    });
  }
  {
    auto db = std::make_shared<std::string>();
    auto take = std::make_shared<std::int64_t>(0);
    auto labels = std::make_shared<std::string>();
    auto discard = std::make_shared<bool>(false);
    CLI::App* c = cmd->add_subcommand(
        "set-labels",
        "Replace the initial labelling of a take (clicks on its first frame's markers; ref1, ref2, ref3 in both "
        "views suffice). A tracked take is set back to be tracked again: the next `session process` replaces its "
        "results");
    c->add_option("session,--db", *db, "Session database")->required();
    c->add_option("--take", *take, "The take's id (`session status`, the Studio's Label page)")->required();
    c->add_option("--labels", *labels,
                  "CSV marker,view,x,y of clicks on the first frame's markers (view front or profile), as for "
                  "add-take; each marker must be one of the session's bead layout, at most once per view")
        ->required()
        ->check(CLI::ExistingFile);
    c->add_flag("--discard-edits", *discard,
                "The take has corrections or accepted/rejected frames made on its tracked results: delete them "
                "(tracking it again replaces those results). Without it such a take is refused, nothing written");
    c->callback([db, take, labels, discard] {
      std::vector<int> lines;
      const std::vector<session::MarkerLabel> clicks = ReadLabels(*labels, &lines);
      auto s = OpenExisting(*db);
      const pipeline::RelabelResult r = pipeline::SetTakeLabelling(
          *s, *db, *take, clicks, *discard, [&](size_t i) { return *labels + ":" + std::to_string(lines[i]); });
      const std::string name = pipeline::TakeDisplayName(*s, *s->GetTake(*take));
      std::printf("%s: %zu clicks stored (%s)\n", name.c_str(), clicks.size(),
                  pipeline::ReferenceSummary(clicks).c_str());
      if (r.retrack)
        std::printf("%s had tracked results: the next `session process` tracks it again%s\n", name.c_str(),
                    *discard ? (", " + std::to_string(r.discarded_corrections) + " correction(s) and " +
                                std::to_string(r.discarded_validations) + " validation(s) deleted")
                                   .c_str()
                             : "");
    });
  }
  {
    auto db = std::make_shared<std::string>();
    auto json = std::make_shared<bool>(false);
    CLI::App* c = cmd->add_subcommand("status", "What the session holds: corpus, takes, tracked and validated frames, models");
    c->add_option("--db", *db, "Session database")->required();
    c->add_flag("--json", *json, "Machine-readable output");
    c->callback([db, json] {
      auto s = OpenExisting(*db);
      auto count = [&](const std::string& sql) {
        session::Statement& st = s->db().Prepare(sql);
        st.Step();
        const long long n = st.Int(0);
        st.Reset();
        return n;
      };
      nlohmann::json j;
      j["speaker"] = s->Speaker().value_or("");
      j["corpus_items"] = count("SELECT COUNT(*) FROM corpus_items");
      j["takes"] = count("SELECT COUNT(*) FROM takes");
      j["frames"] = count("SELECT COUNT(*) FROM take_frames");
      j["tracked_frames"] = count("SELECT COUNT(*) FROM frame_results");
      j["accepted_frames"] = count("SELECT COUNT(*) FROM validations WHERE state = 'accepted'");
      j["rejected_frames"] = count("SELECT COUNT(*) FROM validations WHERE state = 'rejected'");
      j["corrections"] = count("SELECT COUNT(*) FROM corrections WHERE undone = 0");
      j["items_with_representative"] = count("SELECT COUNT(*) FROM representative_frames");
      j["calibrations"] = count("SELECT COUNT(*) FROM calibrations");
      j["models"] = count("SELECT COUNT(*) FROM models");
      nlohmann::json kinds = nlohmann::json::array();
      for (const char* k : {"rig", "bead_layout", "incisor_predictor", "calibration_sequence"})
        if (s->StationFile(k)) kinds.push_back(k);
      j["station_files"] = kinds;
      // Takes whose video changed or vanished since they were added.
      nlohmann::json changed = nlohmann::json::array();
      for (const auto& t : s->Takes()) {
        std::string state;
        if (!fs::exists(t.video_path)) state = "missing";
        else if (FileContentHash(t.video_path) != t.content_hash) state = "changed";
        if (!state.empty()) changed.push_back({{"take", t.id}, {"video", t.video_path}, {"problem", state}});
      }
      j["video_problems"] = changed;
      if (*json) {
        std::printf("%s\n", j.dump(2).c_str());
        return;
      }
      std::printf("session %s\nspeaker: %s\n", db->c_str(), j["speaker"].get<std::string>().c_str());
      for (const char* k : {"corpus_items", "takes", "frames", "tracked_frames", "accepted_frames", "rejected_frames",
                            "corrections", "items_with_representative", "calibrations", "models"})
        std::printf("%-26s %lld\n", k, j[k].get<long long>());
      std::string files;
      for (const auto& k : kinds) files += " " + k.get<std::string>();
      std::printf("%-26s%s\n", "station_files", files.empty() ? " none" : files.c_str());
      for (const auto& c2 : changed)
        std::printf("take %lld: video %s is %s\n", c2["take"].get<long long>(), c2["video"].get<std::string>().c_str(),
                    c2["problem"].get<std::string>().c_str());
    });
  }
  {
    auto db = std::make_shared<std::string>();
    auto rig = std::make_shared<std::string>();
    auto beads = std::make_shared<std::string>();
    auto predictor = std::make_shared<std::string>();
    CLI::App* c = cmd->add_subcommand("set-station", "Store the station files: rig (view regions), bead layout, incisor predictor");
    c->add_option("--db", *db, "Session database")->required();
    c->add_option("--rig", *rig, "Rig file (JSON, docs/calibration.md)")->check(CLI::ExistingFile);
    c->add_option("--beads", *beads, "Bead-layout file (JSON, docs/geometry.md)")->check(CLI::ExistingFile);
    c->add_option("--incisor-predictor", *predictor,
                  "Group predictor file (JSON, `artiface model predict-group --from skin --to incisor --out P.json` on a "
                  "session recorded with the splint): `session process` then predicts the incisor, JawHei and JawAdv from "
                  "the skin beads in frames without the splint's jaw pose (quality incisor_source: predicted). Checked "
                  "against the bead layout (given, else the session's); takes tracked already keep their results")
        ->check(CLI::ExistingFile);
    c->callback([db, rig, beads, predictor] {
      if (rig->empty() && beads->empty() && predictor->empty())
        throw InputError("session set-station: give --rig, --beads, --incisor-predictor or several");
      pipeline::StationFileUpdate u;
      if (!rig->empty()) u.rig = *rig;
      if (!beads->empty()) u.bead_layout = *beads;
      if (!predictor->empty()) u.incisor_predictor = *predictor;
      auto s = OpenExisting(*db);
      std::string kinds;
      for (const std::string& k : pipeline::SetStationFiles(*s, *db, u)) kinds += " " + k;
      std::printf("stored%s in %s\n", kinds.c_str(), db->c_str());
    });
  }
  {
    auto db = std::make_shared<std::string>();
    auto rig = std::make_shared<std::string>(), object = std::make_shared<std::string>(),
         images = std::make_shared<std::string>(), video = std::make_shared<std::string>(),
         seeds = std::make_shared<std::string>();
    CLI::App* c = cmd->add_subcommand("add-calibration",
                                      "Register the session's calibration sequence; `session process` calibrates from it");
    c->add_option("--db", *db, "Session database")->required();
    c->add_option("--rig", *rig, "Rig file of the calibration sequence")->required()->check(CLI::ExistingFile);
    c->add_option("--object", *object, "Calibration object file")->required()->check(CLI::ExistingFile);
    auto* im = c->add_option("--images", *images, "Folder of calibration images")->check(CLI::ExistingDirectory);
    auto* vi = c->add_option("--video", *video, "Calibration video")->check(CLI::ExistingFile);
    im->excludes(vi);
    c->add_option("--seeds", *seeds, "Seeds file (plain-dot objects)")->check(CLI::ExistingFile);
    c->callback([db, rig, object, images, video, seeds] {
      if (images->empty() && video->empty()) throw InputError("session add-calibration: give --images or --video");
      nlohmann::json seq;
      seq["rig"] = fs::absolute(*rig).string();
      seq["object"] = fs::absolute(*object).string();
      if (!images->empty()) seq["images"] = fs::absolute(*images).string();
      if (!video->empty()) seq["video"] = fs::absolute(*video).string();
      if (!seeds->empty()) seq["seeds"] = fs::absolute(*seeds).string();
      auto s = OpenExisting(*db);
      session::Transaction t(s->db());
      s->PutStationFile("calibration_sequence", seq.dump(2));
      s->ClearSteps("");  // everything downstream of the calibration runs again
      for (const auto& tk : s->Takes()) s->SetTakeStatus(tk.id, "recorded");
      t.Commit();
      std::printf("calibration sequence registered in %s\n", db->c_str());
    });
  }
  {
    auto db = std::make_shared<std::string>();
    auto jobs = std::make_shared<int>(0);
    auto quiet = std::make_shared<bool>(false);
    CLI::App* c = cmd->add_subcommand(
        "process",
        "Process the session end to end: calibrate, track every take (with the station's incisor predictor, the "
        "incisor, JawHei and JawAdv predicted from the skin where the splint is not seen), propose representative "
        "frames, assemble the articulation table, build the AV and MS models. Resumes where a previous run stopped.");
    c->add_option("session,--db", *db, "Session database")->required();
    c->add_option("--jobs", *jobs, "Takes tracked at once (default: the machine's cores)")->check(CLI::Range(0, 256));
    c->add_flag("--quiet", *quiet, "No progress lines");
    c->callback([db, jobs, quiet] {
      pipeline::ProcessOptions o;
      o.jobs = *jobs;
      std::string last_stage;
      int last_pct = -1;
      const pipeline::JobContext job([&](const pipeline::Progress& p) {
        if (*quiet) return;
        const int pct = p.total > 0 ? 100 * p.done / p.total : 0;
        if (p.stage == last_stage && pct / 10 == last_pct / 10 && p.done != p.total) return;
        last_stage = p.stage;
        last_pct = pct;
        std::fprintf(stderr, "[%s] %d/%d %s\n", p.stage.c_str(), p.done, p.total, p.message.c_str());
      });
      PrintProcessReport(pipeline::ProcessSession(*db, o, job));
    });
  }
  {
    auto db = std::make_shared<std::string>();
    auto table = std::make_shared<std::string>(), markers = std::make_shared<std::string>(),
         trc = std::make_shared<std::string>(), html = std::make_shared<std::string>();
    CLI::App* c = cmd->add_subcommand(
        "export", "Export the articulation table (CSV), the markers (CSV, OpenSim TRC per take) and the session report (HTML)");
    c->add_option("--db", *db, "Session database")->required();
    c->add_option("--table", *table, "Articulation table CSV to write (docs/formats.md)");
    c->add_option("--markers", *markers, "Markers of every tracked frame, CSV");
    c->add_option("--trc-dir", *trc, "Folder for one OpenSim TRC file per tracked take");
    c->add_option("--report", *html, "Session report, HTML");
    c->callback([db, table, markers, trc, html] {
      if (table->empty() && markers->empty() && trc->empty() && html->empty())
        throw InputError("session export: give at least one of --table, --markers, --trc-dir, --report");
      auto s = OpenExisting(*db);
      if (!table->empty()) {
        const pipeline::AssembledTable t = pipeline::AssembleTable(*s);
        if (t.obs.num_observations() == 0) throw InputError(*db + ": no item has a usable representative frame");
        WriteFileAtomically(*table, formats::FormatObservations(t.obs));
        std::printf("wrote %d items to %s\n", t.obs.num_observations(), table->c_str());
        for (const std::string& sk : t.skipped) std::fprintf(stderr, "skipped %s\n", sk.c_str());
      }
      if (!markers->empty()) {
        WriteFileAtomically(*markers, pipeline::FormatMarkersCsv(*s));
        std::printf("wrote the markers to %s\n", markers->c_str());
      }
      if (!trc->empty()) {
        std::error_code ec;
        fs::create_directories(*trc, ec);
        if (ec) throw InputError(*trc + ": cannot create folder: " + ec.message());
        int n = 0;
        for (const auto& t : s->Takes()) {
          if (s->ResultCount(t.id) == 0) continue;
          std::string code;
          for (const auto& it : s->Corpus())
            if (it.id == t.item_id) code = it.code;
          const std::string name = "take" + std::to_string(t.id) + "-" + code + "-" + std::to_string(t.attempt) + ".trc";
          WriteFileAtomically(fs::path(*trc) / name, pipeline::FormatTrc(*s, t.id, name));
          ++n;
        }
        std::printf("wrote %d TRC files to %s\n", n, trc->c_str());
      }
      if (!html->empty()) {
        WriteFileAtomically(*html, pipeline::FormatSessionReport(*s));
        std::printf("wrote the session report to %s\n", html->c_str());
      }
    });
  }
}

}  // namespace artiface::cli
