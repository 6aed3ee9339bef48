// Test helper: the RMS distance between estimated and true 3D points, raw and after the
// best rigid alignment (Kabsch): the calibrated world frame is the camera's, fixed only up
// to the uncertainty of the principal point, so shape accuracy is judged after alignment.
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SVD>

namespace artiface::calib::testing {

struct PointErrors {
  double raw_rms_mm = 0;
  double aligned_rms_mm = 0;
};

inline PointErrors ComparePoints(const std::vector<Eigen::Vector3d>& estimate,
                                 const std::vector<Eigen::Vector3d>& truth) {
  PointErrors e;
  const size_t n = truth.size();
  if (n == 0) return e;
  Eigen::Vector3d ce = Eigen::Vector3d::Zero(), ct = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    ce += estimate[i];
    ct += truth[i];
    e.raw_rms_mm += (estimate[i] - truth[i]).squaredNorm();
  }
  ce /= static_cast<double>(n);
  ct /= static_cast<double>(n);
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i) h += (estimate[i] - ce) * (truth[i] - ct).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d r = svd.matrixV() * d * svd.matrixU().transpose();  // truth ~ r est
  for (size_t i = 0; i < n; ++i) {
    e.aligned_rms_mm += (r * (estimate[i] - ce) + ct - truth[i]).squaredNorm();
  }
  e.raw_rms_mm = std::sqrt(e.raw_rms_mm / static_cast<double>(n));
  e.aligned_rms_mm = std::sqrt(e.aligned_rms_mm / static_cast<double>(n));
  return e;
}

}  // namespace artiface::calib::testing
