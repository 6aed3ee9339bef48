// Leave-one-observation-out cross-validation of a recipe.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "model/linear_model.h"

namespace artiface::model {

/// How the parameters of a held-out observation are obtained.
enum class HeldOutMode {
  kMeasure,  ///< by the parameters' definitions, in order (MeasureParameters)
  kInvert,   ///< by least-squares inversion with the first k parameters, for each k
};

struct CrossValidationStep {
  std::string param;
  /// Variance of the held-out reconstructions over the variance of the data, in % (summed
  /// over the focus coordinates): the usual figure of the field, which can exceed the
  /// in-sample one because it does not see the errors.
  double cumulative_pct = 0;
  /// 1 - (mean held-out squared error) / (data variance), in %: the stricter predictive R^2.
  double predictive_pct = 0;
  double cumulative_rms = 0;  ///< RMS of the held-out error over the focus coordinates
};

struct CrossValidation {
  HeldOutMode mode = HeldOutMode::kMeasure;
  int folds = 0;
  std::vector<CrossValidationStep> steps;
};

/// Builds the model N times, each time without one observation, and reconstructs the
/// held-out one. The figures are over the focus coordinates of the full model.
/// `progress` (may be empty) is called with (fold, folds).
CrossValidation LeaveOneOut(const Observations& obs, const Recipe& recipe, HeldOutMode mode,
                            const std::function<void(int, int)>& progress = {});

const char* HeldOutModeName(HeldOutMode mode);

}  // namespace artiface::model
