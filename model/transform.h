// The linear relation between two parameter sets fitted on the same observations
// (for instance the MS model's parameters to the AV model's).
#pragma once

#include <string>
#include <vector>

#include "model/linear_model.h"

namespace artiface::model {

struct ParameterTransform {
  std::vector<std::string> from_params, to_params;
  Eigen::MatrixXd matrix;        ///< to x from: p_to = matrix * p_from + offset
  Eigen::VectorXd offset;
  Eigen::MatrixXd correlations;  ///< from x to, Pearson
  int observations = 0;
  double rms_from = 0;           ///< RMS of `from` reconstructing the data (to's focus)
  double rms_to = 0;             ///< RMS of `to` reconstructing the data
  double rms_through = 0;        ///< RMS of `to` driven by transformed `from` parameters
};

/// Fits p_to = T p_from + c by least squares over the observations both models were
/// trained on (matched by id), and measures the reconstruction of `obs` through it.
/// Throws InputError if the models share fewer observations than from's parameters + 1.
ParameterTransform FitTransform(const LinearModel& from, const LinearModel& to, const Observations& obs);

}  // namespace artiface::model
