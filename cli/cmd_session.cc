// `artiface session ...`: create a session database, add takes, see where it stands, and
// export its articulation table.
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "capture/recording.h"
#include "cli/commands.h"
#include "formats/csv.h"
#include "formats/table_io.h"
#include "pipeline/assemble.h"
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

}  // namespace

void RegisterSessionCommands(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("session", "Session databases: create, add takes, status, export");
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
    CLI::App* c = cmd->add_subcommand("add-take", "Add a recorded take (an .afv recording) of a corpus item");
    c->add_option("--db", *db, "Session database")->required();
    c->add_option("--item", *item, "Corpus item code, e.g. apa")->required();
    c->add_option("--video", *video, "The take's recording (.afv) with its frame log")->required()->check(CLI::ExistingFile);
    c->callback([db, item, video] {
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
      std::printf("take %lld: item %s attempt %d, %d frames%s%s\n", static_cast<long long>(id), item->c_str(), attempt,
                  take.frame_count, reader.truncated() ? "; " : "", reader.truncated() ? reader.end_message().c_str() : "");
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
      for (const auto& c2 : changed)
        std::printf("take %lld: video %s is %s\n", c2["take"].get<long long>(), c2["video"].get<std::string>().c_str(),
                    c2["problem"].get<std::string>().c_str());
    });
  }
  {
    auto db = std::make_shared<std::string>();
    auto table = std::make_shared<std::string>();
    CLI::App* c = cmd->add_subcommand("export", "Export the articulation table (the representative frame of each item) as CSV");
    c->add_option("--db", *db, "Session database")->required();
    c->add_option("--table", *table, "CSV file to write (docs/formats.md)")->required();
    c->callback([db, table] {
      auto s = OpenExisting(*db);
      const pipeline::AssembledTable t = pipeline::AssembleTable(*s);
      if (t.obs.num_observations() == 0) throw InputError(*db + ": no item has a usable representative frame");
      WriteFileAtomically(*table, formats::FormatObservations(t.obs));
      std::printf("wrote %d items to %s\n", t.obs.num_observations(), table->c_str());
      for (const std::string& sk : t.skipped) std::fprintf(stderr, "skipped %s\n", sk.c_str());
    });
  }
}

}  // namespace artiface::cli
