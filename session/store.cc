#include "session/store.h"

#include <cmath>
#include <cstring>

#include "util/error.h"

namespace artiface::session {
namespace {

// Version 1 of the schema (docs/session.md).
constexpr const char* kSchemaV1 = R"sql(
CREATE TABLE IF NOT EXISTS speaker (
  id INTEGER PRIMARY KEY CHECK (id = 1),
  name TEXT NOT NULL,
  notes TEXT NOT NULL DEFAULT ''
);
CREATE TABLE IF NOT EXISTS station_files (
  kind TEXT PRIMARY KEY,
  content TEXT NOT NULL,
  updated_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE TABLE IF NOT EXISTS calibrations (
  id INTEGER PRIMARY KEY,
  content TEXT NOT NULL,
  summary TEXT NOT NULL,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE TABLE IF NOT EXISTS corpus_items (
  id INTEGER PRIMARY KEY,
  position INTEGER NOT NULL,
  code TEXT NOT NULL UNIQUE,
  description TEXT NOT NULL DEFAULT ''
);
CREATE TABLE IF NOT EXISTS takes (
  id INTEGER PRIMARY KEY,
  item_id INTEGER NOT NULL REFERENCES corpus_items(id),
  attempt INTEGER NOT NULL,
  video_path TEXT NOT NULL,
  content_hash TEXT NOT NULL,
  frame_count INTEGER NOT NULL,
  status TEXT NOT NULL DEFAULT 'recorded',
  notes TEXT NOT NULL DEFAULT '',
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (item_id, attempt)
);
CREATE TABLE IF NOT EXISTS take_frames (
  take_id INTEGER NOT NULL REFERENCES takes(id) ON DELETE CASCADE,
  frame_index INTEGER NOT NULL,
  sequence INTEGER NOT NULL,
  timestamp_ns INTEGER NOT NULL,
  dropped_before INTEGER NOT NULL DEFAULT 0,
  PRIMARY KEY (take_id, frame_index)
) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS frame_results (
  take_id INTEGER NOT NULL REFERENCES takes(id) ON DELETE CASCADE,
  frame_index INTEGER NOT NULL,
  points BLOB NOT NULL,
  measures BLOB NOT NULL,
  flags INTEGER NOT NULL DEFAULT 0,
  quality TEXT NOT NULL DEFAULT '{}',
  PRIMARY KEY (take_id, frame_index)
) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS corrections (
  id INTEGER PRIMARY KEY,
  take_id INTEGER NOT NULL,
  frame_index INTEGER NOT NULL,
  point INTEGER NOT NULL,
  before BLOB NOT NULL,
  after BLOB NOT NULL,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  undone INTEGER NOT NULL DEFAULT 0,
  FOREIGN KEY (take_id, frame_index) REFERENCES frame_results(take_id, frame_index) ON DELETE CASCADE
);
CREATE INDEX IF NOT EXISTS corrections_by_frame ON corrections(take_id, frame_index, id);
CREATE TABLE IF NOT EXISTS validations (
  take_id INTEGER NOT NULL REFERENCES takes(id) ON DELETE CASCADE,
  frame_index INTEGER NOT NULL,
  state TEXT NOT NULL CHECK (state IN ('unreviewed', 'accepted', 'rejected')),
  reason TEXT NOT NULL DEFAULT '',
  updated_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  PRIMARY KEY (take_id, frame_index),
  CHECK (state != 'rejected' OR reason != '')
) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS representative_frames (
  item_id INTEGER PRIMARY KEY REFERENCES corpus_items(id),
  take_id INTEGER NOT NULL REFERENCES takes(id),
  frame_index INTEGER NOT NULL,
  overridden INTEGER NOT NULL DEFAULT 0
);
CREATE TABLE IF NOT EXISTS models (
  id INTEGER PRIMARY KEY,
  recipe TEXT NOT NULL,
  content TEXT NOT NULL,
  report TEXT NOT NULL,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
)sql";

// Version 2: what the pipeline has finished (resume), and each take's initial labelling.
constexpr const char* kSchemaV2 = R"sql(
CREATE TABLE IF NOT EXISTS pipeline_steps (
  step TEXT PRIMARY KEY,
  info TEXT NOT NULL DEFAULT '{}',
  done_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE TABLE IF NOT EXISTS take_labels (
  take_id INTEGER NOT NULL REFERENCES takes(id) ON DELETE CASCADE,
  marker TEXT NOT NULL,
  view INTEGER NOT NULL CHECK (view IN (0, 1)),
  x REAL NOT NULL,
  y REAL NOT NULL,
  PRIMARY KEY (take_id, marker, view)
) WITHOUT ROWID;
)sql";

std::vector<unsigned char> Pack(const std::vector<double>& v) {
  std::vector<unsigned char> b(v.size() * sizeof(double));
  if (!v.empty()) std::memcpy(b.data(), v.data(), b.size());
  return b;
}

std::vector<double> Unpack(const std::vector<unsigned char>& b) {
  std::vector<double> v(b.size() / sizeof(double));
  if (!v.empty()) std::memcpy(v.data(), b.data(), v.size() * sizeof(double));
  return v;
}

// The text of the first column of the statement's first row, if there is a row.
std::optional<std::string> FirstText(Statement& s) {
  std::optional<std::string> out;
  if (s.Step()) out = s.Text(0);
  s.Reset();
  return out;
}

Validation ValidationFrom(const std::string& s) {
  if (s == "accepted") return Validation::kAccepted;
  if (s == "rejected") return Validation::kRejected;
  return Validation::kUnreviewed;
}

}  // namespace

const char* ValidationName(Validation v) {
  switch (v) {
    case Validation::kAccepted: return "accepted";
    case Validation::kRejected: return "rejected";
    case Validation::kUnreviewed: return "unreviewed";
  }
  return "unreviewed";
}

SessionStore::SessionStore(const std::string& path) : db_(path) { Migrate(); }

void SessionStore::Migrate() {
  int v = 0;
  try {
    v = db_.UserVersion();
  } catch (const SqliteError& e) {
    throw SqliteError(db_.path() + ": not a readable session database (" + e.what() + ")", e.code());
  }
  if (v > kSchemaVersion)
    throw SqliteError(db_.path() + ": session schema version " + std::to_string(v) +
                          " is newer than this station's (" + std::to_string(kSchemaVersion) + ")", 0);
  if (v < 1) {
    Transaction t(db_);
    db_.Exec(kSchemaV1);
    db_.SetUserVersion(1);
    t.Commit();
  }
  if (v < 2) {
    Transaction t(db_);
    db_.Exec(kSchemaV2);
    db_.SetUserVersion(2);
    t.Commit();
  }
  // Each further migration: if (v < N) { ... SetUserVersion(N); } in its own transaction.
}

void SessionStore::SetSpeaker(const std::string& name, const std::string& notes) {
  db_.Prepare("INSERT INTO speaker(id, name, notes) VALUES (1, ?1, ?2) "
              "ON CONFLICT(id) DO UPDATE SET name = excluded.name, notes = excluded.notes")
      .Bind(1, name).Bind(2, notes).Run();
}

std::optional<std::string> SessionStore::Speaker() {
  return FirstText(db_.Prepare("SELECT name FROM speaker WHERE id = 1"));
}

void SessionStore::PutStationFile(const std::string& kind, const std::string& content) {
  db_.Prepare("INSERT INTO station_files(kind, content) VALUES (?1, ?2) ON CONFLICT(kind) DO UPDATE SET "
              "content = excluded.content, updated_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')")
      .Bind(1, kind).Bind(2, content).Run();
}

std::optional<std::string> SessionStore::StationFile(const std::string& kind) {
  return FirstText(db_.Prepare("SELECT content FROM station_files WHERE kind = ?1").Bind(1, kind));
}

std::int64_t SessionStore::AddCalibration(const std::string& content, const std::string& summary) {
  db_.Prepare("INSERT INTO calibrations(content, summary) VALUES (?1, ?2)").Bind(1, content).Bind(2, summary).Run();
  return db_.LastInsertId();
}

std::optional<std::string> SessionStore::CurrentCalibration() {
  Statement& s = db_.Prepare("SELECT content FROM calibrations ORDER BY id DESC LIMIT 1");
  return FirstText(s);
}

void SessionStore::EnsureReferenceCorpus() {
  Statement& c = db_.Prepare("SELECT COUNT(*) FROM corpus_items");
  c.Step();
  const auto n = c.Int(0);
  c.Reset();
  if (n > 0) return;
  Transaction t(db_);
  const char* vowels[][2] = {{"i", "[i]"}, {"e", "[e]"}, {"E", "[ɛ]"}, {"a", "[a]"}, {"O", "[ɔ]"},
                             {"o", "[o]"}, {"u", "[u]"}, {"y", "[y]"}, {"2", "[ø]"}, {"9", "[œ]"}};
  for (auto& v : vowels) AddCorpusItem(v[0], std::string("vowel ") + v[1]);
  const char* consonants[][2] = {{"p", "p"}, {"t", "t"}, {"k", "k"}, {"f", "f"},
                                 {"s", "s"}, {"S", "ʃ"}, {"R", "ʁ"}, {"l", "l"}};
  for (auto& c2 : consonants)
    for (const char* v : {"a", "i", "u"})
      AddCorpusItem(std::string(v) + c2[0] + v, std::string("[") + v + c2[1] + v + "]");
  t.Commit();
}

std::int64_t SessionStore::AddCorpusItem(const std::string& code, const std::string& description) {
  db_.Prepare("INSERT INTO corpus_items(position, code, description) "
              "VALUES ((SELECT COALESCE(MAX(position), 0) + 1 FROM corpus_items), ?1, ?2)")
      .Bind(1, code).Bind(2, description).Run();
  return db_.LastInsertId();
}

std::vector<CorpusItem> SessionStore::Corpus() {
  Statement& s = db_.Prepare("SELECT id, position, code, description FROM corpus_items ORDER BY position");
  std::vector<CorpusItem> out;
  while (s.Step()) out.push_back({s.Int(0), static_cast<int>(s.Int(1)), s.Text(2), s.Text(3)});
  s.Reset();
  return out;
}

std::optional<CorpusItem> SessionStore::FindItem(const std::string& code) {
  Statement& s = db_.Prepare("SELECT id, position, code, description FROM corpus_items WHERE code = ?1");
  s.Bind(1, code);
  std::optional<CorpusItem> out;
  if (s.Step()) out = CorpusItem{s.Int(0), static_cast<int>(s.Int(1)), s.Text(2), s.Text(3)};
  s.Reset();
  return out;
}

std::int64_t SessionStore::AddTake(const Take& take, const std::vector<FrameInfo>& frames) {
  Transaction t(db_);
  db_.Prepare("INSERT INTO takes(item_id, attempt, video_path, content_hash, frame_count, status, notes) "
              "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)")
      .Bind(1, take.item_id).Bind(2, take.attempt).Bind(3, take.video_path).Bind(4, take.content_hash)
      .Bind(5, take.frame_count).Bind(6, take.status.empty() ? std::string("recorded") : take.status)
      .Bind(7, take.notes).Run();
  const std::int64_t id = db_.LastInsertId();
  Statement& f = db_.Prepare("INSERT INTO take_frames(take_id, frame_index, sequence, timestamp_ns, dropped_before) "
                             "VALUES (?1, ?2, ?3, ?4, ?5)");
  for (const FrameInfo& fr : frames)
    f.Bind(1, id).Bind(2, fr.frame_index).Bind(3, fr.sequence).Bind(4, fr.timestamp_ns).Bind(5, fr.dropped_before).Run();
  t.Commit();
  return id;
}

namespace {
Take ReadTake(Statement& s) {
  Take t;
  t.id = s.Int(0);
  t.item_id = s.Int(1);
  t.attempt = static_cast<int>(s.Int(2));
  t.video_path = s.Text(3);
  t.content_hash = s.Text(4);
  t.frame_count = static_cast<int>(s.Int(5));
  t.status = s.Text(6);
  t.notes = s.Text(7);
  return t;
}
constexpr const char* kTakeCols = "id, item_id, attempt, video_path, content_hash, frame_count, status, notes";
}  // namespace

std::vector<Take> SessionStore::Takes() {
  Statement& s = db_.Prepare(std::string("SELECT ") + kTakeCols + " FROM takes ORDER BY id");
  std::vector<Take> out;
  while (s.Step()) out.push_back(ReadTake(s));
  s.Reset();
  return out;
}

std::optional<Take> SessionStore::GetTake(std::int64_t id) {
  Statement& s = db_.Prepare(std::string("SELECT ") + kTakeCols + " FROM takes WHERE id = ?1");
  s.Bind(1, id);
  std::optional<Take> out;
  if (s.Step()) out = ReadTake(s);
  s.Reset();
  return out;
}

void SessionStore::SetTakeStatus(std::int64_t take_id, const std::string& status) {
  db_.Prepare("UPDATE takes SET status = ?2 WHERE id = ?1").Bind(1, take_id).Bind(2, status).Run();
}

std::vector<FrameInfo> SessionStore::Frames(std::int64_t take_id) {
  Statement& s = db_.Prepare("SELECT frame_index, sequence, timestamp_ns, dropped_before FROM take_frames "
                             "WHERE take_id = ?1 ORDER BY frame_index");
  s.Bind(1, take_id);
  std::vector<FrameInfo> out;
  while (s.Step()) out.push_back({static_cast<int>(s.Int(0)), s.Int(1), s.Int(2), static_cast<int>(s.Int(3))});
  s.Reset();
  return out;
}

void SessionStore::PutResults(std::int64_t take_id, const std::vector<FrameResult>& results,
                              const std::string& status_after) {
  Transaction t(db_);
  Statement& s = db_.Prepare(
      "INSERT INTO frame_results(take_id, frame_index, points, measures, flags, quality) VALUES (?1, ?2, ?3, ?4, ?5, ?6) "
      "ON CONFLICT(take_id, frame_index) DO UPDATE SET points = excluded.points, measures = excluded.measures, "
      "flags = excluded.flags, quality = excluded.quality");
  for (const FrameResult& r : results) {
    const auto p = Pack(r.points), m = Pack(r.measures);
    s.Bind(1, take_id).Bind(2, r.frame_index).BindBlob(3, p.data(), p.size()).BindBlob(4, m.data(), m.size())
        .Bind(5, r.flags).Bind(6, r.quality_json.empty() ? std::string("{}") : r.quality_json).Run();
  }
  if (!status_after.empty()) SetTakeStatus(take_id, status_after);
  t.Commit();
}

std::vector<FrameResult> SessionStore::Results(std::int64_t take_id) {
  Statement& s = db_.Prepare(
      "SELECT frame_index, points, measures, flags, quality FROM frame_results WHERE take_id = ?1 ORDER BY frame_index");
  s.Bind(1, take_id);
  std::vector<FrameResult> out;
  while (s.Step())
    out.push_back(FrameResult{static_cast<int>(s.Int(0)), Unpack(s.Blob(1)), Unpack(s.Blob(2)), s.Int(3), s.Text(4)});
  s.Reset();
  return out;
}

std::optional<FrameResult> SessionStore::Result(std::int64_t take_id, int frame_index) {
  Statement& s = db_.Prepare("SELECT points, measures, flags, quality FROM frame_results WHERE take_id = ?1 AND frame_index = ?2");
  s.Bind(1, take_id).Bind(2, frame_index);
  std::optional<FrameResult> out;
  if (s.Step()) out = FrameResult{frame_index, Unpack(s.Blob(0)), Unpack(s.Blob(1)), s.Int(2), s.Text(3)};
  s.Reset();
  return out;
}

int SessionStore::ResultCount(std::int64_t take_id) {
  Statement& s = db_.Prepare("SELECT COUNT(*) FROM frame_results WHERE take_id = ?1");
  s.Bind(1, take_id);
  s.Step();
  const int n = static_cast<int>(s.Int(0));
  s.Reset();
  return n;
}

std::vector<int> SessionStore::FlaggedFrames(std::int64_t take_id) {
  Statement& s = db_.Prepare("SELECT frame_index FROM frame_results WHERE take_id = ?1 AND flags != 0 ORDER BY frame_index");
  s.Bind(1, take_id);
  std::vector<int> out;
  while (s.Step()) out.push_back(static_cast<int>(s.Int(0)));
  s.Reset();
  return out;
}

std::int64_t SessionStore::CorrectPoint(std::int64_t take_id, int frame_index, int point, const double xyz[3]) {
  Transaction t(db_);
  std::optional<FrameResult> r = Result(take_id, frame_index);
  if (!r) throw InputError("take " + std::to_string(take_id) + " frame " + std::to_string(frame_index) + ": no result to correct");
  if (point < 0 || 3 * static_cast<size_t>(point) + 3 > r->points.size())
    throw InputError("take " + std::to_string(take_id) + " frame " + std::to_string(frame_index) + ": no point " + std::to_string(point));
  const std::vector<double> before(r->points.begin() + 3 * point, r->points.begin() + 3 * point + 3);
  const std::vector<double> after(xyz, xyz + 3);
  std::copy(xyz, xyz + 3, r->points.begin() + 3 * point);
  const auto p = Pack(r->points);
  db_.Prepare("UPDATE frame_results SET points = ?3 WHERE take_id = ?1 AND frame_index = ?2")
      .Bind(1, take_id).Bind(2, frame_index).BindBlob(3, p.data(), p.size()).Run();
  // A new edit discards what could have been redone.
  db_.Prepare("DELETE FROM corrections WHERE take_id = ?1 AND frame_index = ?2 AND undone = 1")
      .Bind(1, take_id).Bind(2, frame_index).Run();
  const auto b = Pack(before), a = Pack(after);
  db_.Prepare("INSERT INTO corrections(take_id, frame_index, point, before, after) VALUES (?1, ?2, ?3, ?4, ?5)")
      .Bind(1, take_id).Bind(2, frame_index).Bind(3, point).BindBlob(4, b.data(), b.size()).BindBlob(5, a.data(), a.size()).Run();
  const std::int64_t id = db_.LastInsertId();
  t.Commit();
  return id;
}

namespace {
void ApplyPoint(Database& db, SessionStore& store, std::int64_t take_id, int frame_index, int point,
                const std::vector<double>& xyz) {
  std::optional<FrameResult> r = store.Result(take_id, frame_index);
  ARTIFACE_CHECK(r.has_value());
  std::copy(xyz.begin(), xyz.end(), r->points.begin() + 3 * point);
  const auto p = Pack(r->points);
  db.Prepare("UPDATE frame_results SET points = ?3 WHERE take_id = ?1 AND frame_index = ?2")
      .Bind(1, take_id).Bind(2, frame_index).BindBlob(3, p.data(), p.size()).Run();
}
}  // namespace

bool SessionStore::UndoLastCorrection(std::int64_t take_id, int frame_index) {
  return StepCorrection(take_id, frame_index, /*undo=*/true);
}

bool SessionStore::RedoCorrection(std::int64_t take_id, int frame_index) {
  return StepCorrection(take_id, frame_index, /*undo=*/false);
}

// Undo: the latest correction not undone gets its `before` back. Redo: the earliest undone
// correction gets its `after` back (undone ones are always the latest of a frame).
bool SessionStore::StepCorrection(std::int64_t take_id, int frame_index, bool undo) {
  Transaction t(db_);
  Statement& s = db_.Prepare(undo ? "SELECT id, frame_index, point, before FROM corrections WHERE take_id = ?1 "
                                    "AND (?2 < 0 OR frame_index = ?2) AND undone = 0 ORDER BY id DESC LIMIT 1"
                                  : "SELECT id, frame_index, point, after FROM corrections WHERE take_id = ?1 "
                                    "AND (?2 < 0 OR frame_index = ?2) AND undone = 1 ORDER BY id ASC LIMIT 1");
  s.Bind(1, take_id).Bind(2, frame_index);
  if (!s.Step()) {
    s.Reset();
    return false;
  }
  const std::int64_t id = s.Int(0);
  const int frame = static_cast<int>(s.Int(1)), point = static_cast<int>(s.Int(2));
  const std::vector<double> xyz = Unpack(s.Blob(3));
  s.Reset();
  ApplyPoint(db_, *this, take_id, frame, point, xyz);
  db_.Prepare("UPDATE corrections SET undone = ?2 WHERE id = ?1").Bind(1, id).Bind(2, undo ? 1 : 0).Run();
  t.Commit();
  return true;
}

std::vector<Correction> SessionStore::Corrections(std::int64_t take_id) {
  Statement& s = db_.Prepare("SELECT id, frame_index, point, before, after, created_at, undone FROM corrections "
                             "WHERE take_id = ?1 ORDER BY id");
  s.Bind(1, take_id);
  std::vector<Correction> out;
  while (s.Step())
    out.push_back({s.Int(0), take_id, static_cast<int>(s.Int(1)), static_cast<int>(s.Int(2)), Unpack(s.Blob(3)),
                   Unpack(s.Blob(4)), s.Text(5), s.Int(6) != 0});
  s.Reset();
  return out;
}

void SessionStore::SetValidation(std::int64_t take_id, int frame_index, Validation v, const std::string& reason) {
  if (v == Validation::kRejected && reason.empty())
    throw InputError("take " + std::to_string(take_id) + " frame " + std::to_string(frame_index) + ": a rejection needs a reason");
  db_.Prepare("INSERT INTO validations(take_id, frame_index, state, reason) VALUES (?1, ?2, ?3, ?4) "
              "ON CONFLICT(take_id, frame_index) DO UPDATE SET state = excluded.state, reason = excluded.reason, "
              "updated_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')")
      .Bind(1, take_id).Bind(2, frame_index).Bind(3, ValidationName(v)).Bind(4, v == Validation::kRejected ? reason : "").Run();
}

Validation SessionStore::GetValidation(std::int64_t take_id, int frame_index) {
  Statement& s = db_.Prepare("SELECT state FROM validations WHERE take_id = ?1 AND frame_index = ?2");
  s.Bind(1, take_id).Bind(2, frame_index);
  Validation v = Validation::kUnreviewed;
  if (s.Step()) v = ValidationFrom(s.Text(0));
  s.Reset();
  return v;
}

std::optional<std::string> SessionStore::RejectionReason(std::int64_t take_id, int frame_index) {
  Statement& s = db_.Prepare("SELECT reason FROM validations WHERE take_id = ?1 AND frame_index = ?2 AND state = 'rejected'");
  s.Bind(1, take_id).Bind(2, frame_index);
  return FirstText(s);
}

void SessionStore::ProposeRepresentative(std::int64_t item_id, std::int64_t take_id, int frame_index) {
  // A proposal never replaces a choice the researcher made.
  db_.Prepare("INSERT INTO representative_frames(item_id, take_id, frame_index, overridden) VALUES (?1, ?2, ?3, 0) "
              "ON CONFLICT(item_id) DO UPDATE SET take_id = excluded.take_id, frame_index = excluded.frame_index "
              "WHERE overridden = 0")
      .Bind(1, item_id).Bind(2, take_id).Bind(3, frame_index).Run();
}

void SessionStore::OverrideRepresentative(std::int64_t item_id, std::int64_t take_id, int frame_index) {
  db_.Prepare("INSERT INTO representative_frames(item_id, take_id, frame_index, overridden) VALUES (?1, ?2, ?3, 1) "
              "ON CONFLICT(item_id) DO UPDATE SET take_id = excluded.take_id, frame_index = excluded.frame_index, overridden = 1")
      .Bind(1, item_id).Bind(2, take_id).Bind(3, frame_index).Run();
}

std::optional<SessionStore::Representative> SessionStore::GetRepresentative(std::int64_t item_id) {
  Statement& s = db_.Prepare("SELECT take_id, frame_index, overridden FROM representative_frames WHERE item_id = ?1");
  s.Bind(1, item_id);
  std::optional<Representative> out;
  if (s.Step()) out = Representative{s.Int(0), static_cast<int>(s.Int(1)), s.Int(2) != 0};
  s.Reset();
  return out;
}

std::int64_t SessionStore::AddModel(const std::string& recipe, const std::string& model_json, const std::string& report_json) {
  db_.Prepare("INSERT INTO models(recipe, content, report) VALUES (?1, ?2, ?3)").Bind(1, recipe).Bind(2, model_json).Bind(3, report_json).Run();
  return db_.LastInsertId();
}

std::optional<std::string> SessionStore::LatestModel(const std::string& recipe) {
  Statement& s = db_.Prepare("SELECT content FROM models WHERE recipe = ?1 ORDER BY id DESC LIMIT 1");
  s.Bind(1, recipe);
  return FirstText(s);
}

void SessionStore::MarkStepDone(const std::string& step, const std::string& info_json) {
  db_.Prepare("INSERT INTO pipeline_steps(step, info) VALUES (?1, ?2) ON CONFLICT(step) DO UPDATE SET "
              "info = excluded.info, done_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')")
      .Bind(1, step).Bind(2, info_json.empty() ? std::string("{}") : info_json).Run();
}

std::optional<std::string> SessionStore::StepDone(const std::string& step) {
  return FirstText(db_.Prepare("SELECT info FROM pipeline_steps WHERE step = ?1").Bind(1, step));
}

void SessionStore::ClearSteps(const std::string& prefix) {
  db_.Prepare("DELETE FROM pipeline_steps WHERE substr(step, 1, length(?1)) = ?1").Bind(1, prefix).Run();
}

void SessionStore::SetTakeLabels(std::int64_t take_id, const std::vector<MarkerLabel>& labels) {
  Transaction t(db_);
  db_.Prepare("DELETE FROM take_labels WHERE take_id = ?1").Bind(1, take_id).Run();
  Statement& s = db_.Prepare("INSERT INTO take_labels(take_id, marker, view, x, y) VALUES (?1, ?2, ?3, ?4, ?5)");
  for (const MarkerLabel& l : labels) s.Bind(1, take_id).Bind(2, l.marker).Bind(3, l.view).Bind(4, l.x).Bind(5, l.y).Run();
  t.Commit();
}

SessionStore::TakeEdits SessionStore::EditsOf(std::int64_t take_id) {
  auto count = [&](const char* sql) {
    Statement& s = db_.Prepare(sql);
    s.Bind(1, take_id);
    s.Step();
    const int n = static_cast<int>(s.Int(0));
    s.Reset();
    return n;
  };
  TakeEdits e;
  e.results = ResultCount(take_id);
  e.corrections = count("SELECT COUNT(*) FROM corrections WHERE take_id = ?1 AND undone = 0");
  e.validations =
      count("SELECT COUNT(*) FROM validations WHERE take_id = ?1 AND state != 'unreviewed'");
  return e;
}

bool SessionStore::RelabelTake(std::int64_t take_id, const std::vector<MarkerLabel>& labels,
                               bool discard_edits) {
  Transaction t(db_);
  const std::optional<Take> take = GetTake(take_id);
  if (!take) throw InputError("no take " + std::to_string(take_id) + " in the session");
  db_.Prepare("DELETE FROM take_labels WHERE take_id = ?1").Bind(1, take_id).Run();
  Statement& s = db_.Prepare("INSERT INTO take_labels(take_id, marker, view, x, y) VALUES (?1, ?2, ?3, ?4, ?5)");
  for (const MarkerLabel& l : labels) s.Bind(1, take_id).Bind(2, l.marker).Bind(3, l.view).Bind(4, l.x).Bind(5, l.y).Run();
  const bool reset = take->status == "tracked" || ResultCount(take_id) > 0;
  if (reset && take->status != "recorded") SetTakeStatus(take_id, "recorded");
  if (discard_edits) {
    db_.Prepare("DELETE FROM corrections WHERE take_id = ?1").Bind(1, take_id).Run();
    db_.Prepare("DELETE FROM validations WHERE take_id = ?1").Bind(1, take_id).Run();
  }
  t.Commit();
  return reset;
}

std::vector<MarkerLabel> SessionStore::TakeLabels(std::int64_t take_id) {
  Statement& s = db_.Prepare("SELECT marker, view, x, y FROM take_labels WHERE take_id = ?1 ORDER BY marker, view");
  s.Bind(1, take_id);
  std::vector<MarkerLabel> out;
  while (s.Step()) out.push_back({s.Text(0), static_cast<int>(s.Int(1)), s.Double(2), s.Double(3)});
  s.Reset();
  return out;
}

std::vector<std::pair<std::string, std::string>> SessionStore::LatestModels() {
  Statement& s = db_.Prepare(
      "SELECT recipe, report FROM models m WHERE id = (SELECT MAX(id) FROM models WHERE recipe = m.recipe) ORDER BY recipe");
  std::vector<std::pair<std::string, std::string>> out;
  while (s.Step()) out.emplace_back(s.Text(0), s.Text(1));
  s.Reset();
  return out;
}

}  // namespace artiface::session
