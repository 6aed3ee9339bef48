#include "calib/triangulate.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace artiface::calib {

Eigen::Vector2d NormalisedFromPixel(const ViewCamera& camera, const Eigen::Vector2d& pixel) {
  const Intrinsics& k = camera.intrinsics;
  const double yd = (pixel.y() - k.cy_px) / k.fy_px;
  const double xd = (pixel.x() - k.cx_px - camera.skew_px * yd) / k.fx_px;
  Intrinsics unit = k;
  unit.fx_px = unit.fy_px = 1;
  unit.cx_px = unit.cy_px = 0;
  return UndistortToNormalised(unit, Eigen::Vector2d(xd, yd));
}

Triangulation TriangulatePoint(const std::array<ViewCamera, 2>& cameras,
                               const Eigen::Vector2d& front_px, const Eigen::Vector2d& profile_px,
                               double pixel_sigma_px) {
  return TriangulatePoint(cameras, front_px, profile_px,
                          std::array<double, 2>{pixel_sigma_px, pixel_sigma_px});
}

Triangulation TriangulatePoint(const std::array<ViewCamera, 2>& cameras,
                               const Eigen::Vector2d& front_px, const Eigen::Vector2d& profile_px,
                               const std::array<double, 2>& view_sigma_px) {
  Triangulation out;
  const std::array<Eigen::Vector2d, 2> px{front_px, profile_px};
  // Linear solution in normalised coordinates: x * P3 - P1 = 0, y * P3 - P2 = 0.
  Eigen::Matrix<double, 4, 3> a;
  Eigen::Vector4d b;
  for (int v = 0; v < 2; ++v) {
    const Eigen::Vector2d n = NormalisedFromPixel(cameras[v], px[v]);
    const Eigen::Matrix<double, 3, 4>& p = cameras[v].cam_from_world;
    const Eigen::Matrix<double, 1, 4> r0 = n.x() * p.row(2) - p.row(0);
    const Eigen::Matrix<double, 1, 4> r1 = n.y() * p.row(2) - p.row(1);
    const double w = 1 / view_sigma_px[static_cast<size_t>(v)];
    a.row(2 * v) = w * r0.head<3>();
    b(2 * v) = -w * r0(3);
    a.row(2 * v + 1) = w * r1.head<3>();
    b(2 * v + 1) = -w * r1(3);
  }
  Eigen::Vector3d x = (a.transpose() * a).ldlt().solve(a.transpose() * b);
  // Gauss-Newton on the pixel residuals, Jacobian by the chain rule through the camera.
  std::array<std::array<double, kNumIntrinsicParams>, 2> k{IntrinsicParams(cameras[0]),
                                                           IntrinsicParams(cameras[1])};
  Eigen::Matrix<double, 4, 3> j;
  Eigen::Vector4d r;
  auto linearise = [&](const Eigen::Vector3d& pt) {
    bool ok = true;
    for (int v = 0; v < 2; ++v) {
      const Eigen::Matrix3d m = cameras[v].cam_from_world.leftCols<3>();
      const Eigen::Vector3d pc = m * pt + cameras[v].cam_from_world.col(3);
      if (pc.z() <= 1e-9) ok = false;
      const Eigen::Vector2d uv = ProjectWithParams<double>(k[v].data(), pc.x(), pc.y(), pc.z());
      const double w = 1 / view_sigma_px[static_cast<size_t>(v)];
      r.segment<2>(2 * v) = w * (uv - px[v]);
      // d(uv)/d(pc) by central differences of the (smooth) projection: 6 evaluations.
      Eigen::Matrix<double, 2, 3> d;
      for (int c = 0; c < 3; ++c) {
        const double h = 1e-6 * std::max(1.0, std::abs(pc(c)));
        Eigen::Vector3d lo = pc, hi = pc;
        lo(c) -= h;
        hi(c) += h;
        d.col(c) = (ProjectWithParams<double>(k[v].data(), hi.x(), hi.y(), hi.z()) -
                    ProjectWithParams<double>(k[v].data(), lo.x(), lo.y(), lo.z())) /
                   (2 * h);
      }
      j.block<2, 3>(2 * v, 0) = w * d * m;
    }
    return ok;
  };
  bool ok = true;
  for (int it = 0; it < 10; ++it) {
    ok = linearise(x);
    if (!ok) break;
    const Eigen::Vector3d step = -(j.transpose() * j).ldlt().solve(j.transpose() * r);
    x += step;
    if (step.norm() < 1e-10 * std::max(1.0, x.norm())) break;
  }
  ok = ok && linearise(x);
  out.point_mm = x;
  out.valid = ok && x.allFinite();
  double ss = 0;
  for (int v = 0; v < 2; ++v) {
    out.residual_px[v] = view_sigma_px[static_cast<size_t>(v)] * r.segment<2>(2 * v);
    ss += out.residual_px[v].squaredNorm();
  }
  out.rms_residual_px = std::sqrt(0.5 * ss);
  out.covariance_mm2 = (j.transpose() * j).inverse();
  out.uncertainty_mm = std::sqrt(std::max(0.0, out.covariance_mm2.trace()));
  return out;
}

}  // namespace artiface::calib
