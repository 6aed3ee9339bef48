#include "tracking/geometry.h"

#include <Eigen/Dense>
#include <Eigen/SVD>

#include "calib/triangulate.h"
#include "util/error.h"

namespace artiface::tracking {

RigidFit FitRigid(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to) {
  ARTIFACE_CHECK(from.size() == to.size());
  RigidFit fit;
  const size_t n = from.size();
  if (n < 3) return fit;
  Eigen::Vector3d mf = Eigen::Vector3d::Zero(), mt = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    mf += from[i];
    mt += to[i];
  }
  mf /= static_cast<double>(n);
  mt /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i) cov += (to[i] - mt) * (from[i] - mf).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  // Collinear (or coincident) points leave the rotation about their line undetermined.
  if (sv(1) <= 1e-9 * std::max(1.0, sv(0))) return fit;
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  fit.to_from_from.rotation = svd.matrixU() * d * svd.matrixV().transpose();
  fit.to_from_from.translation = mt - fit.to_from_from.rotation * mf;
  double ss = 0;
  for (size_t i = 0; i < n; ++i) {
    const double e = (fit.to_from_from * from[i] - to[i]).norm();
    ss += e * e;
    fit.max_residual_mm = std::max(fit.max_residual_mm, e);
  }
  fit.rms_residual_mm = std::sqrt(ss / static_cast<double>(n));
  fit.valid = true;
  return fit;
}

FrameGeometry ComputeFrameGeometry(const std::array<calib::ViewCamera, 2>& cameras,
                                   const TrackingLayout& layout,
                                   const std::vector<MarkerImages>& images,
                                   const GeometryOptions& options) {
  ARTIFACE_CHECK(images.size() == layout.markers.size());
  FrameGeometry g;
  g.markers.resize(layout.markers.size());
  for (size_t i = 0; i < images.size(); ++i) {
    const auto& im = images[i].image_px;
    if (!im[0] || !im[1]) continue;
    const calib::Triangulation t =
        calib::TriangulatePoint(cameras, *im[0], *im[1], options.pixel_sigma_px);
    if (!t.valid || t.rms_residual_px > options.max_residual_px) continue;
    MarkerPoint& p = g.markers[i];
    p.valid = true;
    p.world_mm = t.point_mm;
    p.residual_px = t.rms_residual_px;
    p.uncertainty_mm = t.uncertainty_mm;
  }
  // Head frame: world_from_head maps the references' layout positions onto their measures.
  std::vector<Eigen::Vector3d> head_pts, world_pts;
  for (int i : layout.IndicesOf(MarkerKind::kReference)) {
    if (!g.markers[static_cast<size_t>(i)].valid) continue;
    head_pts.push_back(layout.markers[static_cast<size_t>(i)].rest_mm);
    world_pts.push_back(g.markers[static_cast<size_t>(i)].world_mm);
  }
  const RigidFit head = FitRigid(head_pts, world_pts);
  if (!head.valid) return g;
  g.head_valid = true;
  g.world_from_head = head.to_from_from;
  g.head_fit_rms_mm = head.rms_residual_mm;
  const calib::Rigid3 head_from_world = g.world_from_head.Inverse();
  for (MarkerPoint& p : g.markers)
    if (p.valid) p.head_mm = head_from_world * p.world_mm;
  // Jaw: head_from_splint maps the splint markers' splint-frame positions onto their head-frame
  // measures; the incisor follows.
  std::vector<Eigen::Vector3d> splint_pts, splint_head;
  for (int i : layout.IndicesOf(MarkerKind::kSplint)) {
    if (!g.markers[static_cast<size_t>(i)].valid) continue;
    splint_pts.push_back(layout.markers[static_cast<size_t>(i)].rest_mm);
    splint_head.push_back(g.markers[static_cast<size_t>(i)].head_mm);
  }
  const RigidFit jaw = FitRigid(splint_pts, splint_head);
  if (!jaw.valid) return g;
  g.jaw_valid = true;
  g.head_from_splint = jaw.to_from_from;
  g.jaw_fit_rms_mm = jaw.rms_residual_mm;
  g.incisor_head_mm = g.head_from_splint * layout.incisor_in_splint_mm;
  g.jaw_hei_mm = g.incisor_head_mm.z();
  g.jaw_adv_mm = g.incisor_head_mm.x();
  return g;
}

}  // namespace artiface::tracking
