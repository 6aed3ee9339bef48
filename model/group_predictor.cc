#include "model/group_predictor.h"

#include <cmath>

#include <Eigen/SVD>

#include "util/error.h"

namespace artiface::model {
namespace {

struct Centred {
  Eigen::MatrixXd x, y;
  Eigen::RowVectorXd x_mean, y_mean;
};

Centred Centre(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
  Centred c;
  c.x_mean = x.colwise().mean();
  c.y_mean = y.colwise().mean();
  c.x = x.rowwise() - c.x_mean;
  c.y = y.rowwise() - c.y_mean;
  return c;
}

std::vector<double> LambdaGrid(double smax2) {
  std::vector<double> grid;
  for (int k = 0; k <= 60; ++k) grid.push_back(smax2 * std::pow(10.0, -9.0 + 11.0 * k / 60.0));
  return grid;
}

// Leave-one-out mean squared error per output entry of ridge regression for each lambda,
// from one SVD (the closed form e_i = (y_i - yhat_i) / (1 - h_ii), intercept included).
std::vector<double> LooCurve(const Centred& c, const std::vector<double>& lambdas) {
  const Eigen::Index n = c.x.rows();
  Eigen::BDCSVD<Eigen::MatrixXd> svd(c.x, Eigen::ComputeThinU);
  const Eigen::VectorXd s2 = svd.singularValues().cwiseAbs2();
  const Eigen::MatrixXd& u = svd.matrixU();
  const Eigen::MatrixXd uty = u.transpose() * c.y;
  const Eigen::MatrixXd u2 = u.cwiseAbs2();
  std::vector<double> mse;
  for (double lambda : lambdas) {
    const Eigen::VectorXd d = s2.array() / (s2.array() + lambda);
    const Eigen::MatrixXd yhat = u * (d.asDiagonal() * uty);
    const Eigen::VectorXd h = (u2 * d).array() + 1.0 / static_cast<double>(n);
    double ss = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double denom = 1.0 - h(i);
      const double scale = denom > 1e-12 ? 1.0 / denom : 1e12;
      ss += ((c.y.row(i) - yhat.row(i)) * scale).squaredNorm();
    }
    mse.push_back(ss / static_cast<double>(n * c.y.cols()));
  }
  return mse;
}

Eigen::MatrixXd RidgeWeights(const Centred& c, double lambda) {
  Eigen::BDCSVD<Eigen::MatrixXd> svd(c.x, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd s = svd.singularValues();
  const Eigen::VectorXd f = s.array() / (s.array().square() + lambda);
  // W (inputs x outputs) = V diag(f) U^T Y; returned transposed.
  return (svd.matrixV() * f.asDiagonal() * (svd.matrixU().transpose() * c.y)).transpose();
}

size_t ArgMin(const std::vector<double>& v) {
  size_t best = 0;
  for (size_t k = 1; k < v.size(); ++k)
    if (v[k] < v[best]) best = k;
  return best;
}

std::vector<int> Coords(const std::vector<int>& points, int dim) {
  std::vector<int> c;
  for (int p : points)
    for (int a = 0; a < dim; ++a) c.push_back(p * dim + a);
  return c;
}

}  // namespace

GroupPredictor FitGroupPredictor(const Observations& obs, const std::vector<int>& from_points,
                                 const std::vector<int>& to_points, const std::string& from_name,
                                 const std::string& to_name) {
  GroupPredictor gp;
  gp.from_group = from_name;
  gp.to_group = to_name;
  gp.dim = obs.dim;
  gp.input_coords = Coords(from_points, obs.dim);
  gp.output_coords = Coords(to_points, obs.dim);
  if (gp.input_coords.empty() || gp.output_coords.empty())
    throw InputError("predict-group: empty group '" + (gp.input_coords.empty() ? from_name : to_name) + "'");
  std::vector<int> rows;
  for (int i = 0; i < obs.num_observations(); ++i) {
    bool ok = true;
    for (int c : gp.input_coords) ok = ok && std::isfinite(obs.coords(i, c));
    for (int c : gp.output_coords) ok = ok && std::isfinite(obs.coords(i, c));
    if (ok) rows.push_back(i);
  }
  gp.observations = static_cast<int>(rows.size());
  gp.dropped = obs.num_observations() - gp.observations;
  const int n = gp.observations;
  if (n < 4)
    throw InputError("predict-group: " + std::to_string(n) + " complete observations of '" + from_name +
                     "' and '" + to_name + "' in " + obs.source_name + "; at least 4 are needed");
  const auto p = static_cast<Eigen::Index>(gp.input_coords.size());
  const auto o = static_cast<Eigen::Index>(gp.output_coords.size());
  Eigen::MatrixXd x(n, p), y(n, o);
  for (int t = 0; t < n; ++t) {
    for (Eigen::Index k = 0; k < p; ++k) x(t, k) = obs.coords(rows[static_cast<size_t>(t)], gp.input_coords[static_cast<size_t>(k)]);
    for (Eigen::Index k = 0; k < o; ++k) y(t, k) = obs.coords(rows[static_cast<size_t>(t)], gp.output_coords[static_cast<size_t>(k)]);
  }
  const Centred c = Centre(x, y);
  Eigen::BDCSVD<Eigen::MatrixXd> svd0(c.x);
  const double smax = svd0.singularValues()(0);
  if (!(smax > 0)) throw InputError("predict-group: group '" + from_name + "' does not vary");
  const std::vector<double> grid = LambdaGrid(smax * smax);
  const std::vector<double> curve = LooCurve(c, grid);
  const size_t best = ArgMin(curve);
  gp.lambda = grid[best];
  gp.loo_rms = std::sqrt(curve[best]);
  for (size_t k = 0; k < grid.size(); ++k) gp.curve.emplace_back(grid[k], std::sqrt(curve[k]));
  gp.weights = RidgeWeights(c, gp.lambda);
  gp.input_mean = c.x_mean.transpose();
  gp.output_mean = c.y_mean.transpose();

  // Leave-one-out errors at the chosen lambda (per point), the nested estimate and the
  // baseline of predicting the mean.
  double nested_ss = 0, base_ss = 0, point_dist = 0;
  for (int i = 0; i < n; ++i) {
    Eigen::MatrixXd xi(n - 1, p), yi(n - 1, o);
    for (int t = 0, u = 0; t < n; ++t) {
      if (t == i) continue;
      xi.row(u) = x.row(t);
      yi.row(u) = y.row(t);
      ++u;
    }
    const Centred ci = Centre(xi, yi);
    const std::vector<double> curve_i = LooCurve(ci, grid);
    const double lambda_i = grid[ArgMin(curve_i)];
    const Eigen::RowVectorXd pred_nested =
        ci.y_mean + (x.row(i) - ci.x_mean) * RidgeWeights(ci, lambda_i).transpose();
    nested_ss += (y.row(i) - pred_nested).squaredNorm();
    const Eigen::RowVectorXd pred_fixed =
        ci.y_mean + (x.row(i) - ci.x_mean) * RidgeWeights(ci, gp.lambda).transpose();
    for (Eigen::Index k = 0; k + gp.dim <= o; k += gp.dim)
      point_dist += (y.row(i).segment(k, gp.dim) - pred_fixed.segment(k, gp.dim)).norm();
    base_ss += (y.row(i) - ci.y_mean).squaredNorm();
  }
  gp.nested_loo_rms = std::sqrt(nested_ss / static_cast<double>(n * o));
  gp.baseline_rms = std::sqrt(base_ss / static_cast<double>(n * o));
  gp.loo_rms_point = point_dist / static_cast<double>(n * (o / gp.dim));
  return gp;
}

Eigen::VectorXd PredictGroup(const GroupPredictor& gp, const Eigen::VectorXd& x) {
  Eigen::VectorXd in(static_cast<Eigen::Index>(gp.input_coords.size()));
  for (size_t k = 0; k < gp.input_coords.size(); ++k) {
    const int c = gp.input_coords[k];
    if (c >= x.size() || !std::isfinite(x(c)))
      throw InputError("predict-group: input coordinate " + std::to_string(c) + " of group '" +
                       gp.from_group + "' is missing");
    in(static_cast<Eigen::Index>(k)) = x(c);
  }
  return gp.output_mean + gp.weights * (in - gp.input_mean);
}

}  // namespace artiface::model
