#include "pipeline/station.h"

#include "calib/rig_io.h"
#include "formats/model_io.h"
#include "tracking/incisor_prediction.h"
#include "tracking/layout.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::pipeline {

void CheckIncisorPredictor(const std::string& predictor_json, const std::string& predictor_source,
                           const std::string& layout_json, const std::string& layout_source) {
  const tracking::TrackingLayout layout =
      tracking::TrackingLayoutFromJson(layout_json, layout_source);
  const formats::GroupPredictorFile file =
      formats::ParseGroupPredictorFile(predictor_json, predictor_source);
  try {
    tracking::BindIncisorPredictor(file.predictor, file.point_names, layout, predictor_source);
  } catch (const InputError& e) {
    throw InputError(std::string(e.what()) + " (bead layout: " + layout_source + ")");
  }
}

std::vector<std::string> SetStationFiles(session::SessionStore& s, const std::string& db_name,
                                         const StationFileUpdate& u) {
  if (!u.rig && !u.bead_layout && !u.incisor_predictor)
    throw InputError(db_name + ": no station file to store");
  // Everything is read and checked before the transaction: an error stores nothing.
  std::string rig_text, layout_text, predictor_text;
  if (u.rig) {
    rig_text = ReadFile(*u.rig);
    calib::ParseRig(rig_text, u.rig->string());
  }
  if (u.bead_layout) {
    layout_text = ReadFile(*u.bead_layout);
    tracking::TrackingLayoutFromJson(layout_text, u.bead_layout->string());
  }
  // The predictor and the layout it will be used with.
  const std::optional<std::string> stored_layout = s.StationFile("bead_layout");
  const std::string layout_source =
      u.bead_layout ? u.bead_layout->string() : db_name + ": station file 'bead_layout'";
  if (u.incisor_predictor) {
    predictor_text = ReadFile(*u.incisor_predictor);
    if (!u.bead_layout && !stored_layout)
      throw InputError(u.incisor_predictor->string() +
                       ": the session has no bead layout to check the incisor predictor "
                       "against; give the bead layout first (or with it)");
    CheckIncisorPredictor(predictor_text, u.incisor_predictor->string(),
                          u.bead_layout ? layout_text : *stored_layout, layout_source);
  } else if (u.bead_layout) {
    if (const auto stored = s.StationFile("incisor_predictor")) {
      try {
        CheckIncisorPredictor(*stored, db_name + ": station file 'incisor_predictor'", layout_text,
                              layout_source);
      } catch (const InputError& e) {
        throw InputError(std::string(e.what()) +
                         "; the session's incisor predictor does not fit this bead layout: give "
                         "a predictor for it with the layout; nothing was stored");
      }
    }
  }
  std::vector<std::string> stored;
  session::Transaction t(s.db());
  if (u.rig) {
    s.PutStationFile("rig", rig_text);
    stored.push_back("rig");
  }
  if (u.bead_layout) {
    s.PutStationFile("bead_layout", layout_text);
    stored.push_back("bead_layout");
  }
  if (u.incisor_predictor) {
    s.PutStationFile("incisor_predictor", predictor_text);
    stored.push_back("incisor_predictor");
  }
  t.Commit();
  return stored;
}

}  // namespace artiface::pipeline
