// The session database: one SQLite file per recording session holding the speaker, the
// station files, calibrations, the corpus, takes, per-frame results, manual corrections
// with their history, validation states, representative frames and models.
// Schema: docs/session.md. Migrations are keyed on PRAGMA user_version.
#pragma once

#include <cstdint>
#include <optional>
#include <utility>
#include <string>
#include <vector>

#include "session/sqlite.h"

namespace artiface::session {

/// The schema version this build writes and reads.
constexpr int kSchemaVersion = 2;

struct CorpusItem {
  std::int64_t id = 0;
  int position = 0;
  std::string code;         ///< e.g. "a", "apa"
  std::string description;  ///< e.g. "vowel [a]"
};

struct Take {
  std::int64_t id = 0;
  std::int64_t item_id = 0;
  int attempt = 1;
  std::string video_path;
  std::string content_hash;  ///< of the video file, checked before processing
  int frame_count = 0;
  std::string status;        ///< recorded, tracked, ...
  std::string notes;
};

struct FrameInfo {
  int frame_index = 0;
  std::int64_t sequence = 0;
  std::int64_t timestamp_ns = 0;
  int dropped_before = 0;  ///< frames the camera or station lost just before this one
};

/// One frame's measured points (head frame, mm; NaN = missing), measures and quality.
struct FrameResult {
  int frame_index = 0;
  std::vector<double> points;        ///< 3 per point, in the session's point order
  std::vector<double> measures;      ///< in the session's measure order
  std::int64_t flags = 0;            ///< bit set, docs/session.md
  std::string quality_json;          ///< residuals and per-point state
};

/// A click on a marker's image in a take's first frame: the initial labelling the tracking
/// starts from. view 0 = front, 1 = profile; x, y in sensor pixels.
struct MarkerLabel {
  std::string marker;
  int view = 0;
  double x = 0, y = 0;
};

enum class Validation { kUnreviewed, kAccepted, kRejected };
const char* ValidationName(Validation v);

struct Correction {
  std::int64_t id = 0;
  std::int64_t take_id = 0;
  int frame_index = 0;
  int point = 0;
  std::vector<double> before, after;  ///< 3 coordinates each
  std::string created_at;
  bool undone = false;
};

class SessionStore {
 public:
  /// Opens or creates a session database (":memory:" for tests), migrating an older schema.
  /// Throws SqliteError naming the file if it is not a session database, is corrupt, or
  /// comes from a newer version of the station.
  explicit SessionStore(const std::string& path);

  Database& db() { return db_; }

  // Speaker and station files ------------------------------------------------------------
  void SetSpeaker(const std::string& name, const std::string& notes);
  std::optional<std::string> Speaker();
  /// kind: "rig", "calibration_object", "bead_layout", ...; content is the file's text.
  void PutStationFile(const std::string& kind, const std::string& content);
  std::optional<std::string> StationFile(const std::string& kind);

  // Calibrations ---------------------------------------------------------------------------
  std::int64_t AddCalibration(const std::string& content_json, const std::string& summary_json);
  std::optional<std::string> CurrentCalibration();

  // Corpus ---------------------------------------------------------------------------------
  /// Fills the corpus with the 34 reference items if it is empty.
  void EnsureReferenceCorpus();
  std::int64_t AddCorpusItem(const std::string& code, const std::string& description);
  std::vector<CorpusItem> Corpus();
  std::optional<CorpusItem> FindItem(const std::string& code);

  // Takes ----------------------------------------------------------------------------------
  std::int64_t AddTake(const Take& take, const std::vector<FrameInfo>& frames);
  std::vector<Take> Takes();
  std::optional<Take> GetTake(std::int64_t id);
  void SetTakeStatus(std::int64_t take_id, const std::string& status);
  std::vector<FrameInfo> Frames(std::int64_t take_id);

  // Per-frame results ----------------------------------------------------------------------
  /// Stores results of many frames in one transaction; a frame stored again replaces its
  /// earlier result (so a resumed run never doubles a row). A non-empty `status_after` sets
  /// the take's status in the same transaction (e.g. "tracked" with its last batch).
  void PutResults(std::int64_t take_id, const std::vector<FrameResult>& results,
                  const std::string& status_after = "");
  /// All stored results of a take, by frame.
  std::vector<FrameResult> Results(std::int64_t take_id);
  std::optional<FrameResult> Result(std::int64_t take_id, int frame_index);
  int ResultCount(std::int64_t take_id);
  /// The frames of a take whose result has any flag set, in order.
  std::vector<int> FlaggedFrames(std::int64_t take_id);

  // Corrections (history, undo) ------------------------------------------------------------
  /// Moves one point of a stored frame result, keeping what it was; returns the correction.
  std::int64_t CorrectPoint(std::int64_t take_id, int frame_index, int point, const double xyz[3]);
  /// Undoes the latest correction not yet undone (of that frame, or of the whole session if
  /// frame_index < 0); returns false if there is none.
  bool UndoLastCorrection(std::int64_t take_id, int frame_index);
  /// Redoes the most recently undone correction; false if none.
  bool RedoCorrection(std::int64_t take_id, int frame_index);
  std::vector<Correction> Corrections(std::int64_t take_id);

  // Validation -----------------------------------------------------------------------------
  void SetValidation(std::int64_t take_id, int frame_index, Validation v, const std::string& reason = "");
  Validation GetValidation(std::int64_t take_id, int frame_index);
  std::optional<std::string> RejectionReason(std::int64_t take_id, int frame_index);

  // Representative frames ------------------------------------------------------------------
  void ProposeRepresentative(std::int64_t item_id, std::int64_t take_id, int frame_index);
  void OverrideRepresentative(std::int64_t item_id, std::int64_t take_id, int frame_index);
  struct Representative {
    std::int64_t take_id = 0;
    int frame_index = 0;
    bool overridden = false;
  };
  std::optional<Representative> GetRepresentative(std::int64_t item_id);

  // Models ---------------------------------------------------------------------------------
  std::int64_t AddModel(const std::string& recipe, const std::string& model_json, const std::string& report_json);
  std::optional<std::string> LatestModel(const std::string& recipe);
  /// (recipe, report JSON) of the latest model of each recipe.
  std::vector<std::pair<std::string, std::string>> LatestModels();

  // Initial labelling of takes --------------------------------------------------------------
  void SetTakeLabels(std::int64_t take_id, const std::vector<MarkerLabel>& labels);
  std::vector<MarkerLabel> TakeLabels(std::int64_t take_id);
  /// What tracking a take again would replace: its stored frame results, the corrections in
  /// force (not undone) and the frames accepted or rejected (all made on those results).
  struct TakeEdits {
    int results = 0, corrections = 0, validations = 0;
  };
  TakeEdits EditsOf(std::int64_t take_id);
  /// Replaces a take's labelling and, if the take is tracked or has results, sets its status
  /// back to "recorded" (so that `session process` tracks it again); with `discard_edits` the
  /// take's corrections (with their history) and validations are deleted too. One
  /// transaction. Returns whether the status was set back.
  bool RelabelTake(std::int64_t take_id, const std::vector<MarkerLabel>& labels,
                   bool discard_edits);

  // Pipeline steps (resume) ----------------------------------------------------------------
  /// Records that a pipeline step finished (info: JSON); call inside the step's transaction.
  void MarkStepDone(const std::string& step, const std::string& info_json = "{}");
  /// The info of a finished step, or nothing if it has not finished.
  std::optional<std::string> StepDone(const std::string& step);
  /// Forgets the finished steps whose name starts with `prefix` ("" = all).
  void ClearSteps(const std::string& prefix);

 private:
  void Migrate();
  bool StepCorrection(std::int64_t take_id, int frame_index, bool undo);
  Database db_;
};

}  // namespace artiface::session
