// From a session's stored per-frame results to the articulation table the models are
// built from: propose each item's representative frame, then gather those frames.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "model/observations.h"
#include "pipeline/job.h"
#include "session/store.h"

namespace artiface::pipeline {

/// Bits of FrameResult::flags (docs/session.md).
enum FrameFlags : std::int64_t {
  kFlagMarkerMissing = 1,  ///< at least one marker hidden or lost (its points are NaN)
  kFlagUnusable = 2,       ///< no face, lost lock, wrong chroma key: nothing measured
};

/// The order of points and measures in a session's frame results, kept in the session as
/// the station file "result_layout" (JSON {"points": [...], "measures": [...]}).
struct ResultLayout {
  std::vector<std::string> points;
  std::vector<std::string> measures;
};
void PutResultLayout(session::SessionStore& store, const ResultLayout& layout);
/// Throws InputError if the session has no result layout yet (nothing tracked).
ResultLayout GetResultLayout(session::SessionStore& store);

/// For every corpus item with tracked takes, proposes the centre of the steadiest window of
/// `window` usable frames (not rejected, not unusable) over its takes; an item whose
/// representative the researcher chose is left alone. Returns the items with no proposal.
std::vector<std::string> ProposeRepresentativeFrames(session::SessionStore& store, int window,
                                                     const JobContext& job = {});

/// A string field of a frame's quality record (FrameResult::quality_json), e.g.
/// "incisor_source" or "lips_inner_depth"; "" when it has none or does not parse.
std::string QualityString(const std::string& quality_json, const std::string& key);

struct AssembledTable {
  model::Observations obs;           ///< one row per item: its representative frame
  std::vector<std::string> skipped;  ///< "code: reason" for items left out
  std::vector<std::string> notes;    ///< what was filled in, and from what
};

/// The depth (x) of the inner lip points where no image shows it, from the speaker's own
/// frames that do. Over every frame of the session whose quality record says
/// "lips_inner_depth": "measured" (the opening's front edge seen in the profile), the inner
/// midline points' depth behind the outer ones, x(lip05) - x(lip20) and x(lip13) - x(lip27),
/// is fitted as a line of x(lip05) (resp. x(lip13)): at least 6 frames and 0.5 mm of spread,
/// else their mean (at least 3 frames), else nothing is changed. In each row of `rows` whose
/// `depth_seen` is false, lip20 (lip27) is moved to that depth, and the other upper (lower)
/// inner points' depth is scaled about the commissures' the same way (the tracker's rule,
/// docs/tracking.md). Returns a note saying what was done, or nothing.
std::optional<std::string> FillUnseenInnerLipDepth(session::SessionStore& store,
                                                   const ResultLayout& layout,
                                                   std::vector<std::vector<double>>& rows,
                                                   const std::vector<bool>& depth_seen);

/// Gathers the representative frame of each item (id and label: the item's code).
AssembledTable AssembleTable(session::SessionStore& store);

/// Fills `obs.coords` and `obs.measures` from one row of points (3 per point of `layout`)
/// and one row of measures per observation.
void FillObservationRows(const ResultLayout& layout,
                         const std::vector<std::vector<double>>& point_rows,
                         const std::vector<std::vector<double>>& measure_rows,
                         model::Observations& obs);

}  // namespace artiface::pipeline
