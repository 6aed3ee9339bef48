// Calibration on exactly projected points with Gaussian noise (no images): the models must
// recover the station, reach the noise floor and triangulate within the accuracy target.
#include "calib/calibrate.h"

#include <cmath>
#include <numbers>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calib/dlt.h"
#include "calib/triangulate.h"
#include "tests/calib/alignment.h"
#include "tests/calib/synthetic_points.h"
#include "util/error.h"

namespace artiface::calib {
namespace {

using ::testing::HasSubstr;
using testing::ObserveSequence;
using testing::StationRig;
using testing::TwoFaceObject;

double Rms(const std::vector<Eigen::Vector2d>& v) {
  double s = 0;
  for (const auto& x : v) s += x.squaredNorm();
  return std::sqrt(s / static_cast<double>(v.size()));
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / std::numbers::pi;
}

/// Points through the face volume (a 15 cm cube around the face centre) seen in both views.
std::vector<Eigen::Vector3d> VolumePoints(const MirrorRig& rig) {
  std::vector<Eigen::Vector3d> out;
  for (double x = -150; x <= -10.1; x += 20) {
    for (double y = -70; y <= 70; y += 20) {
      for (double z = 530; z <= 670; z += 20) {
        const Eigen::Vector3d p(x, y, z);
        auto f = Project(rig, View::kFront, p);
        auto s = Project(rig, View::kProfile, p);
        if (f && s && rig.front.Contains(*f) && rig.profile.Contains(*s)) out.push_back(p);
      }
    }
  }
  return out;
}

/// 3D errors of triangulating the volume points (exact images) with `cams`: raw (in the
/// camera frame) and after the best rigid alignment (the shape's accuracy).
testing::PointErrors VolumeError(const MirrorRig& rig, const std::array<ViewCamera, 2>& cams) {
  const std::vector<Eigen::Vector3d> pts = VolumePoints(rig);
  EXPECT_GT(pts.size(), 300u);
  std::vector<Eigen::Vector3d> est;
  for (const auto& p : pts) {
    const Triangulation t = TriangulatePoint(cams, *Project(rig, View::kFront, p),
                                             *Project(rig, View::kProfile, p), 0.05);
    EXPECT_TRUE(t.valid);
    est.push_back(t.point_mm);
  }
  return testing::ComparePoints(est, pts);
}

TEST(Dlt, RecoversCameraAndMirrorDeterminant) {
  MirrorRig rig = StationRig();
  rig.camera.k1 = rig.camera.k2 = rig.camera.p1 = rig.camera.p2 = 0;
  const CalibObject obj = TwoFaceObject();
  const Rigid3 pose = testing::WorldFromObject(3, 10);
  for (View v : {View::kFront, View::kProfile}) {
    std::vector<Eigen::Vector3d> pts;
    std::vector<Eigen::Vector2d> px;
    for (const auto& [id, p] : obj.points_mm) {
      pts.push_back(p);
      px.push_back(*Project(rig, v, pose * p));
    }
    const DltEstimate e = SolveDlt(pts, px, "test");
    EXPECT_LT(e.rms_px, 1e-6);
    const ViewCamera c = DecomposeProjection(e.projection, pts, 1280, 720);
    EXPECT_NEAR(c.intrinsics.fx_px, rig.camera.fx_px, 1e-5);
    EXPECT_NEAR(c.intrinsics.fy_px, rig.camera.fy_px, 1e-5);
    EXPECT_NEAR(c.intrinsics.cx_px, rig.camera.cx_px, 1e-5);
    EXPECT_NEAR(c.skew_px, 0, 1e-5);
    EXPECT_NEAR(c.cam_from_world.leftCols<3>().determinant(), v == View::kFront ? 1 : -1, 1e-9);
    // cam_from_object = rig view matrix composed with the object's pose.
    Eigen::Matrix4d wo = Eigen::Matrix4d::Identity();
    wo.topLeftCorner<3, 3>() = pose.rotation;
    wo.topRightCorner<3, 1>() = pose.translation;
    const Eigen::Matrix<double, 3, 4> expected = rig.CamFromWorld(v) * wo;
    EXPECT_LT((c.cam_from_world - expected).norm(), 1e-6);
  }
}

TEST(Dlt, RejectsCoplanarAndTooFewPoints) {
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> px;
  for (int i = 0; i < 9; ++i) {
    pts.emplace_back(i % 3 * 10.0, i / 3 * 10.0, 0);
    px.emplace_back(100 + i % 3 * 20.0 + 0.1 * i, 100 + i / 3 * 20.0);
  }
  try {
    SolveDlt(pts, px, "front view, frame 4");
    FAIL() << "coplanar points accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("front view, frame 4"));
    EXPECT_THAT(e.what(), HasSubstr("coplanar"));
    EXPECT_THAT(e.what(), HasSubstr("non-planar calibration object"));
    EXPECT_THAT(e.what(), HasSubstr("known intrinsics"));
  }
  pts.resize(5);
  px.resize(5);
  EXPECT_THROW(SolveDlt(pts, px, "x"), InputError);
}

struct SequenceFit {
  MirrorRig rig;
  CalibrationResult result;
  std::vector<Eigen::Vector2d> noise_front, noise_profile;
};

SequenceFit FitSequence(double sigma_px, int frames, unsigned seed) {
  SequenceFit s;
  s.rig = StationRig();
  const CalibObject obj = TwoFaceObject();
  const auto obs =
      ObserveSequence(s.rig, obj, frames, sigma_px, seed, &s.noise_front, &s.noise_profile);
  Intrinsics guess;  // 1280x720, fx 1000: far from the truth, only the size matters
  s.result = Calibrate(obj, guess, obs);
  return s;
}

TEST(Calibrate, MirrorModelRecoversStationAndReachesNoiseFloor) {
  const SequenceFit s = FitSequence(0.05, 20, 7);
  const CalibrationResult& r = s.result;
  ASSERT_TRUE(r.mirror.converged);
  EXPECT_EQ(r.used, "mirror") << r.choice_reason;
  // Mirror plane within 0.05 degrees (here far better), offset within 0.05 mm.
  const double angle = AngleDeg(r.mirror_in_cam.normal, s.rig.mirror_in_world.normal);
  EXPECT_LT(angle, 0.05);
  EXPECT_NEAR(r.mirror_in_cam.offset_mm, s.rig.mirror_in_world.offset_mm, 0.05);
  EXPECT_NEAR(r.camera.fx_px, s.rig.camera.fx_px, 2.0);
  EXPECT_NEAR(r.camera.cx_px, s.rig.camera.cx_px, 2.0);
  EXPECT_NEAR(r.camera.k1, s.rig.camera.k1, 0.02);
  EXPECT_NEAR(r.mirror_to_axis_deg, 45.0, 1.0);
  // The normal's covariance-based uncertainty explains its error (within 4 sigma).
  EXPECT_LT(angle, 4 * r.mirror_normal_sigma_deg + 1e-4);
  // Per view: RMS within 10 % of the floor the noise alone gives.
  const std::array<double, 2> noise_rms{Rms(s.noise_front), Rms(s.noise_profile)};
  for (int v = 0; v < 2; ++v) {
    const double floor =
        noise_rms[v] * std::sqrt(1 - r.mirror.dof_used[v] / (2.0 * r.mirror.num_points[v]));
    EXPECT_NEAR(r.mirror.rms_px[v] / floor, 1.0, 0.10) << "view " << v;
  }
  // No outliers in Gaussian data (5 sigma).
  int outliers = 0;
  for (const auto& o : r.mirror.residuals) outliers += o.outlier;
  EXPECT_LE(outliers, 1);
  // 3D error through the face volume.
  const testing::PointErrors err_mirror = VolumeError(s.rig, r.mirror.cameras);
  const testing::PointErrors err_dlt = VolumeError(s.rig, r.two_dlt.cameras);
  std::printf(
      "3D RMS error (aligned / raw camera frame): mirror %.4f / %.4f mm, two-dlt %.4f / %.4f "
      "mm; mirror angle error %.5f deg\n",
      err_mirror.aligned_rms_mm, err_mirror.raw_rms_mm, err_dlt.aligned_rms_mm, err_dlt.raw_rms_mm,
      angle);
  EXPECT_LT(err_mirror.aligned_rms_mm, 0.05);
  // The raw error is dominated by the principal point's uncertainty (a rotation of the
  // whole reconstruction about the camera); it shrinks with more frames.
  EXPECT_LT(err_mirror.raw_rms_mm, 0.3);
  EXPECT_LE(err_mirror.aligned_rms_mm, err_dlt.aligned_rms_mm);
  EXPECT_LE(err_mirror.raw_rms_mm, err_dlt.raw_rms_mm);
}

TEST(Calibrate, TwoDltModelAlsoReachesTheFloor) {
  const SequenceFit s = FitSequence(0.05, 20, 11);
  const ModelFit& d = s.result.two_dlt;
  ASSERT_TRUE(d.converged);
  EXPECT_NEAR(d.cameras[1].cam_from_world.leftCols<3>().determinant(), -1, 1e-9);
  const std::array<double, 2> noise_rms{Rms(s.noise_front), Rms(s.noise_profile)};
  for (int v = 0; v < 2; ++v) {
    const double floor = noise_rms[v] * std::sqrt(1 - d.dof_used[v] / (2.0 * d.num_points[v]));
    EXPECT_NEAR(d.rms_px[v] / floor, 1.0, 0.10) << "view " << v;
  }
  EXPECT_LT(VolumeError(s.rig, d.cameras).aligned_rms_mm, 0.05);
}

TEST(Calibrate, RejectsAndReportsOutliers) {
  MirrorRig rig = StationRig();
  const CalibObject obj = TwoFaceObject();
  auto obs = ObserveSequence(rig, obj, 12, 0.05, 3, nullptr, nullptr);
  obs[2].views[0][5].pixel_px += Eigen::Vector2d(3.0, -2.0);  // a mis-detection
  const int bad_id = obs[2].views[0][5].point_id;
  obs[7].views[1][3].pixel_px += Eigen::Vector2d(0, 1.5);
  const int bad_id2 = obs[7].views[1][3].point_id;
  const CalibrationResult r = Calibrate(obj, Intrinsics{}, obs);
  std::vector<std::tuple<int, View, int>> outliers;
  for (const auto& o : r.mirror.residuals) {
    if (o.outlier) outliers.emplace_back(o.frame_index, o.view, o.point_id);
  }
  EXPECT_THAT(outliers, ::testing::Contains(std::make_tuple(2, View::kFront, bad_id)));
  EXPECT_THAT(outliers, ::testing::Contains(std::make_tuple(7, View::kProfile, bad_id2)));
  EXPECT_LE(outliers.size(), 3u);
  EXPECT_LT(r.mirror.rms_px[0], 0.1);
}

TEST(Calibrate, BadInputGivesClearErrors) {
  const MirrorRig rig = StationRig();
  const CalibObject obj = TwoFaceObject();
  const auto obs = ObserveSequence(rig, obj, 6, 0.05, 5, nullptr, nullptr);
  auto error_of = [&](const CalibObject& o, const std::vector<FrameObservations>& f) {
    try {
      Calibrate(o, Intrinsics{}, f);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  // Fewer than 6 points in the profile view.
  auto few = obs;
  for (auto& f : few) f.views[1].resize(std::min<size_t>(f.views[1].size(), 5));
  EXPECT_THAT(error_of(obj, few), HasSubstr("profile view: at most 5 points"));
  // An id not in the object.
  auto unknown = obs;
  unknown[1].views[0][0].point_id = 999;
  EXPECT_THAT(error_of(obj, unknown), HasSubstr("front view, frame 1: point id 999"));
  // Coplanar object: only the first face, seen in both views.
  CalibObject flat = obj;
  std::vector<FrameObservations> flat_obs = obs;
  for (auto& [id, p] : flat.points_mm) p.x() = 0.3 * p.y();  // every point on one plane
  EXPECT_THAT(error_of(flat, flat_obs), HasSubstr("coplanar"));
  // Swapped regions: the front view is a mirror image.
  auto swapped = obs;
  for (auto& f : swapped) std::swap(f.views[0], f.views[1]);
  EXPECT_THAT(error_of(obj, swapped), HasSubstr("swapped"));
}

TEST(Calibrate, DegeneratePoseIsAClearError) {
  // The object 40 times smaller (a 2 mm box, a few pixels across): its images do not
  // determine the cameras.
  const MirrorRig rig = StationRig();
  CalibObject tiny = TwoFaceObject();
  for (auto& [id, p] : tiny.points_mm) p *= 1.0 / 40;
  std::vector<FrameObservations> obs =
      ObserveSequence(rig, TwoFaceObject(), 4, 0.0, 1, nullptr, nullptr);
  // Re-observe the tiny object at the same poses, with 0.3 px of noise.
  std::mt19937 rng(2);
  std::normal_distribution<double> g(0, 0.3);
  for (size_t k = 0; k < obs.size(); ++k) {
    const Rigid3 pose = testing::WorldFromObject(static_cast<int>(k), 4);
    for (int v = 0; v < 2; ++v) {
      for (auto& o : obs[k].views[v]) {
        o.pixel_px = *Project(rig, static_cast<View>(v), pose * tiny.Point(o.point_id)) +
                     Eigen::Vector2d(g(rng), g(rng));
      }
    }
  }
  try {
    Calibrate(tiny, Intrinsics{}, obs);
    FAIL() << "a degenerate configuration was calibrated";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("degenerate"));
    EXPECT_THAT(e.what(), HasSubstr("view, frame"));
  }
}

TEST(Triangulate, CovarianceMatchesMonteCarlo) {
  const MirrorRig rig = StationRig();
  const auto cams = ViewCamerasOf(rig);
  const Eigen::Vector3d p(-70, 20, 610);
  const Eigen::Vector2d f = *Project(rig, View::kFront, p), s = *Project(rig, View::kProfile, p);
  const double sigma = 0.1;
  const Triangulation exact = TriangulatePoint(cams, f, s, sigma);
  EXPECT_LT((exact.point_mm - p).norm(), 1e-9);
  EXPECT_LT(exact.rms_residual_px, 1e-9);
  std::mt19937 rng(1);
  std::normal_distribution<double> g(0, sigma);
  double se = 0, sr = 0;
  const int trials = 400;
  for (int i = 0; i < trials; ++i) {
    const Triangulation t = TriangulatePoint(cams, f + Eigen::Vector2d(g(rng), g(rng)),
                                             s + Eigen::Vector2d(g(rng), g(rng)), sigma);
    se += (t.point_mm - p).squaredNorm();
    sr += t.rms_residual_px * t.rms_residual_px;
  }
  const double rms3d = std::sqrt(se / trials);
  EXPECT_NEAR(rms3d / exact.uncertainty_mm, 1.0, 0.15);
  // 4 residuals, 3 unknowns: E[rms^2] = sigma^2 (4 - 3) / 2.
  EXPECT_NEAR(std::sqrt(sr / trials) / (sigma * std::sqrt(0.5)), 1.0, 0.15);
}

// Each view with its own noise (the profile's three times the front's): the triangulation
// weighted by view has the covariance it predicts, and is nearer the truth than the one that
// weighs both views alike.
TEST(Triangulate, WeightsEachViewByItsOwnNoise) {
  const MirrorRig rig = StationRig();
  const auto cams = ViewCamerasOf(rig);
  const Eigen::Vector3d p(-70, 20, 610);
  const Eigen::Vector2d f = *Project(rig, View::kFront, p), s = *Project(rig, View::kProfile, p);
  const std::array<double, 2> sigma{0.03, 0.09};
  const Triangulation exact = TriangulatePoint(cams, f, s, sigma);
  EXPECT_LT((exact.point_mm - p).norm(), 1e-9);
  std::mt19937 rng(2);
  std::normal_distribution<double> g(0, 1);
  double se_weighted = 0, se_alike = 0;
  const int trials = 2000;
  for (int i = 0; i < trials; ++i) {
    const Eigen::Vector2d fi = f + sigma[0] * Eigen::Vector2d(g(rng), g(rng));
    const Eigen::Vector2d si = s + sigma[1] * Eigen::Vector2d(g(rng), g(rng));
    se_weighted += (TriangulatePoint(cams, fi, si, sigma).point_mm - p).squaredNorm();
    se_alike += (TriangulatePoint(cams, fi, si, 0.05).point_mm - p).squaredNorm();
  }
  const double rms_weighted = std::sqrt(se_weighted / trials);
  EXPECT_NEAR(rms_weighted / exact.uncertainty_mm, 1.0, 0.15);
  EXPECT_LT(rms_weighted, 0.98 * std::sqrt(se_alike / trials));
  std::printf(
      "per-view noise 0.03 / 0.09 px: weighted RMS %.4f mm (predicted %.4f), alike %.4f mm\n",
      rms_weighted, exact.uncertainty_mm, std::sqrt(se_alike / trials));
}

}  // namespace
}  // namespace artiface::calib
