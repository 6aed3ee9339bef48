#include "model/nomogram.h"

#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>

#include "util/error.h"

namespace artiface::model {

std::vector<Projection> ProjectionsFor(int dim) {
  if (dim == 3) return {{"front", 1, 2}, {"profile", 0, 2}};
  return {{"plane", 0, 1}};
}

std::vector<Nomogram> Nomograms(const LinearModel& model, double lo, double hi, int count) {
  ARTIFACE_CHECK(count >= 2 && hi > lo);
  std::vector<Nomogram> out;
  for (int q = 0; q < model.num_params(); ++q) {
    Nomogram nm;
    nm.param = model.params[static_cast<size_t>(q)].name;
    for (int k = 0; k < count; ++k) {
      const double v = lo + (hi - lo) * k / (count - 1);
      Eigen::VectorXd p = Eigen::VectorXd::Zero(model.num_params());
      p(q) = v * model.params[static_cast<size_t>(q)].sd;
      nm.values.push_back(v);
      nm.configurations.push_back(model.Synthesize(p));
    }
    out.push_back(std::move(nm));
  }
  return out;
}

std::vector<Eigen::Vector2d> EllipseOutline(const Eigen::Matrix2d& cov, const Eigen::Vector2d& c,
                                            double k, int segments) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  const Eigen::Vector2d radii = es.eigenvalues().cwiseMax(0.0).cwiseSqrt() * k;
  std::vector<Eigen::Vector2d> pts;
  for (int s = 0; s <= segments; ++s) {
    const double t = 2 * std::numbers::pi * s / segments;
    pts.push_back(c + es.eigenvectors() * Eigen::Vector2d(radii(0) * std::cos(t), radii(1) * std::sin(t)));
  }
  return pts;
}

Eigen::Matrix2d ProjectedCovariance(const LinearModel& model, int point, const Projection& proj,
                                    bool residual) {
  const Eigen::MatrixXd& cov = residual ? model.point_cov_residual : model.point_cov_data;
  const int d = model.dim;
  auto at = [&](int a, int b) { return cov(point, a * d + b); };
  Eigen::Matrix2d c;
  c << at(proj.horizontal, proj.horizontal), at(proj.horizontal, proj.vertical),
      at(proj.vertical, proj.horizontal), at(proj.vertical, proj.vertical);
  return c;
}

}  // namespace artiface::model
