// Per-frame 3D on rendered frames: beads measured by MeasureBead, triangulated with the
// scene's true rig, the head frame from the references and the jaw from the splint, against
// the renderer's ground truth.
#include "tracking/geometry.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <random>

#include <gtest/gtest.h>

#include "calib/view_camera.h"
#include "synth/articulation.h"
#include "synth/scene.h"
#include "tests/tracking/scene_fixture.h"
#include "tracking/beads.h"
#include "tracking/layout.h"
#include "util/error.h"

namespace artiface::tracking {
namespace {

TEST(FitRigid, RecoversAKnownTransformAndReportsTheResidual) {
  calib::Rigid3 truth;
  truth.rotation =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, -0.5).normalized()).toRotationMatrix();
  truth.translation = Eigen::Vector3d(10, -20, 470);
  const std::vector<Eigen::Vector3d> from{{4, 0, 64}, {30, 20, 88}, {56, 40, 36}};
  std::vector<Eigen::Vector3d> to;
  for (const auto& p : from) to.push_back(truth * p);
  RigidFit fit = FitRigid(from, to);
  ASSERT_TRUE(fit.valid);
  EXPECT_LT((fit.to_from_from.rotation - truth.rotation).norm(), 1e-12);
  EXPECT_LT((fit.to_from_from.translation - truth.translation).norm(), 1e-9);
  EXPECT_LT(fit.rms_residual_mm, 1e-9);
  EXPECT_NEAR(fit.to_from_from.rotation.determinant(), 1.0, 1e-12);
  // A displaced point shows in the residual.
  to[0] += Eigen::Vector3d(0, 0, 0.3);
  fit = FitRigid(from, to);
  ASSERT_TRUE(fit.valid);
  EXPECT_GT(fit.rms_residual_mm, 0.05);
  // Collinear points leave a rotation undetermined.
  EXPECT_FALSE(
      FitRigid({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}}, {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}}).valid);
  EXPECT_FALSE(FitRigid({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {1, 0, 0}}).valid);
}

TEST(Layout, ReadsTheSynthLayoutAndNamesBadFields) {
  const synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "l.json");
  EXPECT_EQ(layout.IndicesOf(MarkerKind::kSkin).size(), synth_layout.skin.size());
  EXPECT_EQ(layout.IndicesOf(MarkerKind::kReference).size(), 3u);
  EXPECT_EQ(layout.IndicesOf(MarkerKind::kSplint).size(), synth_layout.splint.size());
  EXPECT_EQ(layout.IndexOf("ref2"), static_cast<int>(synth_layout.skin.size()) + 1);
  EXPECT_LT((layout.incisor_in_splint_mm - synth_layout.incisor_in_splint_mm).norm(), 1e-12);
  // The splint's arms, by marker name in the file, as marker indices here.
  ASSERT_EQ(layout.splint_arms.size(), synth_layout.splint_arms.size());
  for (size_t a = 0; a < layout.splint_arms.size(); ++a)
    for (size_t e = 0; e < 2; ++e)
      EXPECT_EQ(layout.markers[static_cast<size_t>(layout.splint_arms[a][e])].name,
                synth_layout.splint[static_cast<size_t>(synth_layout.splint_arms[a][e])].name);
  EXPECT_DOUBLE_EQ(layout.splint_arm_width_mm, synth_layout.splint_arm_width_mm);
  {
    std::string text = synth::BeadLayoutToJson(synth_layout);
    const size_t at = text.find("\"splint3\"", text.find("\"splint_arms\""));
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 9, "\"skin04\"");
    try {
      TrackingLayoutFromJson(text, "arms.json");
      FAIL() << "expected InputError";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("arms.json: splint_arms[1]"), std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find("'skin04' is not a splint marker"), std::string::npos)
          << e.what();
    }
  }
  try {
    TrackingLayoutFromJson(R"({"format": "artiface-bead-layout", "bead_diameter_mm": 3})",
                           "bad.json");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("bead_bgr"), std::string::npos);
  }
  EXPECT_THROW(TrackingLayoutFromJson("{", "x.json"), InputError);
  EXPECT_THROW(ReadTrackingLayout("/nonexistent/layout.json"), InputError);
}

struct GeometryErrors {
  double sum2_world = 0, sum2_head = 0, sum2_hei = 0, sum2_adv = 0, max_head_fit = 0;
  int n_points = 0, n_head_points = 0, n_frames = 0, n_jaw = 0, frames_without_head = 0;
  double RmsWorld() const { return std::sqrt(sum2_world / n_points); }
  double RmsHead() const { return std::sqrt(sum2_head / n_head_points); }
  double RmsHei() const { return std::sqrt(sum2_hei / n_jaw); }
  double RmsAdv() const { return std::sqrt(sum2_adv / n_jaw); }
};

// Runs the geometry over a short session; `measure(truth, marker, view)` gives the image of
// a marker (or nothing). `render` renders the frames (else truth only).
// With `expected_pose`, the head pose of the previous frame processed is given as the expected
// one (as the tracker does).
template <typename Measure>
GeometryErrors RunGeometry(const char* what, bool render, Measure measure,
                           bool expected_pose = false) {
  synth::SceneOptions options;  // noise sigma 2, blur 0.6 px, head motion on
  const synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  const synth::SceneRenderer scene(synth::DefaultRig(), synth_layout, options);
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "default");
  const auto cameras = calib::ViewCamerasOf(scene.rig());
  const auto session = synth::GenerateSession({"a", "i", "u", "apa"}, 8, 11);
  GeometryErrors e;
  cv::Mat bgr;
  std::optional<calib::Rigid3> previous_pose;
  for (size_t f = 0; f < session.size(); f += 2) {
    const synth::FrameTruth truth = render ? scene.Render(static_cast<int64_t>(f), session[f], bgr)
                                           : scene.Truth(static_cast<int64_t>(f), session[f]);
    std::map<std::string, const synth::PointTruth*> by_name;
    for (const auto& p : truth.points) by_name[p.name] = &p;
    std::vector<MarkerImages> images(layout.markers.size());
    for (size_t i = 0; i < layout.markers.size(); ++i) {
      const synth::PointTruth& p = *by_name.at(layout.markers[i].name);
      for (int v = 0; v < 2; ++v) {
        if (p.visible[v]) images[i].image_px[v] = measure(scene, bgr, p, layout.markers[i], v);
      }
    }
    const FrameGeometry g = ComputeFrameGeometry(
        cameras, layout, images, {}, expected_pose && previous_pose ? &*previous_pose : nullptr);
    previous_pose = truth.world_from_head;
    ++e.n_frames;
    for (size_t i = 0; i < layout.markers.size(); ++i) {
      if (!g.markers[i].valid) continue;
      const synth::PointTruth& p = *by_name.at(layout.markers[i].name);
      e.sum2_world += (g.markers[i].world_mm - p.world_mm).squaredNorm();
      ++e.n_points;
      if (g.head_valid) {
        e.sum2_head += (g.markers[i].head_mm - p.head_mm).squaredNorm();
        ++e.n_head_points;
      }
    }
    if (!g.head_valid) {
      ++e.frames_without_head;
      continue;
    }
    e.max_head_fit = std::max(e.max_head_fit, g.head_fit_rms_mm);
    if (g.jaw_valid) {
      e.sum2_hei += std::pow(g.jaw_hei_mm - truth.measures.jaw_hei, 2);
      e.sum2_adv += std::pow(g.jaw_adv_mm - truth.measures.jaw_adv, 2);
      ++e.n_jaw;
    }
  }
  std::printf(
      "%s: %d frames (%d without head frame, %d with jaw), %d marker points: world RMS %.4f mm, "
      "head frame RMS %.4f mm; head fit RMS max %.4f mm; JawHei RMS %.4f mm, JawAdv RMS "
      "%.4f mm\n",
      what, e.n_frames, e.frames_without_head, e.n_jaw, e.n_points, e.RmsWorld(), e.RmsHead(),
      e.max_head_fit, e.RmsHei(), e.RmsAdv());
  return e;
}

// The geometry alone: the true projections with image noise. With 0.05 px RMS (the detector's
// target) the 3D points are within 0.05 mm, and the jaw measures within 0.1 mm: the layout's
// references and splint markers are spread wide enough (docs/geometry.md).
TEST(FrameGeometry, FromProjectionsWithImageNoiseMatchesTheTruth) {
  std::mt19937 rng(5);
  for (const double sigma_px : {0.05, 0.025}) {
    std::normal_distribution<double> noise(0.0, sigma_px / std::sqrt(2.0));
    const std::string what = "projections + " + std::to_string(sigma_px) + " px RMS";
    const GeometryErrors e =
        RunGeometry(what.c_str(), false,
                    [&](const synth::SceneRenderer&, const cv::Mat&, const synth::PointTruth& p,
                        const MarkerSpec&, int v) -> std::optional<Eigen::Vector2d> {
                      return p.image_px[v] + Eigen::Vector2d(noise(rng), noise(rng));
                    });
    EXPECT_EQ(e.frames_without_head, 0);
    EXPECT_EQ(e.n_jaw, e.n_frames);
    EXPECT_GT(e.n_points, e.n_frames * 30);
    EXPECT_LE(e.RmsWorld(), sigma_px);  // mm per px of noise: about 0.7 here
    EXPECT_LE(e.RmsHead(), 0.1);
    EXPECT_LE(e.RmsHei(), 0.1);
    EXPECT_LE(e.RmsAdv(), 0.1);
  }
}

// Each view with its own image noise, as the detector measures its beads (front 0.03 px RMS;
// the profile's smaller, back-lit beads 0.053 px): the triangulation weighted by view and the
// head and jaw poses refined on the references' and splint markers' images put the markers
// nearer their head-frame truth than the unweighted triangulation and the rigid fits of the 3D
// points, which weigh every direction alike. 4 frames x 150 noise draws, the same draws for both.
TEST(FrameGeometry, PosesRefinedOnTheImagesBeatTheRigidFitOfThePoints) {
  const synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  const synth::SceneRenderer scene(synth::DefaultRig(), synth_layout, synth::SceneOptions{});
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "default");
  const auto cameras = calib::ViewCamerasOf(scene.rig());
  const auto session = synth::GenerateSession({"a", "u"}, 4, 11);
  const std::array<double, 2> sigma_px{0.03, 0.053};
  GeometryOptions plain;
  plain.view_sigma_px = {1, 1};
  plain.refine_on_images = false;
  GeometryOptions refined;
  refined.view_sigma_px = sigma_px;
  GeometryErrors e[2];
  std::mt19937 rng(17);
  std::normal_distribution<double> unit(0.0, 1.0 / std::sqrt(2.0));
  for (size_t f = 0; f < session.size(); f += 2) {
    const synth::FrameTruth truth = scene.Truth(static_cast<int64_t>(f), session[f]);
    std::map<std::string, const synth::PointTruth*> by_name;
    for (const auto& p : truth.points) by_name[p.name] = &p;
    for (int draw = 0; draw < 150; ++draw) {
      std::vector<MarkerImages> images(layout.markers.size());
      for (size_t i = 0; i < layout.markers.size(); ++i) {
        const synth::PointTruth& p = *by_name.at(layout.markers[i].name);
        for (int v = 0; v < 2; ++v)
          if (p.visible[v])
            images[i].image_px[static_cast<size_t>(v)] =
                p.image_px[v] +
                sigma_px[static_cast<size_t>(v)] * Eigen::Vector2d(unit(rng), unit(rng));
      }
      for (int k = 0; k < 2; ++k) {
        const FrameGeometry g = ComputeFrameGeometry(cameras, layout, images, k ? refined : plain);
        ASSERT_TRUE(g.head_valid && g.jaw_valid);
        ++e[k].n_frames;
        ++e[k].n_jaw;
        e[k].sum2_hei += std::pow(g.jaw_hei_mm - truth.measures.jaw_hei, 2);
        e[k].sum2_adv += std::pow(g.jaw_adv_mm - truth.measures.jaw_adv, 2);
        for (size_t i = 0; i < layout.markers.size(); ++i) {
          if (!g.markers[i].valid) continue;
          const synth::PointTruth& p = *by_name.at(layout.markers[i].name);
          e[k].sum2_world += (g.markers[i].world_mm - p.world_mm).squaredNorm();
          ++e[k].n_points;
          e[k].sum2_head += (g.markers[i].head_mm - p.head_mm).squaredNorm();
          ++e[k].n_head_points;
        }
      }
    }
  }
  for (int k = 0; k < 2; ++k)
    std::printf(
        "%s: %d frames, %d marker points: world RMS %.4f mm, head frame RMS %.4f mm; "
        "JawHei RMS %.4f mm, JawAdv RMS %.4f mm\n",
        k ? "weighted by view, poses refined on the images"
          : "unweighted, rigid fits of the 3D points",
        e[k].n_frames, e[k].n_points, e[k].RmsWorld(), e[k].RmsHead(), e[k].RmsHei(),
        e[k].RmsAdv());
  EXPECT_LT(e[1].RmsWorld(), e[0].RmsWorld());
  EXPECT_LT(e[1].RmsHead(), 0.85 * e[0].RmsHead());
  EXPECT_LT(e[1].RmsHei(), e[0].RmsHei());
  EXPECT_LT(e[1].RmsAdv(), e[0].RmsAdv());
}

// Exact projections: the geometry itself adds nothing.
TEST(FrameGeometry, FromExactProjectionsIsExact) {
  const GeometryErrors e = RunGeometry(
      "exact projections", false,
      [&](const synth::SceneRenderer&, const cv::Mat&, const synth::PointTruth& p,
          const MarkerSpec&, int v) -> std::optional<Eigen::Vector2d> { return p.image_px[v]; });
  EXPECT_LE(e.RmsWorld(), 1e-6);
  EXPECT_LE(e.RmsHead(), 1e-6);
  EXPECT_LE(e.RmsHei(), 1e-6);
  EXPECT_LE(e.RmsAdv(), 1e-6);
  EXPECT_LE(e.max_head_fit, 1e-6);
}

// Only two splint markers seen in both views, the third in the front view alone (its profile
// image lost, as the splint's bar often makes it there): the jaw pose from the two 3D points
// and the third's ray. Exact projections give the exact jaw; 0.05 px of image noise keeps
// JawHei and JawAdv within 0.1 mm; a wrong third image (another bead's, 12 px off) gives no
// jaw pose rather than a wrong one.
TEST(FrameGeometry, JawFromTwoSplintPointsAndTheThirdsRay) {
  std::mt19937 rng(9);
  for (const std::string lost : {"splint1", "splint2", "splint3"}) {
    for (const double sigma_px : {0.0, 0.05}) {
      std::normal_distribution<double> noise(0.0, sigma_px / std::sqrt(2.0) + 1e-12);
      const std::string what = lost + " profile image lost, noise " + std::to_string(sigma_px);
      const GeometryErrors e =
          RunGeometry(what.c_str(), false,
                      [&](const synth::SceneRenderer&, const cv::Mat&, const synth::PointTruth& p,
                          const MarkerSpec&, int v) -> std::optional<Eigen::Vector2d> {
                        if (p.name == lost && v == 1) return std::nullopt;
                        return p.image_px[v] + Eigen::Vector2d(noise(rng), noise(rng));
                      });
      EXPECT_EQ(e.n_jaw, e.n_frames) << what;
      EXPECT_LE(e.RmsHei(), sigma_px > 0 ? 0.1 : 1e-4) << what;
      EXPECT_LE(e.RmsAdv(), sigma_px > 0 ? 0.1 : 1e-4) << what;
    }
  }
  const GeometryErrors wrong =
      RunGeometry("splint1 front image on another bead", false,
                  [&](const synth::SceneRenderer&, const cv::Mat&, const synth::PointTruth& p,
                      const MarkerSpec&, int v) -> std::optional<Eigen::Vector2d> {
                    if (p.name == "splint1") {
                      if (v == 1) return std::nullopt;
                      return p.image_px[v] + Eigen::Vector2d(12, 0);
                    }
                    return p.image_px[v];
                  });
  EXPECT_EQ(wrong.n_jaw, 0);
}

// Only two references seen in both views, the third in the front view alone: given the
// expected pose (the previous frame's), the head pose from the two 3D points and the third's
// ray. Exact projections give the exact head frame; 0.05 px of image noise keeps the head-frame
// points within 0.1 mm; a wrong third image (12 px off) gives no head frame; without an
// expected pose, none either (the tracker always has one).
TEST(FrameGeometry, HeadFromTwoReferencesAndTheThirdsRay) {
  std::mt19937 rng(4);
  for (const std::string lost : {"ref1", "ref2", "ref3"}) {
    for (const double sigma_px : {0.0, 0.05}) {
      std::normal_distribution<double> noise(0.0, sigma_px / std::sqrt(2.0) + 1e-12);
      const std::string what = lost + " profile image lost, noise " + std::to_string(sigma_px);
      const GeometryErrors e = RunGeometry(
          what.c_str(), false,
          [&](const synth::SceneRenderer&, const cv::Mat&, const synth::PointTruth& p,
              const MarkerSpec&, int v) -> std::optional<Eigen::Vector2d> {
            if (p.name == lost && v == 1) return std::nullopt;
            return p.image_px[v] + Eigen::Vector2d(noise(rng), noise(rng));
          },
          true);
      // The first frame has no previous one.
      EXPECT_EQ(e.frames_without_head, 1) << what;
      EXPECT_LE(e.RmsHead(), sigma_px > 0 ? 0.1 : 1e-4) << what;
      EXPECT_LE(e.RmsHei(), sigma_px > 0 ? 0.1 : 1e-4) << what;
      EXPECT_LE(e.RmsAdv(), sigma_px > 0 ? 0.1 : 1e-4) << what;
    }
  }
  auto drop_ref2_profile = [&](double front_offset_px) {
    return
        [front_offset_px](const synth::SceneRenderer&, const cv::Mat&, const synth::PointTruth& p,
                          const MarkerSpec&, int v) -> std::optional<Eigen::Vector2d> {
          if (p.name != "ref2") return p.image_px[v];
          if (v == 1) return std::nullopt;
          return p.image_px[v] + Eigen::Vector2d(front_offset_px, 0);
        };
  };
  const GeometryErrors wrong =
      RunGeometry("ref2 front image on another bead", false, drop_ref2_profile(12), true);
  EXPECT_EQ(wrong.frames_without_head, wrong.n_frames);
  const GeometryErrors unexpected =
      RunGeometry("ref2 profile lost, no expected pose", false, drop_ref2_profile(0), false);
  EXPECT_EQ(unexpected.frames_without_head, unexpected.n_frames);
}

// Through the bead detector on rendered frames (what it reaches today; see docs/tracking.md).
TEST(FrameGeometry, FromMeasuredBeadsOnRenderedFrames) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> offset(-1.5, 1.5);
  const GeometryErrors e = RunGeometry(
      "measured beads", true,
      [&](const synth::SceneRenderer& scene, const cv::Mat& bgr, const synth::PointTruth& p,
          const MarkerSpec& m, int v) -> std::optional<Eigen::Vector2d> {
        const auto view = static_cast<calib::View>(v);
        BeadPrior prior;
        prior.predicted_px = p.image_px[v] + Eigen::Vector2d(offset(rng), offset(rng));
        prior.radius_px = testing::BeadRadiusPx(scene.rig(), view, p.world_mm, 3.0);
        prior.colour_bgr = m.colour_bgr;
        prior.region = testing::RegionRect(scene.rig(), view);
        prior.shaded_fit = v == 0;  // the front view is lit from the camera's side
        const BeadMeasurement b = MeasureBead(bgr, prior);
        if (!b.found()) return std::nullopt;
        return b.centre_px;
      });
  EXPECT_GT(e.n_points, e.n_frames * 15);
  EXPECT_LE(e.RmsWorld(), 0.15);
  // The references are measured in both views (the layout keeps them off the face's outline):
  // a head frame in most frames. The jaw measures are not yet within the issue's 0.1 mm (the
  // profile view's bead error, docs/tracking.md); these bounds guard what holds today.
  EXPECT_LE(e.frames_without_head, e.n_frames / 4);
  EXPECT_GE(e.n_jaw, e.n_frames / 3);
  EXPECT_LE(e.RmsHei(), 0.3);
  EXPECT_LE(e.RmsAdv(), 0.6);
}

}  // namespace
}  // namespace artiface::tracking
