// Internal to calib/: a compact Levenberg-Marquardt solver for calibration bundle
// adjustment. The unknowns are a block of global parameters (camera, mirror) and one 6-dof
// pose per frame (the calibration object's); each observation's 2 residuals depend on the
// global block and on one frame's pose, so the normal equations are solved by eliminating
// the 6x6 pose blocks (Schur complement). Jacobians are exact, by forward-mode automatic
// differentiation (Eigen's AutoDiffScalar with a fixed-size derivative vector).
#pragma once

#include <array>
#include <cmath>
#include <unsupported/Eigen/AutoDiff>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "calib/camera.h"
#include "calib/view_camera.h"

namespace artiface::calib::internal {

using Vector6d = Eigen::Matrix<double, 6, 1>;

struct BaObservation {
  int frame = 0;  // index into the problem's frames (0..num_frames-1)
  View view = View::kFront;
  int point_id = 0;
  Eigen::Vector3d point_in_object = Eigen::Vector3d::Zero();
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  bool active = true;
};

struct LmOptions {
  int max_iterations = 100;
  double relative_cost_tolerance = 1e-12;
  double step_tolerance = 1e-12;
};

struct LmSummary {
  int iterations = 0;
  double initial_cost = 0;  // 0.5 * sum of squared residuals
  double final_cost = 0;
  bool converged = false;
};

/// The full covariance of the parameters at the solution (global block first, then the
/// frames' poses) up to the residual variance: (J^T J)^-1, and each observation's leverage
/// trace(J_i (J^T J)^-1 J_i^T).
struct LmCovariance {
  Eigen::MatrixXd inverse_normal;
  std::vector<double> leverage;  // per observation (0 for inactive ones)
};

/// Pose of frame f: x_cam = R x_obj + t, updated as R <- SmallRotation(w) R, t <- t + tau.
template <typename T>
Eigen::Matrix<T, 3, 1> ApplyPose(const Rigid3& base, const T* delta, const Eigen::Vector3d& x) {
  const Eigen::Matrix<T, 3, 3> dr = SmallRotation<T>(delta);
  const Eigen::Matrix<T, 3, 1> rx = (base.rotation * x).template cast<T>();
  Eigen::Matrix<T, 3, 1> out = dr * rx;
  for (int i = 0; i < 3; ++i) out(i) += T(base.translation(i)) + delta[3 + i];
  return out;
}

/// Model concept:
///   static constexpr int kGlobal;
///   Eigen::Matrix<double, kGlobal, 1> x;  current global parameters (local deltas at 0)
///   std::vector<Rigid3> cam_from_object;  one per frame
///   template <typename T> void Residual(const T* g, const T* pose_delta,
///                                       const BaObservation& o, T* r) const;
///   void Commit(const Eigen::Matrix<double, kGlobal, 1>& g);  fold local deltas in
/// `fixed[i]` keeps global parameter i at its current value.
template <class Model>
class LmSolver {
 public:
  static constexpr int G = Model::kGlobal;
  static constexpr int N = G + 6;
  using Jet = Eigen::AutoDiffScalar<Eigen::Matrix<double, N, 1>>;
  using VecG = Eigen::Matrix<double, G, 1>;
  using MatG = Eigen::Matrix<double, G, G>;
  using MatG6 = Eigen::Matrix<double, G, 6>;
  using Mat6 = Eigen::Matrix<double, 6, 6>;

  LmSolver(Model& model, const std::vector<BaObservation>& obs, std::array<bool, G> fixed)
      : model_(model), obs_(obs), fixed_(fixed) {}

  double Cost(const VecG& g, const std::vector<Vector6d>& dp) const {
    double c = 0;
    for (const auto& o : obs_) {
      if (!o.active) continue;
      double r[2];
      model_.template Residual<double>(g.data(), dp[o.frame].data(), o, r);
      c += r[0] * r[0] + r[1] * r[1];
    }
    return 0.5 * c;
  }

  /// Residuals and their Jacobians (2 x N: global block then the frame's pose).
  void Linearise(const BaObservation& o, Eigen::Vector2d& r, Eigen::Matrix<double, 2, N>& j) const {
    Jet g[G], p[6], out[2];
    for (int i = 0; i < G; ++i) {
      g[i] = Jet(model_.x(i), N, i);
      if (fixed_[i]) g[i].derivatives().setZero();
    }
    for (int i = 0; i < 6; ++i) p[i] = Jet(0.0, N, G + i);
    model_.template Residual<Jet>(g, p, o, out);
    for (int k = 0; k < 2; ++k) {
      r(k) = out[k].value();
      j.row(k) = out[k].derivatives().transpose();
    }
  }

  LmSummary Solve(const LmOptions& options) {
    const int nf = static_cast<int>(model_.cam_from_object.size());
    LmSummary s;
    std::vector<Vector6d> zero(nf, Vector6d::Zero());
    double cost = Cost(model_.x, zero);
    s.initial_cost = cost;
    double lambda = 1e-4;
    std::vector<Mat6> v(nf);
    std::vector<MatG6> w(nf);
    std::vector<Vector6d> bp(nf), dp(nf);
    for (int it = 0; it < options.max_iterations; ++it) {
      s.iterations = it + 1;
      MatG u = MatG::Zero();
      VecG bg = VecG::Zero();
      for (int f = 0; f < nf; ++f) {
        v[f].setZero();
        w[f].setZero();
        bp[f].setZero();
      }
      Eigen::Vector2d r;
      Eigen::Matrix<double, 2, N> j;
      for (const auto& o : obs_) {
        if (!o.active) continue;
        Linearise(o, r, j);
        const auto jg = j.template leftCols<G>();
        const auto jp = j.template rightCols<6>();
        u.noalias() += jg.transpose() * jg;
        bg.noalias() += jg.transpose() * r;
        v[o.frame].noalias() += jp.transpose() * jp;
        w[o.frame].noalias() += jg.transpose() * jp;
        bp[o.frame].noalias() += jp.transpose() * r;
      }
      for (int i = 0; i < G; ++i) {
        if (fixed_[i]) {
          u.row(i).setZero();
          u.col(i).setZero();
          u(i, i) = 1;
          bg(i) = 0;
        }
      }
      bool accepted = false;
      for (int attempt = 0; attempt < 12 && !accepted; ++attempt) {
        MatG ud = u;
        for (int i = 0; i < G; ++i) ud(i, i) += lambda * u(i, i) + 1e-12;
        VecG rhs = -bg;
        std::vector<Mat6> vinv(nf);
        for (int f = 0; f < nf; ++f) {
          Mat6 vd = v[f];
          for (int i = 0; i < 6; ++i) vd(i, i) += lambda * v[f](i, i) + 1e-12;
          vinv[f] = vd.inverse();
          ud.noalias() -= w[f] * vinv[f] * w[f].transpose();
          rhs.noalias() += w[f] * (vinv[f] * bp[f]);
        }
        const VecG dg = ud.ldlt().solve(rhs);
        for (int f = 0; f < nf; ++f) dp[f] = vinv[f] * (-bp[f] - w[f].transpose() * dg);
        const VecG trial = model_.x + dg;
        const double new_cost = Cost(trial, dp);
        if (std::isfinite(new_cost) && new_cost < cost) {
          accepted = true;
          double step2 = dg.squaredNorm();
          for (int f = 0; f < nf; ++f) step2 += dp[f].squaredNorm();
          model_.Commit(trial);
          for (int f = 0; f < nf; ++f) CommitPose(model_.cam_from_object[f], dp[f]);
          const double decrease = (cost - new_cost) / std::max(cost, 1e-300);
          cost = new_cost;
          lambda = std::max(lambda / 3, 1e-12);
          if (decrease < options.relative_cost_tolerance ||
              std::sqrt(step2) < options.step_tolerance) {
            s.converged = true;
          }
        } else {
          lambda *= 6;
        }
      }
      if (!accepted) {
        s.converged = true;  // no step decreases the cost: at a minimum to machine precision
        break;
      }
      if (s.converged) break;
    }
    s.final_cost = cost;
    return s;
  }

  LmCovariance Covariance() const {
    const int nf = static_cast<int>(model_.cam_from_object.size());
    const int dim = G + 6 * nf;
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(dim, dim);
    Eigen::Vector2d r;
    Eigen::Matrix<double, 2, N> j;
    std::vector<Eigen::Matrix<double, 2, N>> js(obs_.size());
    for (size_t i = 0; i < obs_.size(); ++i) {
      if (!obs_[i].active) continue;
      Linearise(obs_[i], r, j);
      js[i] = j;
      const int pf = G + 6 * obs_[i].frame;
      const auto jg = j.template leftCols<G>();
      const auto jp = j.template rightCols<6>();
      h.topLeftCorner<G, G>() += jg.transpose() * jg;
      h.block(0, pf, G, 6) += jg.transpose() * jp;
      h.block(pf, 0, 6, G) += jp.transpose() * jg;
      h.block(pf, pf, 6, 6) += jp.transpose() * jp;
    }
    for (int i = 0; i < G; ++i) {
      if (fixed_[i]) h(i, i) = 1;
    }
    LmCovariance c;
    c.inverse_normal = h.ldlt().solve(Eigen::MatrixXd::Identity(dim, dim));
    c.leverage.assign(obs_.size(), 0.0);
    for (size_t i = 0; i < obs_.size(); ++i) {
      if (!obs_[i].active) continue;
      const int pf = G + 6 * obs_[i].frame;
      Eigen::Matrix<double, N, N> ci;
      ci.template topLeftCorner<G, G>() = c.inverse_normal.topLeftCorner<G, G>();
      ci.template topRightCorner<G, 6>() = c.inverse_normal.block(0, pf, G, 6);
      ci.template bottomLeftCorner<6, G>() = c.inverse_normal.block(pf, 0, 6, G);
      ci.template bottomRightCorner<6, 6>() = c.inverse_normal.block(pf, pf, 6, 6);
      c.leverage[i] = (js[i] * ci * js[i].transpose()).trace();
    }
    return c;
  }

  static void CommitPose(Rigid3& pose, const Vector6d& d) {
    pose.rotation = SmallRotation<double>(d.data()) * pose.rotation;
    pose.translation += d.tail<3>();
    // Re-orthonormalise against drift.
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(pose.rotation,
                                                Eigen::ComputeFullU | Eigen::ComputeFullV);
    pose.rotation = svd.matrixU() * svd.matrixV().transpose();
  }

 private:
  Model& model_;
  const std::vector<BaObservation>& obs_;
  std::array<bool, G> fixed_;
};

}  // namespace artiface::calib::internal
