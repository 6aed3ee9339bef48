// Planted structure: data generated from a known mean, basis and parameters.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/QR>

#include "model/linear_model.h"
#include "model/nomogram.h"

namespace artiface::model {
namespace {

// n x k matrix with centred, mutually orthogonal columns of unit variance (1/n).
Eigen::MatrixXd OrthogonalFactors(int n, int k, std::mt19937& rng) {
  std::normal_distribution<double> g;
  Eigen::MatrixXd a(n, k + 1);
  for (int i = 0; i < n; ++i) {
    a(i, 0) = 1.0;
    for (int c = 1; c <= k; ++c) a(i, c) = g(rng);
  }
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(n, k + 1);
  return q.rightCols(k) * std::sqrt(static_cast<double>(n));  // orthogonal to the constant
}

struct Planted {
  Observations obs;
  Eigen::VectorXd mean;
  Eigen::MatrixXd basis;   // M x K
  Eigen::MatrixXd factors; // N x K
};

// Three groups of 3D points: "a" (4 points) moves with factor 0 only; "b" (6 points) with
// factors 1 and 2 (orthogonal patterns of distinct sizes); "c" (5 points) with factor 3;
// every group also follows factor 0 a little. Measures m0..m3 equal the factors.
Planted MakePlanted(int n, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  Planted p;
  const int na = 4, nb = 6, nc = 5, np = na + nb + nc, m = 3 * np, k = 4;
  p.factors = OrthogonalFactors(n, k, rng);
  p.mean.resize(m);
  for (int c = 0; c < m; ++c) p.mean(c) = 10 * g(rng);
  p.basis = Eigen::MatrixXd::Zero(m, k);
  for (int c = 0; c < m; ++c) p.basis(c, 0) = (c < 3 * na ? 2.0 : 0.3) * g(rng);
  // b: two orthogonal patterns with norms 3 and 1.5.
  Eigen::MatrixXd pb(3 * nb, 2);
  for (int r = 0; r < 3 * nb; ++r) pb(r, 0) = g(rng), pb(r, 1) = g(rng);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(pb);
  Eigen::MatrixXd qb = qr.householderQ() * Eigen::MatrixXd::Identity(3 * nb, 2);
  p.basis.block(3 * na, 1, 3 * nb, 1) = 3.0 * qb.col(0);
  p.basis.block(3 * na, 2, 3 * nb, 1) = 1.5 * qb.col(1);
  for (int c = 3 * (na + nb); c < m; ++c) p.basis(c, 3) = g(rng);
  Eigen::MatrixXd x = (p.factors * p.basis.transpose()).rowwise() + p.mean.transpose();
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < m; ++c) x(i, c) += noise * g(rng);
  Observations& o = p.obs;
  o.dim = 3;
  o.coords = x;
  o.source_name = "planted";
  for (int q = 0; q < np; ++q) o.point_names.push_back((q < na ? "a" : q < na + nb ? "b" : "c") + std::to_string(q));
  for (int i = 0; i < n; ++i) o.ids.push_back("o" + std::to_string(i));
  o.measure_names = {"m0", "m1", "m2", "m3"};
  o.measures = p.factors;
  return p;
}

Recipe PcaRecipe() {
  Recipe r;
  r.name = "planted-pca";
  r.groups = {{"a", {}, "a", {}, false}, {"b", {}, "b", {}, false}, {"c", {}, "c", {}, false}};
  StepSpec s1;
  s1.kind = StepSpec::Kind::kPca;
  s1.group = "a";
  s1.params = {"A1"};
  StepSpec s2 = s1;
  s2.group = "b";
  s2.params = {"B1", "B2"};
  StepSpec s3 = s1;
  s3.group = "c";
  s3.params = {"C1"};
  r.steps = {s1, s2, s3};
  return r;
}

Recipe MeasureRecipe() {
  Recipe r;
  r.name = "planted-measures";
  for (int k = 0; k < 4; ++k) {
    StepSpec s;
    s.kind = StepSpec::Kind::kMeasure;
    s.column = "m" + std::to_string(k);
    s.params = {"P" + std::to_string(k)};
    r.steps.push_back(s);
  }
  return r;
}

double TotalVariance(const Eigen::MatrixXd& x) {
  const Eigen::MatrixXd c = x.rowwise() - x.colwise().mean();
  return c.squaredNorm() / static_cast<double>(x.rows());
}

TEST(Planted, MeasureRecipeRecoversBasisSharesAndZeroRmsWithoutNoise) {
  const Planted p = MakePlanted(40, 0.0, 7);
  const LinearModel m = BuildModel(p.obs, MeasureRecipe());
  ASSERT_EQ(m.num_params(), 4);
  const double total = TotalVariance(p.obs.coords);
  double cumulative = 0;
  for (int k = 0; k < 4; ++k) {
    // Unit-variance factors: the coefficients are the basis itself.
    EXPECT_LT((m.coef.col(k) - p.basis.col(k)).norm(), 1e-9 * p.basis.col(k).norm()) << k;
    const double share = 100.0 * p.basis.col(k).squaredNorm() / total;
    EXPECT_NEAR(m.figures[static_cast<size_t>(k)].variance_pct, share, 1e-9) << k;
    cumulative += share;
    EXPECT_NEAR(m.figures[static_cast<size_t>(k)].cumulative_pct, cumulative, 1e-9);
  }
  EXPECT_NEAR(cumulative, 100.0, 1e-9);
  EXPECT_LT(m.figures.back().cumulative_rms, 1e-9);
  EXPECT_LT((m.mean - p.mean).norm(), 1e-9);
}

TEST(Planted, PcaRecipeRecoversBasisUpToSignWithoutNoise) {
  const Planted p = MakePlanted(40, 0.0, 11);
  const LinearModel m = BuildModel(p.obs, PcaRecipe());
  ASSERT_EQ(m.num_params(), 4);
  const double total = TotalVariance(p.obs.coords);
  for (int k = 0; k < 4; ++k) {
    const Eigen::VectorXd a = m.coef.col(k), b = p.basis.col(k);
    const double cosine = std::abs(a.dot(b)) / (a.norm() * b.norm());
    EXPECT_NEAR(cosine, 1.0, 1e-10) << k;
    EXPECT_NEAR(a.norm(), b.norm(), 1e-9 * b.norm()) << k;  // unit-variance scores
    EXPECT_NEAR(m.figures[static_cast<size_t>(k)].variance_pct, 100.0 * b.squaredNorm() / total, 1e-8);
    // The score is the factor (up to the same sign).
    const double sign = a.dot(b) > 0 ? 1 : -1;
    EXPECT_LT((m.train_params.col(k) - sign * p.factors.col(k)).cwiseAbs().maxCoeff(), 1e-9);
  }
  EXPECT_LT(m.figures.back().cumulative_rms, 1e-9);
}

TEST(Planted, NoiseGivesStatedAccuracy) {
  // Noise sigma = 0.02 on coordinates whose factor effects are of order 1.
  const double sigma = 0.02;
  const int n = 200;
  const Planted p = MakePlanted(n, sigma, 3);
  for (const Recipe& r : {PcaRecipe(), MeasureRecipe()}) {
    const LinearModel m = BuildModel(p.obs, r);
    const double total = TotalVariance(p.obs.coords);
    for (int k = 0; k < 4; ++k) {
      const Eigen::VectorXd a = m.coef.col(k), b = p.basis.col(k);
      const double cosine = std::abs(a.dot(b)) / (a.norm() * b.norm());
      EXPECT_GT(cosine, 0.999) << r.name << " " << k;
      EXPECT_NEAR(m.figures[static_cast<size_t>(k)].variance_pct, 100.0 * b.squaredNorm() / total, 0.3)
          << r.name << " " << k;
    }
    // Residual RMS: the noise left after fitting the mean and 4 parameters per coordinate,
    // sigma * sqrt((n - 5) / n), within 5 %.
    const double expected = sigma * std::sqrt((n - 5.0) / n);
    EXPECT_NEAR(m.figures.back().cumulative_rms, expected, 0.05 * expected) << r.name;
  }
}

TEST(Planted, NomogramsAreLinear) {
  const Planted p = MakePlanted(40, 0.01, 5);
  const LinearModel m = BuildModel(p.obs, PcaRecipe());
  for (const Nomogram& nm : Nomograms(m, -3, 3, 7)) {
    ASSERT_EQ(nm.values.size(), 7u);
    const Eigen::VectorXd& mid = nm.configurations[3];
    EXPECT_LT((mid - m.mean).norm(), 1e-12);
    const Eigen::VectorXd step = nm.configurations[4] - mid;
    for (size_t k = 0; k < 7; ++k)
      EXPECT_LT((nm.configurations[k] - mid - nm.values[k] * step).norm(), 1e-10 * (1 + step.norm()));
  }
}

}  // namespace
}  // namespace artiface::model
