// Reports of models as text a person reads (table), or a program reads (csv, json).
#pragma once

#include <string>

#include "model/group_predictor.h"
#include "model/linear_model.h"
#include "model/transform.h"
#include "model/validation.h"

namespace artiface::report {

enum class Format { kTable, kCsv, kJson };
/// "table", "csv" or "json"; throws InputError otherwise.
Format ParseFormat(const std::string& name);

/// The model's Table 1: per parameter, variance explained, cumulated, and cumulative RMS
/// (per coordinate and per point); with kTable and kJson also the parameter correlations.
/// CSV columns: step, variance_pct, cumulative_pct, cumulative_rms, cumulative_rms_point.
std::string ModelReport(const model::LinearModel& m, Format f);

/// Cross-validation figures. CSV columns: step, cumulative_pct, cumulative_rms, predictive_pct.
std::string CrossValidationReport(const model::LinearModel& full, const model::CrossValidation& cv,
                                  Format f);

/// The transform between two parameter sets, the correlations and the RMS through it.
std::string TransformReport(const model::ParameterTransform& t, const std::string& unit, Format f);

/// A group predictor's figures.
std::string GroupPredictorReport(const model::GroupPredictor& gp, const std::string& unit, Format f);

}  // namespace artiface::report
