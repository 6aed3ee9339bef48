// The station files of a session as `artiface session set-station` and Artiface Studio store
// them: the rig (view regions), the bead layout and the incisor predictor. Each file is
// checked before anything is stored, and the incisor predictor is bound to the bead layout it
// will be used with (the one given with it, else the session's), so that `session process`
// does not find out later; on any error nothing is stored.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "session/store.h"

namespace artiface::pipeline {

/// The files to store; an empty one is left as the session has it.
struct StationFileUpdate {
  std::optional<std::filesystem::path> rig;          ///< station file "rig" (docs/calibration.md)
  std::optional<std::filesystem::path> bead_layout;  ///< "bead_layout" (docs/geometry.md)
  /// "incisor_predictor": a group predictor file (`artiface model predict-group --from skin
  /// --to incisor`, docs/formats.md) fitted on a session recorded with the splint.
  std::optional<std::filesystem::path> incisor_predictor;
};

/// Checks and stores the files in one transaction; returns the kinds stored, in the order
/// rig, bead_layout, incisor_predictor. Throws InputError naming the file and the reason (and
/// stores nothing) when: a file cannot be read, the rig or the bead layout does not parse, the
/// predictor does not parse or does not bind to the bead layout (given, else the session's;
/// tracking::BindIncisorPredictor's reasons, e.g. an input point that is not a marker of the
/// layout), there is no bead layout to bind it to, or a new bead layout does not bind the
/// session's stored predictor. `db_name` names the session in messages.
std::vector<std::string> SetStationFiles(session::SessionStore& store, const std::string& db_name,
                                         const StationFileUpdate& update);

/// Checks that a predictor's text (`predictor_source` names it) parses and binds to the bead
/// layout `layout_json` (`layout_source`); throws InputError naming both otherwise.
void CheckIncisorPredictor(const std::string& predictor_json, const std::string& predictor_source,
                           const std::string& layout_json, const std::string& layout_source);

}  // namespace artiface::pipeline
