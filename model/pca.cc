#include "model/pca.h"

#include <cmath>

#include <Eigen/Eigenvalues>

#include "util/error.h"

namespace artiface::model {
namespace {

void FixSign(Eigen::MatrixXd& loadings, Eigen::MatrixXd& scores) {
  for (Eigen::Index c = 0; c < loadings.cols(); ++c) {
    Eigen::Index best = 0;
    double best_abs = -1;
    for (Eigen::Index r = 0; r < loadings.rows(); ++r) {
      // Strictly greater, with a relative margin, keeps the first of near-equal entries.
      const double a = std::abs(loadings(r, c));
      if (a > best_abs * (1 + 1e-9)) {
        best_abs = a;
        best = r;
      }
    }
    if (loadings(best, c) < 0) {
      loadings.col(c) *= -1;
      scores.col(c) *= -1;
    }
  }
}

PcaResult PcaComplete(const Eigen::MatrixXd& d, int k) {
  const Eigen::Index n = d.rows(), m = d.cols();
  PcaResult out;
  out.total_variance = d.squaredNorm() / static_cast<double>(n);
  out.loadings.resize(m, k);
  out.eigenvalues.resize(k);
  if (m <= n) {
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(m, m);
    cov.selfadjointView<Eigen::Lower>().rankUpdate(d.transpose(), 1.0 / static_cast<double>(n));
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(cov);
    ARTIFACE_CHECK(es.info() == Eigen::Success);
    for (int c = 0; c < k; ++c) {
      out.loadings.col(c) = es.eigenvectors().col(m - 1 - c);
      out.eigenvalues(c) = std::max(0.0, es.eigenvalues()(m - 1 - c));
    }
  } else {
    Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(n, n);
    gram.selfadjointView<Eigen::Lower>().rankUpdate(d, 1.0 / static_cast<double>(n));
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(gram);
    ARTIFACE_CHECK(es.info() == Eigen::Success);
    for (int c = 0; c < k; ++c) {
      const double lambda = std::max(0.0, es.eigenvalues()(n - 1 - c));
      out.eigenvalues(c) = lambda;
      Eigen::VectorXd v = d.transpose() * es.eigenvectors().col(n - 1 - c);
      const double norm = v.norm();
      out.loadings.col(c) = norm > 0 ? Eigen::VectorXd(v / norm) : Eigen::VectorXd::Zero(m);
    }
  }
  out.scores = d * out.loadings;
  return out;
}

PcaResult PcaMissing(const Eigen::MatrixXd& d, int k) {
  const Eigen::Index n = d.rows(), m = d.cols();
  PcaResult out;
  out.had_missing = true;
  Eigen::MatrixXd r = d;
  Eigen::MatrixXd mask = Eigen::MatrixXd::Zero(n, m);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < m; ++j)
      if (std::isfinite(r(i, j))) {
        mask(i, j) = 1;
      } else {
        r(i, j) = 0;
      }
  // Total variance: mean over available entries of each column, summed.
  for (Eigen::Index j = 0; j < m; ++j) {
    const double cnt = mask.col(j).sum();
    if (cnt > 0) out.total_variance += r.col(j).squaredNorm() / cnt;
  }
  out.loadings.resize(m, k);
  out.scores.resize(n, k);
  out.eigenvalues.resize(k);
  for (int c = 0; c < k; ++c) {
    // Start from the column of largest variance.
    Eigen::Index start = 0;
    (r.colwise().squaredNorm()).maxCoeff(&start);
    Eigen::VectorXd t = r.col(start);
    Eigen::VectorXd v(m);
    for (int it = 0; it < 2000; ++it) {
      // v_j = sum_i r_ij t_i / sum_i t_i^2 over available i.
      const Eigen::VectorXd t2 = t.cwiseAbs2();
      for (Eigen::Index j = 0; j < m; ++j) {
        const double den = mask.col(j).dot(t2);
        v(j) = den > 0 ? r.col(j).dot(t) / den : 0.0;
      }
      const double vn = v.norm();
      if (vn == 0) break;
      v /= vn;
      const Eigen::VectorXd v2 = v.cwiseAbs2();
      Eigen::VectorXd t_new(n);
      for (Eigen::Index i = 0; i < n; ++i) {
        const double den = mask.row(i).dot(v2.transpose());
        t_new(i) = den > 0 ? r.row(i).dot(v.transpose()) / den : 0.0;
      }
      const double change = (t_new - t).norm();
      t = t_new;
      if (change <= 1e-13 * (1 + t.norm())) break;
    }
    out.loadings.col(c) = v;
    out.scores.col(c) = t;
    out.eigenvalues(c) = t.squaredNorm() / static_cast<double>(n);
    r -= (t * v.transpose()).cwiseProduct(mask);
  }
  return out;
}

}  // namespace

PcaResult Pca(const Eigen::MatrixXd& d, int k) {
  ARTIFACE_CHECK(k >= 1 && k <= std::min(d.rows(), d.cols()));
  const bool missing = !d.allFinite();
  PcaResult out = missing ? PcaMissing(d, k) : PcaComplete(d, k);
  FixSign(out.loadings, out.scores);
  return out;
}

}  // namespace artiface::model
