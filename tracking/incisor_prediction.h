// The lower incisor without the splint: predicted from the skin beads of a frame by the model
// core's group predictor (model/group_predictor.h), fitted on a session recorded with the
// splint (`artiface model predict-group --from skin --to incisor`). A predicted incisor is
// marked as such in the frame's record (IncisorSource), never passed off as measured.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/group_predictor.h"
#include "tracking/layout.h"
#include "tracking/track_take.h"

namespace artiface::tracking {

/// A group predictor bound to a bead layout: each of its input points is a marker of the
/// layout, its output the incisor.
struct IncisorPredictor {
  model::GroupPredictor predictor;
  std::string source;               ///< the predictor's file, for messages
  std::vector<std::string> points;  ///< the table's point names its coordinates index
  /// Per input point (in the order of `predictor.input_coords`, one per 3 coordinates), the
  /// index of its marker in the layout.
  std::vector<int> input_markers;
};

/// Binds `predictor` (coordinates indexing a table whose points are `point_names`: axis a of
/// point p is coordinate 3 p + a, docs/formats.md) to `layout`. The table's point names are
/// the layout's marker names (skin01..skin32, ref1..ref3: docs/formats.md, station naming).
/// Throws InputError naming `source` when the predictor is not 3-D, its output is not the
/// point `incisor`, one of its input points is not a skin or reference marker of the layout
/// (naming the point), or its sizes do not agree.
IncisorPredictor BindIncisorPredictor(const model::GroupPredictor& predictor,
                                      const std::vector<std::string>& point_names,
                                      const TrackingLayout& layout, const std::string& source);

/// The incisor (head frame, mm) the predictor gives from a record's markers, whatever the
/// splint gave; empty when the frame has no head frame or an input marker has no 3D position.
std::optional<Eigen::Vector3d> PredictIncisor(const IncisorPredictor& predictor,
                                              const FrameRecord& record);

/// Fills the incisor, JawHei and JawAdv of a frame that has a head frame but no jaw pose (no
/// splint, or the splint lost) from the predictor, and sets its `incisor_source` to
/// kPredicted. A frame with the splint's incisor is left as it is. Returns true if it filled.
bool FillPredictedIncisor(const IncisorPredictor& predictor, FrameRecord& record);

}  // namespace artiface::tracking
