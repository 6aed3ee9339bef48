#include "calib/dlt.h"

#include <cmath>

#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>

#include "calib/calib_object.h"
#include "util/error.h"

namespace artiface::calib {

DltEstimate SolveDlt(const std::vector<Eigen::Vector3d>& points_mm,
                     const std::vector<Eigen::Vector2d>& pixels, const std::string& what) {
  ARTIFACE_CHECK(points_mm.size() == pixels.size());
  const int n = static_cast<int>(points_mm.size());
  if (n < 6) {
    throw InputError(what + ": only " + std::to_string(n) +
                     " points; the 11-parameter DLT needs at least 6 non-coplanar points");
  }
  if (NonPlanarity(points_mm) < 1e-3) {
    throw InputError(what +
                     ": the object points are coplanar; the 11-parameter DLT cannot be solved "
                     "from a planar object: use a non-planar calibration object (points on at "
                     "least two planes) or known intrinsics");
  }
  // Hartley normalisation: centroid at the origin, mean distance sqrt(2) (2D), sqrt(3) (3D).
  Eigen::Vector3d c3 = Eigen::Vector3d::Zero();
  Eigen::Vector2d c2 = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    c3 += points_mm[i];
    c2 += pixels[i];
  }
  c3 /= n;
  c2 /= n;
  double d3 = 0, d2 = 0;
  for (int i = 0; i < n; ++i) {
    d3 += (points_mm[i] - c3).norm();
    d2 += (pixels[i] - c2).norm();
  }
  if (d2 <= 0 || d3 <= 0) throw InputError(what + ": all points coincide");
  const double s3 = std::sqrt(3.0) * n / d3, s2 = std::sqrt(2.0) * n / d2;
  Eigen::Matrix4d T3 = Eigen::Matrix4d::Identity();
  T3.topLeftCorner<3, 3>() *= s3;
  T3.topRightCorner<3, 1>() = -s3 * c3;
  Eigen::Matrix3d T2 = Eigen::Matrix3d::Identity();
  T2.topLeftCorner<2, 2>() *= s2;
  T2.topRightCorner<2, 1>() = -s2 * c2;

  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(2 * n, 12);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector4d x = T3 * points_mm[i].homogeneous();
    const Eigen::Vector2d u = (T2 * pixels[i].homogeneous()).head<2>();
    a.block<1, 4>(2 * i, 0) = x.transpose();
    a.block<1, 4>(2 * i, 8) = -u.x() * x.transpose();
    a.block<1, 4>(2 * i + 1, 4) = x.transpose();
    a.block<1, 4>(2 * i + 1, 8) = -u.y() * x.transpose();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  DltEstimate out;
  out.degeneracy = sv(11) / std::max(sv(10), 1e-300);
  if (sv(10) < 1e-9 * sv(0) || out.degeneracy > 0.5) {
    throw InputError(what +
                     ": degenerate configuration for the DLT (the points do not determine "
                     "the camera: too few distinct points, or points on a line or a plane "
                     "through the camera)");
  }
  const Eigen::VectorXd p = svd.matrixV().col(11);
  Eigen::Matrix<double, 3, 4> pn;
  pn << p(0), p(1), p(2), p(3), p(4), p(5), p(6), p(7), p(8), p(9), p(10), p(11);
  out.projection = T2.inverse() * pn * T3;
  out.projection /= out.projection.block<1, 3>(2, 0).norm();
  // Sign: the points lie in front of the camera (positive third coordinate).
  double depth = 0;
  for (int i = 0; i < n; ++i) depth += out.projection.row(2).dot(points_mm[i].homogeneous());
  if (depth < 0) out.projection = -out.projection;
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d q = out.projection * points_mm[i].homogeneous();
    sum += (q.hnormalized() - pixels[i]).squaredNorm();
  }
  out.rms_px = std::sqrt(sum / n);
  return out;
}

ViewCamera DecomposeProjection(const Eigen::Matrix<double, 3, 4>& projection,
                               const std::vector<Eigen::Vector3d>& points_in_front, int width_px,
                               int height_px) {
  Eigen::Matrix<double, 3, 4> p = projection;
  // Sign: the calibration points must have positive depth (third row of P).
  double depth = 0;
  for (const auto& x : points_in_front) depth += p.row(2).dot(x.homogeneous());
  if (depth < 0) p = -p;
  const Eigen::Matrix3d m = p.leftCols<3>();
  // RQ decomposition m = K A via QR of the row-reversed transpose.
  Eigen::Matrix3d j = Eigen::Matrix3d::Zero();
  j(0, 2) = j(1, 1) = j(2, 0) = 1;
  const Eigen::HouseholderQR<Eigen::Matrix3d> qr((j * m).transpose());
  const Eigen::Matrix3d q = qr.householderQ();
  const Eigen::Matrix3d r = qr.matrixQR().triangularView<Eigen::Upper>();
  Eigen::Matrix3d k = j * r.transpose() * j;
  Eigen::Matrix3d a = j * q.transpose();
  // Make the diagonal of K positive.
  for (int i = 0; i < 3; ++i) {
    if (k(i, i) < 0) {
      k.col(i) *= -1;
      a.row(i) *= -1;
    }
  }
  const double scale = k(2, 2);
  const Eigen::Vector3d t = k.inverse() * p.col(3);
  k /= scale;
  ViewCamera cam;
  cam.intrinsics.fx_px = k(0, 0);
  cam.intrinsics.fy_px = k(1, 1);
  cam.intrinsics.cx_px = k(0, 2);
  cam.intrinsics.cy_px = k(1, 2);
  cam.intrinsics.width_px = width_px;
  cam.intrinsics.height_px = height_px;
  cam.skew_px = k(0, 1);
  cam.cam_from_world.leftCols<3>() = a;
  cam.cam_from_world.col(3) = t;
  return cam;
}

}  // namespace artiface::calib
