// Principal components of a data matrix that may have missing values (NaN).
#pragma once

#include <Eigen/Core>

namespace artiface::model {

struct PcaResult {
  Eigen::MatrixXd loadings;     ///< m x k, unit columns
  Eigen::MatrixXd scores;       ///< n x k
  Eigen::VectorXd eigenvalues;  ///< k variances (1/n)
  double total_variance = 0;    ///< sum of all column variances (1/n)
  bool had_missing = false;
};

/// The first k principal components of the rows of d (n x m), about the origin (d is
/// expected centred). Complete data: eigen-decomposition of the covariance (or of the Gram
/// matrix when m > n). With missing values: NIPALS with the missing entries skipped, one
/// component at a time. Sign convention: each loading vector's entry of largest magnitude
/// (the first such) is positive.
PcaResult Pca(const Eigen::MatrixXd& d, int k);

}  // namespace artiface::model
