// A linear articulatory model: x = mean + coef * p, with p the control parameters, each
// defined by one step of a recipe so that it can be measured on new data.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/observations.h"
#include "model/recipe.h"

namespace artiface::model {

/// How one control parameter is computed from an observation, in the order of the recipe.
/// With r the current residual (observation minus mean minus the contributions of the
/// earlier parameters): raw = definition(r), p = (raw - offset) / scale.
struct ParameterDef {
  std::string name;
  int step = 0;                       ///< index of the defining step in the recipe
  StepSpec::Kind kind = StepSpec::Kind::kPca;

  // kPca: raw = least-squares score of r (or, for Source::kOriginal, of x - mean) on the
  // unit loading vector over loading_coords (missing coordinates skipped).
  Source source = Source::kResidual;
  int component = 1;
  std::vector<int> loading_coords;
  Eigen::VectorXd loadings;
  double eigenvalue = 0;              ///< variance of the component (1/N), before scaling

  // kMeasure: raw = measure - (intercept + decorrelate_coef . p[decorrelate_params]).
  std::string measure;
  std::vector<int> decorrelate_params;
  Eigen::VectorXd decorrelate_coef;
  double intercept = 0;

  // kCoordinate, kMeanCoordinate: the mean of the coordinates `coords` of (r + mean).
  // kAngle: coords = {ax, ay, bx, by}; raw = atan2(by - ay, bx - ax) unwrapped around
  // reference_angle (radians).
  std::vector<int> coords;
  double reference_angle = 0;

  double offset = 0;
  double scale = 1;
  double sd = 1;                      ///< standard deviation of p on the training data
  std::vector<int> target_coords;     ///< coordinates regressed on p (empty: all)
};

/// Figures of one parameter's step, in-sample, over the focus coordinates.
struct StepFigures {
  std::string param;
  double variance_pct = 0;            ///< variance of this parameter's contribution / total
  double cumulative_pct = 0;          ///< running sum of variance_pct
  double cumulative_rms = 0;          ///< RMS over focus coordinates of data - reconstruction
  double cumulative_rms_point = 0;    ///< mean Euclidean distance per focus point
};

struct LinearModel {
  std::string recipe_name;
  std::string unit;                   ///< unit of the coordinates ("mm", "cm", or "")
  std::vector<std::string> point_names;
  int dim = 3;
  std::map<std::string, std::vector<int>> groups;  ///< point indices
  std::string focus;                  ///< focus group ("" = all points)
  std::vector<int> focus_coords;

  Eigen::VectorXd mean;               ///< M coordinates; NaN where never observed
  Eigen::MatrixXd coef;               ///< M x Q
  std::vector<ParameterDef> params;
  std::vector<std::string> measure_names;  ///< measures the definitions read

  // Training summary.
  std::vector<std::string> train_ids;
  Eigen::MatrixXd train_params;       ///< N x Q, the parameters of the training data
  double total_variance = 0;          ///< sum of the focus coordinates' variances (1/N)
  double initial_rms = 0;             ///< RMS of data - mean over the focus coordinates
  std::vector<StepFigures> figures;   ///< one per parameter
  /// Per point, the covariance (dim x dim, row-major) of the data and of the final residual.
  Eigen::MatrixXd point_cov_data, point_cov_residual;

  int num_params() const { return static_cast<int>(params.size()); }
  int num_coords() const { return static_cast<int>(mean.size()); }
  int num_points() const { return static_cast<int>(point_names.size()); }
  int ParamIndex(const std::string& name) const;

  /// x = mean + coef * p (p may have fewer entries than parameters: the first ones).
  Eigen::VectorXd Synthesize(const Eigen::VectorXd& p) const;
};

/// The point groups of a recipe resolved against a table (with the table's own groups and
/// "all"). Throws InputError for a group that names unknown points or matches none.
std::map<std::string, std::vector<int>> ResolveGroups(const Recipe& recipe, const Observations& obs);

/// Builds a model by the recipe. Throws InputError for data or recipes that cannot give a
/// model (unknown group or measure, too few observations, zero variance, ...), naming the
/// step, parameter, observation or column.
LinearModel BuildModel(const Observations& obs, const Recipe& recipe);

/// Measures the parameters of one observation by the definitions, in order (what the
/// recipe does on the training data). `x` has num_coords() entries (NaN = missing);
/// `measures` holds the values of model.measure_names for this observation (NaN = missing).
/// A parameter whose definition cannot be evaluated (its measure or points are missing) is
/// estimated by least squares of the current residual on its coefficients.
Eigen::VectorXd MeasureParameters(const LinearModel& model, const Eigen::VectorXd& x,
                                  const Eigen::VectorXd& measures);

/// The measures of row `row` of `obs` in the order of model.measure_names.
Eigen::VectorXd MeasuresFor(const LinearModel& model, const Observations& obs, int row);

/// Inversion: the parameters that reconstruct x best in the least-squares sense over the
/// available coordinates (of `use_coords`, or all). Precomputes what it can for speed.
class Inverter {
 public:
  /// Uses the first `num_params` parameters (-1: all) and the coordinates `use_coords`
  /// (empty: every coordinate where the model's mean is defined).
  explicit Inverter(const LinearModel& model, int num_params = -1,
                    std::vector<int> use_coords = {});

  /// Parameters of x. Missing coordinates are skipped; throws InputError if fewer
  /// coordinates than parameters are available.
  Eigen::VectorXd Solve(const Eigen::VectorXd& x) const;
  /// RMS of the reconstruction over the coordinates used.
  double ResidualRms(const Eigen::VectorXd& x, const Eigen::VectorXd& p) const;

 private:
  const LinearModel* model_;
  int q_;
  std::vector<int> coords_;
  Eigen::MatrixXd a_;         // used coords x q
  Eigen::VectorXd mean_;      // used coords
  Eigen::MatrixXd pinv_;      // q x used coords, for complete data
};

/// Figures of a sequence of parameter values applied to data (in-sample or held out).
/// params is N x Q (the parameters of each observation).
std::vector<StepFigures> ComputeFigures(const LinearModel& model, const Eigen::MatrixXd& coords,
                                        const Eigen::MatrixXd& params);

/// Pearson correlations between the columns of a and b (rows with NaN skipped pairwise).
Eigen::MatrixXd Correlations(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

}  // namespace artiface::model
