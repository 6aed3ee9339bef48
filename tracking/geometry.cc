#include "tracking/geometry.h"

#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "calib/triangulate.h"
#include "util/error.h"

namespace artiface::tracking {

RigidFit FitRigid(const std::vector<Eigen::Vector3d>& from,
                  const std::vector<Eigen::Vector3d>& to) {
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

namespace {

// A rigid pose (parent_from_layout) when only two markers of a group are triangulated: they
// fix it but for a rotation about the line through them, which the images of the group's
// others, seen in one view only, fix in turn (each gives two equations). `parent_mm` holds
// the triangulated markers' positions in the parent frame, whose world pose is
// `world_from_parent`. The rotation angle minimising the reprojection error: a 0.5 deg grid
// over the turn, then five rounds of grids ten times finer each. Nothing if the two markers'
// distance differs from the layout's by more than max_length_error_mm (one of them is another
// bead), if no other image of the group is there, if the images' RMS reprojection error
// exceeds max_residual_px, or if the pose is turned more than max_rotation_rad from
// `reference_rotation`. Returns the pose and half the length mismatch (mm) as the fit's
// residual.
std::optional<std::pair<calib::Rigid3, double>> PoseFromTwoPointsAndRays(
    const std::array<calib::ViewCamera, 2>& cameras, const TrackingLayout& layout, MarkerKind kind,
    const std::vector<MarkerImages>& images,
    const std::vector<std::optional<Eigen::Vector3d>>& parent_mm,
    const calib::Rigid3& world_from_parent, const Eigen::Matrix3d& reference_rotation,
    double max_rotation_rad, double max_residual_px) {
  constexpr double kMaxLengthErrorMm = 0.5;
  std::vector<int> both;
  std::vector<std::pair<int, int>> single;  // (marker, view)
  for (int i : layout.IndicesOf(kind)) {
    const size_t k = static_cast<size_t>(i);
    if (parent_mm[k]) {
      both.push_back(i);
    } else {
      for (int v = 0; v < 2; ++v)
        if (images[k].image_px[static_cast<size_t>(v)]) single.emplace_back(i, v);
    }
  }
  if (both.size() != 2 || single.empty()) return std::nullopt;
  const Eigen::Vector3d a = layout.markers[static_cast<size_t>(both[0])].rest_mm,
                        b = layout.markers[static_cast<size_t>(both[1])].rest_mm;
  const Eigen::Vector3d A = *parent_mm[static_cast<size_t>(both[0])],
                        B = *parent_mm[static_cast<size_t>(both[1])];
  const double length_error = std::abs((B - A).norm() - (b - a).norm());
  if (length_error > kMaxLengthErrorMm || (b - a).norm() < 1e-6) return std::nullopt;
  const Eigen::Vector3d axis = (B - A).normalized();
  const Eigen::Matrix3d r0 = Eigen::Quaterniond::FromTwoVectors(b - a, B - A).toRotationMatrix();
  const Eigen::Vector3d c_s = 0.5 * (a + b), c_h = 0.5 * (A + B);
  auto pose = [&](double theta) {
    calib::Rigid3 t;
    t.rotation = Eigen::AngleAxisd(theta, axis).toRotationMatrix() * r0;
    t.translation = c_h - t.rotation * c_s;
    return t;
  };
  auto cost = [&](double theta) {
    const calib::Rigid3 p_l = pose(theta);
    double ss = 0;
    for (const auto& [i, v] : single) {
      const Eigen::Vector3d w =
          world_from_parent * (p_l * layout.markers[static_cast<size_t>(i)].rest_mm);
      const auto px = cameras[static_cast<size_t>(v)].Project(w);
      if (!px) return std::numeric_limits<double>::infinity();
      ss += (*px - *images[static_cast<size_t>(i)].image_px[static_cast<size_t>(v)]).squaredNorm();
    }
    return ss;
  };
  double best = 0, best_cost = std::numeric_limits<double>::infinity();
  double step = M_PI / 360;
  std::vector<double> grid(720);
  for (int k = 0; k < 720; ++k) {
    grid[static_cast<size_t>(k)] = cost(k * step);
    if (grid[static_cast<size_t>(k)] < best_cost) {
      best_cost = grid[static_cast<size_t>(k)];
      best = k * step;
    }
  }
  // Seen nearly edge-on, the circle the third marker may be on projects to a thin ellipse
  // whose two sides pass near its image: a second minimum as good, more than 20 deg away,
  // leaves the pose ambiguous.
  const double quarter_px2 = 0.25 * static_cast<double>(single.size());
  for (int k = 0; k < 720; ++k) {
    const double d = std::remainder(k * step - best, 2 * M_PI);
    if (std::abs(d) < 20 * M_PI / 180) continue;
    const double c = grid[static_cast<size_t>(k)];
    const double before = grid[static_cast<size_t>((k + 719) % 720)];
    const double after = grid[static_cast<size_t>((k + 1) % 720)];
    if (c <= before && c <= after && c < 4 * best_cost + quarter_px2) return std::nullopt;
  }
  for (int round = 0; round < 5; ++round) {
    const double centre = best;
    for (int k = -10; k <= 10; ++k) {
      const double theta = centre + k * step / 10;
      const double c = cost(theta);
      if (c < best_cost) {
        best_cost = c;
        best = theta;
      }
    }
    step /= 10;
  }
  if (!(std::sqrt(best_cost / static_cast<double>(single.size())) <= max_residual_px))
    return std::nullopt;
  // One image gives one equation more than the angle needs: a weak check. A wrong image
  // (another bead's) can still lie near the circle's projection, at a pose the group does not
  // take: turned more than max_rotation_rad from the reference.
  const calib::Rigid3 p_l = pose(best);
  if (Eigen::AngleAxisd(p_l.rotation * reference_rotation.transpose()).angle() > max_rotation_rad)
    return std::nullopt;
  return std::make_pair(p_l, 0.5 * length_error);
}

// The RMS distance (mm) of `pose * from[i]` to `to[i]`.
double RmsDistance(const calib::Rigid3& pose, const std::vector<Eigen::Vector3d>& from,
                   const std::vector<Eigen::Vector3d>& to) {
  double ss = 0;
  for (size_t i = 0; i < from.size(); ++i) ss += (pose * from[i] - to[i]).squaredNorm();
  return std::sqrt(ss / static_cast<double>(from.size()));
}

// The pose of a group (parent_from_layout, the parent's world pose `world_from_parent`)
// minimising the reprojection error of its triangulated markers' images in both views, by
// Gauss-Newton from `start` (a rigid fit of the triangulated points). The fit of 3D points
// weighs every direction alike; the images weigh each view's measurement as it was made, so
// the depth a view does not see is left to the other. Each view's images are weighted by
// 1/sigma^2 of that view. Gives `start` back where fewer than three markers take part.
calib::Rigid3 RefinePoseOnImages(const std::array<calib::ViewCamera, 2>& cameras,
                                 const TrackingLayout& layout, MarkerKind kind,
                                 const std::vector<MarkerImages>& images,
                                 const std::vector<MarkerPoint>& points,
                                 const calib::Rigid3& world_from_parent, const calib::Rigid3& start,
                                 const std::array<double, 2>& view_sigma_px) {
  struct Obs {
    Eigen::Vector3d rest;
    int view;
    Eigen::Vector2d px;
  };
  std::vector<Obs> obs;
  int markers = 0;
  for (int i : layout.IndicesOf(kind)) {
    const size_t k = static_cast<size_t>(i);
    if (!points[k].valid) continue;
    ++markers;
    for (int v = 0; v < 2; ++v)
      obs.push_back({layout.markers[k].rest_mm, v, *images[k].image_px[static_cast<size_t>(v)]});
  }
  if (markers < 3) return start;
  auto residuals = [&](const calib::Rigid3& pose, Eigen::VectorXd& r) {
    r.resize(static_cast<Eigen::Index>(2 * obs.size()));
    for (size_t j = 0; j < obs.size(); ++j) {
      const auto px = cameras[static_cast<size_t>(obs[j].view)].Project(world_from_parent *
                                                                        (pose * obs[j].rest));
      if (!px) return false;
      r.segment<2>(static_cast<Eigen::Index>(2 * j)) =
          (*px - obs[j].px) / view_sigma_px[static_cast<size_t>(obs[j].view)];
    }
    return true;
  };
  auto perturbed = [](const calib::Rigid3& pose, const Eigen::Matrix<double, 6, 1>& d) {
    calib::Rigid3 p;
    const double angle = d.head<3>().norm();
    const Eigen::Matrix3d turn =
        angle > 0 ? Eigen::AngleAxisd(angle, d.head<3>() / angle).toRotationMatrix()
                  : Eigen::Matrix3d::Identity();
    p.rotation = turn * pose.rotation;
    p.translation = turn * pose.translation + d.tail<3>();
    return p;
  };
  calib::Rigid3 pose = start;
  Eigen::VectorXd r, rp, rm;
  if (!residuals(pose, r)) return start;
  double cost = r.squaredNorm();
  for (int iteration = 0; iteration < 5; ++iteration) {
    Eigen::MatrixXd jac(r.size(), 6);
    for (int c = 0; c < 6; ++c) {
      Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
      const double h = c < 3 ? 1e-6 : 1e-4;  // rad, mm
      d(c) = h;
      if (!residuals(perturbed(pose, d), rp) || !residuals(perturbed(pose, -d), rm)) return start;
      jac.col(c) = (rp - rm) / (2 * h);
    }
    const Eigen::Matrix<double, 6, 1> step =
        -(jac.transpose() * jac).ldlt().solve(jac.transpose() * r);
    const calib::Rigid3 next = perturbed(pose, step);
    Eigen::VectorXd rn;
    if (!residuals(next, rn) || !(rn.squaredNorm() <= cost)) break;
    pose = next;
    r = rn;
    cost = rn.squaredNorm();
    if (step.head<3>().norm() < 1e-9 && step.tail<3>().norm() < 1e-7) break;  // rad, mm
  }
  return pose;
}

}  // namespace

FrameGeometry ComputeFrameGeometry(const std::array<calib::ViewCamera, 2>& cameras,
                                   const TrackingLayout& layout,
                                   const std::vector<MarkerImages>& images,
                                   const GeometryOptions& options,
                                   const calib::Rigid3* expected_world_from_head) {
  ARTIFACE_CHECK(images.size() == layout.markers.size());
  FrameGeometry g;
  g.markers.resize(layout.markers.size());
  for (size_t i = 0; i < images.size(); ++i) {
    const auto& im = images[i].image_px;
    if (!im[0] || !im[1]) continue;
    const calib::Triangulation t =
        calib::TriangulatePoint(cameras, *im[0], *im[1], options.view_sigma_px);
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
  if (head.valid) {
    g.head_valid = true;
    g.world_from_head =
        options.refine_on_images
            ? RefinePoseOnImages(cameras, layout, MarkerKind::kReference, images, g.markers,
                                 calib::Rigid3{}, head.to_from_from, options.view_sigma_px)
            : head.to_from_from;
    g.head_fit_rms_mm = RmsDistance(g.world_from_head, head_pts, world_pts);
    g.head_references = static_cast<int>(head_pts.size());
  } else if (expected_world_from_head) {
    // Two references triangulated, the third seen in one view: the head pose from their rays,
    // within max_head_turn_deg of the expected pose.
    std::vector<std::optional<Eigen::Vector3d>> world(g.markers.size());
    for (size_t i = 0; i < g.markers.size(); ++i)
      if (g.markers[i].valid) world[i] = g.markers[i].world_mm;
    const auto two =
        PoseFromTwoPointsAndRays(cameras, layout, MarkerKind::kReference, images, world,
                                 calib::Rigid3{}, expected_world_from_head->rotation,
                                 options.max_head_turn_deg * M_PI / 180, options.max_residual_px);
    if (!two) return g;
    g.head_valid = true;
    g.world_from_head = two->first;
    g.head_fit_rms_mm = two->second;
    g.head_references = 2;
  } else {
    return g;
  }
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
  if (jaw.valid) {
    g.head_from_splint =
        options.refine_on_images
            ? RefinePoseOnImages(cameras, layout, MarkerKind::kSplint, images, g.markers,
                                 g.world_from_head, jaw.to_from_from, options.view_sigma_px)
            : jaw.to_from_from;
    g.jaw_fit_rms_mm = RmsDistance(g.head_from_splint, splint_pts, splint_head);
  } else if (const auto two = [&] {
               std::vector<std::optional<Eigen::Vector3d>> head_mm(g.markers.size());
               for (size_t i = 0; i < g.markers.size(); ++i)
                 if (g.markers[i].valid) head_mm[i] = g.markers[i].head_mm;
               return PoseFromTwoPointsAndRays(
                   cameras, layout, MarkerKind::kSplint, images, head_mm, g.world_from_head,
                   Eigen::Matrix3d::Identity(), options.max_jaw_rotation_deg * M_PI / 180,
                   options.max_residual_px);
             }()) {
    g.head_from_splint = two->first;
    g.jaw_fit_rms_mm = two->second;
  } else {
    return g;
  }
  g.jaw_valid = true;
  g.incisor_head_mm = g.head_from_splint * layout.incisor_in_splint_mm;
  g.jaw_hei_mm = g.incisor_head_mm.z();
  g.jaw_adv_mm = g.incisor_head_mm.x();
  return g;
}

}  // namespace artiface::tracking
