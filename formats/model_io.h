// Model files (JSON, docs/formats.md): everything a linear model needs to synthesise
// configurations, measure or invert the parameters of new data, and report its figures.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "model/group_predictor.h"
#include "model/linear_model.h"

namespace artiface::formats {

/// The model as JSON text (format "artiface-model", version 1).
std::string FormatModel(const model::LinearModel& m);
/// Writes a model file atomically (complete or absent).
void SaveModel(const model::LinearModel& m, const std::filesystem::path& path);
/// Reads a model file. Throws InputError naming the file and the field at fault.
model::LinearModel LoadModel(const std::filesystem::path& path);
model::LinearModel ParseModel(const std::string& text, const std::string& source);

/// Group predictors (format "artiface-group-predictor", version 1).
std::string FormatGroupPredictor(const model::GroupPredictor& gp,
                                 const std::vector<std::string>& point_names);
model::GroupPredictor ParseGroupPredictor(const std::string& text, const std::string& source);
/// A group predictor with the point names of the table it was fitted on (`points`): its
/// coordinates index that table, axis a of point p being coordinate dim * p + a.
struct GroupPredictorFile {
  model::GroupPredictor predictor;
  std::vector<std::string> point_names;  ///< empty if the file lists none
};
GroupPredictorFile ParseGroupPredictorFile(const std::string& text, const std::string& source);
/// Reads a group predictor file. Throws InputError naming the file and the field at fault.
GroupPredictorFile LoadGroupPredictor(const std::filesystem::path& path);

}  // namespace artiface::formats
