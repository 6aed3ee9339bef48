// A regularised linear predictor of one point group from another (for instance the lower
// incisor from the skin points), with the ridge parameter chosen by leave-one-out
// cross-validation. With 34 observations of 96 skin coordinates, plain least squares is
// underdetermined; ridge regression keeps it stable.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/observations.h"

namespace artiface::model {

struct GroupPredictor {
  std::string from_group, to_group;
  std::vector<int> input_coords, output_coords;
  Eigen::VectorXd input_mean, output_mean;
  Eigen::MatrixXd weights;          ///< outputs x inputs: y = output_mean + W (x - input_mean)
  double lambda = 0;                ///< the chosen ridge parameter
  double loo_rms = 0;               ///< leave-one-out RMS per output coordinate at lambda
  double loo_rms_point = 0;         ///< leave-one-out mean Euclidean error per output point
  double nested_loo_rms = 0;        ///< held-out RMS with lambda chosen without the held-out row
  double baseline_rms = 0;          ///< leave-one-out RMS of predicting the mean
  std::vector<std::pair<double, double>> curve;  ///< (lambda, leave-one-out RMS)
  int observations = 0;             ///< complete observations used
  int dropped = 0;                  ///< observations dropped for a missing coordinate
  int dim = 3;
};

/// Fits the predictor of the points `to_points` from `from_points` (0-based indices).
/// Observations with any missing input or output coordinate are dropped (and counted).
/// Throws InputError when fewer than 4 complete observations remain.
GroupPredictor FitGroupPredictor(const Observations& obs, const std::vector<int>& from_points,
                                 const std::vector<int>& to_points, const std::string& from_name,
                                 const std::string& to_name);

/// Predicts the output coordinates from a full coordinate row. Throws InputError if an
/// input coordinate is missing.
Eigen::VectorXd PredictGroup(const GroupPredictor& predictor, const Eigen::VectorXd& x);

}  // namespace artiface::model
