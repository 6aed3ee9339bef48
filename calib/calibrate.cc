#include "calib/calibrate.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include <Eigen/Eigenvalues>
#include <opencv2/calib3d.hpp>

#include "calib/bundle_lm.h"
#include "calib/dlt.h"
#include "util/error.h"

namespace artiface::calib {
namespace {

using internal::BaObservation;
using internal::LmOptions;
using internal::LmSolver;

std::string FrameView(int frame_index, View view) {
  return std::string(ViewName(view)) + " view, frame " + std::to_string(frame_index);
}

Eigen::Matrix3d OrthonormalBasisCompletion(const Eigen::Vector3d& n, Eigen::Vector3d& e1,
                                           Eigen::Vector3d& e2) {
  const Eigen::Vector3d a =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  e1 = n.cross(a).normalized();
  e2 = n.cross(e1);
  Eigen::Matrix3d m;
  m << n, e1, e2;
  return m;
}

/// The physical model: camera = world frame; x = fx fy cx cy k1 k2 p1 p2 k3 a b d, where
/// the mirror normal is normalise(n0 + a e1 + b e2) and its offset d.
struct MirrorBa {
  static constexpr int kGlobal = 12;
  Eigen::Matrix<double, kGlobal, 1> x;
  Eigen::Vector3d n0, e1, e2;
  std::vector<Rigid3> cam_from_object;

  template <typename T>
  void Residual(const T* g, const T* pose, const BaObservation& o, T* r) const {
    using std::sqrt;
    Eigen::Matrix<T, 3, 1> p =
        internal::ApplyPose<T>(cam_from_object[o.frame], pose, o.point_in_object);
    if (o.view == View::kProfile) {
      Eigen::Matrix<T, 3, 1> n;
      for (int i = 0; i < 3; ++i) n(i) = T(n0(i)) + g[9] * T(e1(i)) + g[10] * T(e2(i));
      const T inv = T(1.0) / sqrt(n(0) * n(0) + n(1) * n(1) + n(2) * n(2));
      for (int i = 0; i < 3; ++i) n(i) = n(i) * inv;
      const T s = T(2.0) * (n(0) * p(0) + n(1) * p(1) + n(2) * p(2) - g[11]);
      for (int i = 0; i < 3; ++i) p(i) = p(i) - s * n(i);
    }
    const T k[kNumIntrinsicParams] = {g[0], g[1], T(0.0), g[2], g[3], g[4], g[5], g[6], g[7], g[8]};
    const Eigen::Matrix<T, 2, 1> uv = ProjectWithParams<T>(k, p(0), p(1), p(2));
    r[0] = uv(0) - T(o.pixel.x());
    r[1] = uv(1) - T(o.pixel.y());
  }

  void Commit(const Eigen::Matrix<double, kGlobal, 1>& g) {
    x = g;
    n0 = (n0 + g(9) * e1 + g(10) * e2).normalized();
    OrthonormalBasisCompletion(n0, e1, e2);
    x(9) = x(10) = 0;
  }

  Plane MirrorPlane() const {
    Plane p;
    p.normal = n0;
    p.offset_mm = x(11);
    return p;
  }
};

/// Two independent cameras: the front camera is the world frame; x = front intrinsics (10),
/// profile intrinsics (10), a local update (w, tau) of the profile camera's pose [A0 | t0].
struct TwoDltBa {
  static constexpr int kGlobal = 26;
  Eigen::Matrix<double, kGlobal, 1> x;
  Eigen::Matrix3d a0 = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t0 = Eigen::Vector3d::Zero();
  std::vector<Rigid3> cam_from_object;

  template <typename T>
  void Residual(const T* g, const T* pose, const BaObservation& o, T* r) const {
    Eigen::Matrix<T, 3, 1> p =
        internal::ApplyPose<T>(cam_from_object[o.frame], pose, o.point_in_object);
    const T* k = g;
    if (o.view == View::kProfile) {
      const Eigen::Matrix<T, 3, 3> dr = SmallRotation<T>(g + 20);
      Eigen::Matrix<T, 3, 1> q = a0.cast<T>() * p;
      q = dr * q;
      for (int i = 0; i < 3; ++i) q(i) = q(i) + T(t0(i)) + g[23 + i];
      p = q;
      k = g + 10;
    }
    const Eigen::Matrix<T, 2, 1> uv = ProjectWithParams<T>(k, p(0), p(1), p(2));
    r[0] = uv(0) - T(o.pixel.x());
    r[1] = uv(1) - T(o.pixel.y());
  }

  void Commit(const Eigen::Matrix<double, kGlobal, 1>& g) {
    x = g;
    a0 = SmallRotation<double>(g.data() + 20) * a0;
    // Keep a0 orthogonal (its determinant, +1 or -1, is preserved).
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(a0, Eigen::ComputeFullU | Eigen::ComputeFullV);
    a0 = svd.matrixU() * svd.matrixV().transpose();
    t0 += g.segment<3>(23);
    x.tail<6>().setZero();
  }
};

struct FrameData {
  int frame_index = 0;
  std::array<std::vector<Eigen::Vector3d>, 2> points;
  std::array<std::vector<Eigen::Vector2d>, 2> pixels;
  std::array<std::vector<int>, 2> ids;
};

/// Pose of the object in a (possibly mirrored) camera with intrinsics k from PnP.
/// For a mirrored view the image is flipped (u -> 2 cx - u) so that PnP sees a proper
/// camera; the returned pose then has an improper linear part.
bool PnP(const FrameData& f, View view, const ViewCamera& cam, bool mirrored, Eigen::Matrix3d& a,
         Eigen::Vector3d& t) {
  const int v = static_cast<int>(view);
  const size_t n = f.points[v].size();
  if (n < 6) return false;
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  const double cx = cam.intrinsics.cx_px;
  for (size_t i = 0; i < n; ++i) {
    obj.emplace_back(f.points[v][i].x(), f.points[v][i].y(), f.points[v][i].z());
    const Eigen::Vector2d& p = f.pixels[v][i];
    img.emplace_back(mirrored ? 2 * cx - p.x() : p.x(), p.y());
  }
  const cv::Matx33d k(cam.intrinsics.fx_px, mirrored ? -cam.skew_px : cam.skew_px, cx, 0,
                      cam.intrinsics.fy_px, cam.intrinsics.cy_px, 0, 0, 1);
  cv::Vec3d rvec, tvec;
  if (!cv::solvePnP(obj, img, k, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_EPNP)) {
    return false;
  }
  cv::solvePnP(obj, img, k, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
  cv::Matx33d rm;
  cv::Rodrigues(rvec, rm);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) a(i, j) = rm(i, j);
    t(i) = tvec(i);
  }
  if (mirrored) {
    a.row(0) *= -1;
    t(0) *= -1;
  }
  return std::isfinite(t.norm());
}

double RobustSigma(std::vector<double> norms) {
  if (norms.empty()) return 0;
  std::nth_element(norms.begin(), norms.begin() + norms.size() / 2, norms.end());
  // Median of the 2D residual distance of a Gaussian (Rayleigh): sigma * sqrt(2 ln 2).
  return norms[norms.size() / 2] / std::sqrt(2 * std::log(2.0));
}

/// Runs LM, rejecting outliers per view and re-solving, until no new outlier.
template <class Model>
internal::LmSummary SolveWithOutliers(Model& model, std::vector<BaObservation>& obs,
                                      const std::array<bool, Model::kGlobal>& fixed,
                                      const CalibrationOptions& options) {
  LmOptions lm;
  lm.max_iterations = options.max_iterations;
  internal::LmSummary summary;
  int total_iterations = 0;
  for (int round = 0; round <= options.max_outlier_rounds; ++round) {
    LmSolver<Model> solver(model, obs, fixed);
    summary = solver.Solve(lm);
    total_iterations += summary.iterations;
    if (round == options.max_outlier_rounds) break;
    std::array<std::vector<double>, 2> norms;
    std::vector<double> norm_of(obs.size(), 0);
    std::vector<double> zero(6, 0.0);
    for (size_t i = 0; i < obs.size(); ++i) {
      double r[2];
      model.template Residual<double>(model.x.data(), zero.data(), obs[i], r);
      norm_of[i] = std::hypot(r[0], r[1]);
      if (obs[i].active) norms[static_cast<int>(obs[i].view)].push_back(norm_of[i]);
    }
    std::array<double, 2> threshold{};
    for (int v = 0; v < 2; ++v) {
      threshold[v] =
          std::max(options.outlier_sigmas * RobustSigma(norms[v]), options.outlier_min_px);
    }
    bool changed = false;
    for (size_t i = 0; i < obs.size(); ++i) {
      const bool inlier = norm_of[i] <= threshold[static_cast<int>(obs[i].view)];
      if (inlier != obs[i].active) {
        obs[i].active = inlier;
        changed = true;
      }
    }
    if (!changed) break;
  }
  summary.iterations = total_iterations;
  return summary;
}

/// Fills a ModelFit's residual statistics from the solved model.
template <class Model>
void Summarise(const Model& model, const std::vector<BaObservation>& obs,
               const std::array<bool, Model::kGlobal>& fixed, const std::vector<int>& frame_ids,
               int num_parameters, ModelFit& fit) {
  LmSolver<Model> solver(const_cast<Model&>(model), obs, fixed);
  const internal::LmCovariance cov = solver.Covariance();
  std::array<double, 2> ss{};
  double total = 0;
  fit.num_points = {0, 0};
  fit.dof_used = {0, 0};
  std::vector<double> zero(6, 0.0);
  for (size_t i = 0; i < obs.size(); ++i) {
    const BaObservation& o = obs[i];
    double r[2];
    model.template Residual<double>(model.x.data(), zero.data(), o, r);
    ObservationResidual res;
    res.frame_index = frame_ids[o.frame];
    res.view = o.view;
    res.point_id = o.point_id;
    res.pixel_px = o.pixel;
    res.residual_px = Eigen::Vector2d(r[0], r[1]);
    res.outlier = !o.active;
    fit.residuals.push_back(res);
    if (!o.active) continue;
    const int v = static_cast<int>(o.view);
    ss[v] += r[0] * r[0] + r[1] * r[1];
    total += r[0] * r[0] + r[1] * r[1];
    fit.num_points[v] += 1;
    fit.dof_used[v] += cov.leverage[i];
  }
  for (int v = 0; v < 2; ++v) {
    fit.rms_px[v] = fit.num_points[v] ? std::sqrt(ss[v] / fit.num_points[v]) : 0;
  }
  fit.num_parameters = num_parameters;
  fit.num_residuals = 2 * (fit.num_points[0] + fit.num_points[1]);
  fit.sigma_px = std::sqrt(total / std::max(1, fit.num_residuals - num_parameters));
  fit.frame_indices = frame_ids;
  fit.cam_from_object = model.cam_from_object;
}

}  // namespace

CalibrationResult Calibrate(const CalibObject& object, const Intrinsics& sensor,
                            const std::vector<FrameObservations>& frames,
                            const CalibrationOptions& options) {
  CalibrationResult result;
  // 1. Gather the observations per frame; unknown ids are bad input.
  std::vector<FrameData> data;
  std::array<int, 2> best_count{0, 0};
  for (const FrameObservations& f : frames) {
    FrameData d;
    d.frame_index = f.frame_index;
    for (int v = 0; v < 2; ++v) {
      for (const PointObservation& p : f.views[v]) {
        auto it = object.points_mm.find(p.point_id);
        if (it == object.points_mm.end()) {
          throw InputError(FrameView(f.frame_index, static_cast<View>(v)) + ": point id " +
                           std::to_string(p.point_id) + " is not in the calibration object '" +
                           object.name + "'");
        }
        if (!p.pixel_px.allFinite()) {
          throw InputError(FrameView(f.frame_index, static_cast<View>(v)) + ": point " +
                           std::to_string(p.point_id) + " has a non-finite position");
        }
        d.points[v].push_back(it->second);
        d.pixels[v].push_back(p.pixel_px);
        d.ids[v].push_back(p.point_id);
      }
      best_count[v] = std::max(best_count[v], static_cast<int>(d.points[v].size()));
    }
    const int total = static_cast<int>(d.points[0].size() + d.points[1].size());
    if (total < options.min_points_per_frame) {
      result.warnings.push_back("frame " + std::to_string(f.frame_index) + " skipped: only " +
                                std::to_string(total) + " points");
      continue;
    }
    data.push_back(std::move(d));
  }
  for (int v = 0; v < 2; ++v) {
    if (best_count[v] < 6) {
      throw InputError(std::string(ViewName(static_cast<View>(v))) + " view: at most " +
                       std::to_string(best_count[v]) +
                       " points seen in any frame; the calibration needs at least 6 "
                       "non-coplanar points in one frame in each view");
    }
  }
  // 2. Reference frame: the one seeing most points in its poorer view, both views >= 6 and
  //    non-coplanar.
  int ref = -1, ref_score = -1;
  for (size_t i = 0; i < data.size(); ++i) {
    const int score =
        static_cast<int>(std::min(data[i].points[0].size(), data[i].points[1].size()));
    if (score < 6) continue;
    if (NonPlanarity(data[i].points[0]) < 1e-3 || NonPlanarity(data[i].points[1]) < 1e-3) continue;
    if (score > ref_score) {
      ref_score = score;
      ref = static_cast<int>(i);
    }
  }
  if (ref < 0) {
    // Produce the specific error of the best frame (coplanar or too few).
    for (size_t i = 0; i < data.size(); ++i) {
      for (int v = 0; v < 2; ++v) {
        if (data[i].points[v].size() >= 6) {
          SolveDlt(data[i].points[v], data[i].pixels[v],
                   FrameView(data[i].frame_index, static_cast<View>(v)));
        }
      }
    }
    throw InputError("no frame sees at least 6 non-coplanar points in both views at once");
  }
  const FrameData& rf = data[ref];
  result.reference_frame_index = rf.frame_index;
  std::array<ViewCamera, 2> dlt_cam;
  for (int v = 0; v < 2; ++v) {
    const View view = static_cast<View>(v);
    const DltEstimate e = SolveDlt(rf.points[v], rf.pixels[v], FrameView(rf.frame_index, view));
    dlt_cam[v] = DecomposeProjection(e.projection, rf.points[v], sensor.width_px, sensor.height_px);
    // Plausibility first: a DLT that does not determine the camera gives garbage
    // intrinsics (and a random determinant).
    const Intrinsics& ki = dlt_cam[v].intrinsics;
    const bool plausible = ki.fx_px > 0 && ki.fy_px > 0 &&
                           std::abs(std::log(ki.fx_px / ki.fy_px)) < 0.3 &&
                           std::abs(dlt_cam[v].skew_px) < 0.05 * ki.fx_px &&
                           ki.cx_px > -0.5 * sensor.width_px && ki.cx_px < 1.5 * sensor.width_px &&
                           ki.cy_px > -0.5 * sensor.height_px && ki.cy_px < 1.5 * sensor.height_px;
    if (!plausible) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "fx %.1f, fy %.1f, skew %.1f, cx %.1f, cy %.1f px", ki.fx_px,
                    ki.fy_px, dlt_cam[v].skew_px, ki.cx_px, ki.cy_px);
      throw InputError(FrameView(rf.frame_index, view) +
                       ": degenerate pose: the DLT gives implausible intrinsics (" + buf +
                       "); the object is too small, too far or too oblique in this frame: "
                       "show it larger and facing both views");
    }
    const double det = dlt_cam[v].cam_from_world.leftCols<3>().determinant();
    if (view == View::kFront && det < 0) {
      throw InputError(FrameView(rf.frame_index, view) +
                       ": the front view is a mirror image (determinant -1): are the front "
                       "and profile regions of the rig swapped?");
    }
    if (view == View::kProfile && det > 0) {
      throw InputError(FrameView(rf.frame_index, view) +
                       ": the profile view is not a mirror image (determinant +1): are the "
                       "front and profile regions of the rig swapped?");
    }
  }
  result.dlt_initial = dlt_cam;
  // 3. Mirror from the two DLT cameras (object frame of the reference frame): the profile
  //    camera is the front camera composed with the reflection x -> D x + 2 d n.
  const Eigen::Matrix3d rf_rot = dlt_cam[0].cam_from_world.leftCols<3>();
  const Eigen::Vector3d rf_t = dlt_cam[0].cam_from_world.col(3);
  const Eigen::Matrix3d refl = rf_rot.transpose() * dlt_cam[1].cam_from_world.leftCols<3>();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (refl + refl.transpose()));
  Eigen::Vector3d n_obj = es.eigenvectors().col(0);  // eigenvalue -1
  const double d_obj =
      0.5 * n_obj.dot(rf_rot.transpose() * (dlt_cam[1].cam_from_world.col(3) - rf_t));
  Eigen::Vector3d n_cam = rf_rot * n_obj;
  double d_cam = d_obj + n_cam.dot(rf_t);
  if (d_cam > 0) {  // orient the normal towards the camera side: offset negative
    n_cam = -n_cam;
    d_cam = -d_cam;
  }
  // 4. Initial camera for the mirror model: the mean of the two DLT cameras.
  ViewCamera cam0;
  cam0.intrinsics = sensor;
  cam0.intrinsics.fx_px = 0.5 * (dlt_cam[0].intrinsics.fx_px + dlt_cam[1].intrinsics.fx_px);
  cam0.intrinsics.fy_px = 0.5 * (dlt_cam[0].intrinsics.fy_px + dlt_cam[1].intrinsics.fy_px);
  cam0.intrinsics.cx_px = 0.5 * (dlt_cam[0].intrinsics.cx_px + dlt_cam[1].intrinsics.cx_px);
  cam0.intrinsics.cy_px = 0.5 * (dlt_cam[0].intrinsics.cy_px + dlt_cam[1].intrinsics.cy_px);
  cam0.intrinsics.k1 = cam0.intrinsics.k2 = cam0.intrinsics.p1 = cam0.intrinsics.p2 =
      cam0.intrinsics.k3 = 0;
  // 5. The object's pose per frame by PnP in the view that sees more points.
  Plane mirror0;
  mirror0.normal = n_cam;
  mirror0.offset_mm = d_cam;
  const Eigen::Matrix3d dm = mirror0.ReflectionLinear();
  std::vector<Rigid3> poses;
  std::vector<int> frame_ids;
  std::vector<const FrameData*> used;
  for (size_t i = 0; i < data.size(); ++i) {
    const FrameData& f = data[i];
    Rigid3 pose;
    if (static_cast<int>(i) == ref) {
      pose.rotation = rf_rot;
      pose.translation = rf_t;
    } else {
      const bool use_front = f.points[0].size() >= f.points[1].size();
      Eigen::Matrix3d a;
      Eigen::Vector3d t;
      if (!PnP(f, use_front ? View::kFront : View::kProfile, cam0, !use_front, a, t)) {
        result.warnings.push_back("frame " + std::to_string(f.frame_index) +
                                  " skipped: its object pose could not be found");
        continue;
      }
      if (use_front) {
        pose.rotation = a;
        pose.translation = t;
      } else {  // virtual = D (R x + t) + 2 d n
        pose.rotation = dm * a;
        pose.translation = dm * (t - mirror0.ReflectionTranslation());
      }
    }
    poses.push_back(pose);
    frame_ids.push_back(f.frame_index);
    used.push_back(&f);
  }
  std::vector<BaObservation> obs;
  for (size_t fi = 0; fi < used.size(); ++fi) {
    for (int v = 0; v < 2; ++v) {
      for (size_t k = 0; k < used[fi]->points[v].size(); ++k) {
        BaObservation o;
        o.frame = static_cast<int>(fi);
        o.view = static_cast<View>(v);
        o.point_id = used[fi]->ids[v][k];
        o.point_in_object = used[fi]->points[v][k];
        o.pixel = used[fi]->pixels[v][k];
        obs.push_back(o);
      }
    }
  }
  const int nf = static_cast<int>(used.size());

  // 6. Mirror model bundle adjustment.
  {
    MirrorBa m;
    m.x.setZero();
    m.x(0) = cam0.intrinsics.fx_px;
    m.x(1) = cam0.intrinsics.fy_px;
    m.x(2) = cam0.intrinsics.cx_px;
    m.x(3) = cam0.intrinsics.cy_px;
    m.x(11) = d_cam;
    m.n0 = n_cam;
    OrthonormalBasisCompletion(m.n0, m.e1, m.e2);
    m.cam_from_object = poses;
    std::array<bool, MirrorBa::kGlobal> fixed{};
    fixed[8] = !options.estimate_k3;
    // First without distortion (robust start), then with it.
    std::array<bool, MirrorBa::kGlobal> no_dist = fixed;
    for (int i = 4; i <= 8; ++i) no_dist[i] = true;
    std::vector<BaObservation> obs_m = obs;
    {
      LmOptions lm;
      lm.max_iterations = 30;
      LmSolver<MirrorBa>(m, obs_m, no_dist).Solve(lm);
    }
    const internal::LmSummary s = SolveWithOutliers(m, obs_m, fixed, options);
    ModelFit& fit = result.mirror;
    fit.name = "mirror";
    fit.iterations = s.iterations;
    fit.converged = s.converged;
    const int np = MirrorBa::kGlobal - (options.estimate_k3 ? 0 : 1) + 6 * nf;
    Summarise(m, obs_m, fixed, frame_ids, np, fit);
    Intrinsics k = sensor;
    k.fx_px = m.x(0);
    k.fy_px = m.x(1);
    k.cx_px = m.x(2);
    k.cy_px = m.x(3);
    k.k1 = m.x(4);
    k.k2 = m.x(5);
    k.p1 = m.x(6);
    k.p2 = m.x(7);
    k.k3 = m.x(8);
    result.camera = k;
    result.mirror_in_cam = m.MirrorPlane();
    MirrorRig rig;
    rig.camera = k;
    rig.mirror_in_world = result.mirror_in_cam;
    fit.cameras = ViewCamerasOf(rig);
    result.mirror_to_axis_deg =
        std::asin(std::min(1.0, std::abs(result.mirror_in_cam.normal.z()))) * 180 /
        std::numbers::pi;
    LmSolver<MirrorBa> solver(m, obs_m, fixed);
    const internal::LmCovariance cov = solver.Covariance();
    const double var = fit.sigma_px * fit.sigma_px;
    const double sa = std::sqrt(std::max(0.0, var * cov.inverse_normal(9, 9)));
    const double sb = std::sqrt(std::max(0.0, var * cov.inverse_normal(10, 10)));
    result.mirror_normal_sigma_deg = std::hypot(sa, sb) * 180 / std::numbers::pi;
    if (!std::isfinite(result.mirror_normal_sigma_deg) || result.mirror_normal_sigma_deg > 1.0) {
      throw InputError(
          "degenerate pose: the calibration frames do not determine the mirror "
          "plane (normal uncertainty " +
          std::to_string(result.mirror_normal_sigma_deg) +
          " deg); show the object in more positions and orientations");
    }
  }
  // 7. Two independent cameras.
  {
    TwoDltBa m;
    m.x.setZero();
    const auto kf = IntrinsicParams(dlt_cam[0]);
    const auto kp = IntrinsicParams(dlt_cam[1]);
    for (int i = 0; i < kNumIntrinsicParams; ++i) {
      m.x(i) = kf[i];
      m.x(10 + i) = kp[i];
    }
    // Profile camera in the front camera's frame: [A_p | t_p] composed with the inverse of
    // the reference frame's front pose.
    const Eigen::Matrix3d ap = dlt_cam[1].cam_from_world.leftCols<3>();
    const Eigen::Vector3d tp = dlt_cam[1].cam_from_world.col(3);
    m.a0 = ap * rf_rot.transpose();
    m.t0 = tp - m.a0 * rf_t;
    m.cam_from_object = poses;
    std::array<bool, TwoDltBa::kGlobal> fixed{};
    fixed[9] = fixed[19] = !options.estimate_k3;
    std::array<bool, TwoDltBa::kGlobal> no_dist = fixed;
    for (int i = 5; i <= 9; ++i) no_dist[i] = no_dist[10 + i] = true;
    std::vector<BaObservation> obs_d = obs;
    {
      LmOptions lm;
      lm.max_iterations = 30;
      LmSolver<TwoDltBa>(m, obs_d, no_dist).Solve(lm);
    }
    const internal::LmSummary s = SolveWithOutliers(m, obs_d, fixed, options);
    ModelFit& fit = result.two_dlt;
    fit.name = "two-dlt";
    fit.iterations = s.iterations;
    fit.converged = s.converged;
    const int np = TwoDltBa::kGlobal - (options.estimate_k3 ? 0 : 2) + 6 * nf;
    Summarise(m, obs_d, fixed, frame_ids, np, fit);
    for (int v = 0; v < 2; ++v) {
      fit.cameras[v].intrinsics = sensor;
      SetIntrinsicParams(m.x.data() + 10 * v, fit.cameras[v]);
    }
    fit.cameras[0].cam_from_world.setIdentity();
    fit.cameras[1].cam_from_world.leftCols<3>() = m.a0;
    fit.cameras[1].cam_from_world.col(3) = m.t0;
  }
  // 8. Which model.
  const double ratio = result.mirror.sigma_px / std::max(result.two_dlt.sigma_px, 1e-12);
  const bool dlt_fits_better = result.two_dlt.sigma_px < result.mirror.sigma_px;
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "residual sigma per coordinate (corrected for the parameters): mirror %.4f px "
                "with %d parameters, two-dlt %.4f px with %d parameters (ratio %.3f)",
                result.mirror.sigma_px, result.mirror.num_parameters, result.two_dlt.sigma_px,
                result.two_dlt.num_parameters, ratio);
  if (ratio <= options.mirror_acceptance_ratio) {
    result.used = "mirror";
    result.choice_reason =
        std::string(dlt_fits_better ? "two-dlt fits slightly better" : "mirror fits better") +
        "; " + buf + "; the mirror model explains the data and has fewer parameters: used";
  } else {
    result.used = "two-dlt";
    result.choice_reason = std::string("two-dlt fits better; ") + buf +
                           "; the mirror model does not explain the data (is the mirror "
                           "flat, is it one mirror?): two-dlt used";
  }
  return result;
}

}  // namespace artiface::calib
