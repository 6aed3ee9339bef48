// `artiface session process`: the whole session from video to models, step by step:
// check the inputs, calibrate from the session's calibration sequence, track every take
// (in parallel), propose the representative frames, assemble the articulation table, build
// the AV and MS models and store them with their reports. Every step records its
// completion in the session in the same transaction as its results, so a run that was
// killed or cancelled resumes where it stopped and never doubles or loses a row
// (docs/session.md, "Processing").
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "pipeline/job.h"
#include "pipeline/track_take_adapter.h"

namespace artiface::pipeline {

struct ProcessOptions {
  int jobs = 0;          ///< takes tracked at once; 0 = the machine's cores
  int batch_frames = 8;  ///< frames stored per transaction
  int window = 5;        ///< frames of the steadiest stretch (representative frames)
  /// Tests only: caps the writer connection's database size (PRAGMA max_page_count) to
  /// simulate a full disk; 0 = no cap.
  int max_page_count = 0;
  /// Tests only: tracks one take in place of the tracking adapter (TrackTake); empty = the
  /// adapter. Lets a test check the steps after tracking on known per-frame results.
  std::function<TakeTrackingSummary(
      const TakeTrackingInput&, int,
      const std::function<void(std::vector<session::FrameResult>&&, bool)>&, const JobContext&)>
      track_take;
};

struct ProcessReport {
  std::vector<std::string> done;     ///< steps run in this call, with what they did
  std::vector<std::string> skipped;  ///< steps found finished already
  int takes_tracked = 0;             ///< in this call
  int frames_tracked = 0;            ///< in this call
  int frames_with_head = 0, frames_with_jaw = 0, frames_with_lips = 0;  ///< in this call
  /// In this call: frames without the splint's jaw pose whose incisor, JawHei and JawAdv the
  /// station's incisor predictor gave (station file "incisor_predictor").
  int frames_with_predicted_incisor = 0;
  double seconds_decoding = 0, seconds_tracking = 0;  ///< summed over the workers
  /// Summed over the workers: time waiting for a decoded frame (TakeTrackingSummary).
  double seconds_waiting = 0;
  std::vector<std::string>
      missing;                      ///< what the table lacks, e.g. "lip01..lip30: lips not tracked"
  std::vector<std::string> models;  ///< "av: built" or "ms: not built: reason"
};

/// Processes the session database `db_path`. Throws InputError with a message naming the
/// file, take or frame for: a missing database, a corrupt one (it is not modified), a
/// missing station file or calibration, an incisor predictor that does not bind to the bead
/// layout (before any work), a take whose video is missing or changed since it
/// was added, a session none of whose takes has a labelling (a take without
/// its own is tracked from the references' clicks of the nearest labelled take), a full disk (what
/// was committed stays; the file stays readable), and Cancelled if `job` is cancelled.
ProcessReport ProcessSession(const std::string& db_path, const ProcessOptions& options,
                             const JobContext& job = {});

}  // namespace artiface::pipeline
