// A whole synthetic session as the station would hold it after recording: the calibration
// sequence of the face scene's rig, one take per corpus item (synth::WriteSyntheticSession),
// and the session database with the station files, the calibration sequence, the takes and
// each take's initial labelling. Then the comparison of what the pipeline recovered with the
// generator's truth. Used by `artiface demo`, the pipeline tests and the benchmark.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "model/observations.h"
#include "session/store.h"

namespace artiface::pipeline {

struct SyntheticStudyOptions {
  std::filesystem::path dir;       ///< created; must not hold a session already
  std::vector<std::string> items;  ///< corpus ids; empty = the 34 reference items
  int frames_per_item = 16;
  int calibration_frames = 10;
  std::uint64_t seed = 1;
  /// The simulated clicks of each take's labelling: on the three references only (a click a
  /// reference and view, six a take: the tracker finds the other markers from them), or on
  /// every marker visible in a view of the first frame.
  bool click_every_marker = false;
  std::function<void(const std::string& what, int done, int total)> progress;
  /// Markers that fall off during an item's take (synth::Occlusion with `lost`): from
  /// `from_frame` on, the bead is not drawn; lost from frame 0, it is not in the labelling
  /// either. E.g. the splint markers, for a take recorded without the splint.
  struct LostMarker {
    std::string item, marker;
    int from_frame = 0;
  };
  std::vector<LostMarker> lost_markers;
};

struct SyntheticStudy {
  std::filesystem::path db;                      ///< dir/session.db
  std::vector<std::filesystem::path> take_dirs;  ///< one per item, in item order
  std::vector<std::string> items;
};

/// Writes the study. The labelling of each take stands for the researcher's clicks: each
/// reference (or every marker, SyntheticStudyOptions::click_every_marker) visible in a view
/// of the first frame, at its true image position rounded to the nearest pixel (what the
/// tracking tests use too). Nothing else comes from the truth.
SyntheticStudy WriteSyntheticStudy(const SyntheticStudyOptions& options);

/// Recovered minus true, over the representative frames of the items.
struct TruthComparison {
  struct Row {
    std::string name;  ///< a point group (skin, incisor, lips) or a measure
    int compared = 0;  ///< values (points or measures) present in both
    int missing = 0;   ///< true values the pipeline did not recover
    double rms = 0;    ///< mm (3D distance for points)
    double max = 0;
  };
  std::vector<Row> rows;
  /// The lips split (for reading, not judged): the points seen in the images, and the inner
  /// points of items whose lips are closed at the frame (true LipHei 0), which no image
  /// shows (the tracker places them by a default depth).
  std::vector<Row> lip_breakdown;
  int items = 0;
};
/// The generator's true table at the representative frames the pipeline chose (head frame,
/// every point and measure): what a perfect tracking would have given. For comparison only;
/// it is never stored in the session.
/// With `middle_if_none`, an item without a representative frame gets its take's middle frame.
model::Observations TruthAtRepresentativeFrames(session::SessionStore& store,
                                                const SyntheticStudy& study,
                                                bool middle_if_none = false);

TruthComparison CompareWithTruth(session::SessionStore& store, const SyntheticStudy& study);
/// The stated tolerance (mm, RMS over the items' representative frames) of a comparison row:
/// 0.3 for skin points and the measures, 0.5 for the incisor and the lip points.
double ComparisonTolerance(const std::string& row_name);

/// Identity over every stored frame of every take (not only the representative ones): each
/// recovered marker point (skin, references) against the generator's truth at that frame,
/// head frame. A point farther than `wrong_mm` from its truth is counted as a wrong identity:
/// beads are at least about 8 mm apart, a measure error is a fraction of a millimetre.
struct IdentityCheck {
  int takes = 0, frames = 0;
  int points = 0;           ///< recovered marker points compared
  int wrong = 0;            ///< of them, farther than wrong_mm from the truth
  double worst_mm = 0;      ///< the largest error
  std::string worst_where;  ///< "item frame N point" of the largest error
};
IdentityCheck CheckIdentities(session::SessionStore& store, const SyntheticStudy& study,
                              double wrong_mm = 3.0);

}  // namespace artiface::pipeline
