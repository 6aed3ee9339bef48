#include "synth/scene.h"

#include <filesystem>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "synth/ground_truth.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::synth {
namespace {

std::filesystem::path TempDir(const std::string& name) {
  const auto dir = std::filesystem::path(ARTIFACE_BINARY_DIR) / "test_tmp" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

SceneOptions SmallOptions() {
  SceneOptions o;
  o.seed = 3;
  o.occlusions.push_back({"skin07", 2, 3, false, calib::View::kProfile});
  o.occlusions.push_back({"skin20", 3, 0, true, std::nullopt});
  return o;
}

TEST(Scene, GroundTruthProjectsToTheStored2DPositions) {
  const auto dir = TempDir("scene_truth");
  const SceneRenderer renderer(DefaultRig(640, 360), DefaultBeadLayout(), SmallOptions());
  const auto session = GenerateSession({"a", "uSu"}, 4, 9);
  {
    TruthWriter writer(dir);
    cv::Mat img;
    for (size_t f = 0; f < session.size(); ++f) {
      writer.Append(renderer.Render(static_cast<int64_t>(f), session[f], img));
    }
  }
  WriteFileAtomically(dir / "rig.json", RigToJson(renderer.rig()));
  // Read everything back from the files, as a tracker would.
  const calib::MirrorRig rig = RigFromJson(ReadFile(dir / "rig.json"), "rig.json");
  const auto rows = ReadTruthPoints(dir / "truth_points.csv");
  ASSERT_EQ(rows.size(), session.size() * (1 + 30 + 32 + 3 + 3));
  double worst = 0;
  int checked = 0, visible_profile = 0;
  for (const auto& r : rows) {
    for (int v = 0; v < 2; ++v) {
      const auto px = calib::Project(rig, static_cast<calib::View>(v), r.world_mm);
      ASSERT_EQ(px.has_value(), r.projects[v]) << r.name << " frame " << r.frame;
      if (!px) continue;
      worst = std::max(worst, (*px - r.image_px[v]).norm());
      ++checked;
      visible_profile += v == 1 && r.visible[v];
    }
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(checked, 400);
  EXPECT_GT(visible_profile, 200);
  // Occlusions: skin07 hidden in the profile in frames 2-3 only; skin20 lost from frame 3.
  for (const auto& r : rows) {
    if (r.name == "skin07") {
      EXPECT_EQ(r.visible[1], r.frame < 2 || r.frame > 3) << r.frame;
    }
    if (r.name == "skin20") {
      EXPECT_EQ(r.lost, r.frame >= 3);
      if (r.frame >= 3) {
        EXPECT_FALSE(r.visible[0] || r.visible[1]);
      }
    }
  }
}

TEST(Scene, HeadFrameTruthIsConsistent) {
  const SceneRenderer renderer(DefaultRig(640, 360), DefaultBeadLayout(), SmallOptions());
  const auto session = GenerateSession({"ipi"}, 6, 2);
  for (size_t f = 0; f < session.size(); ++f) {
    const FrameTruth t = renderer.Truth(static_cast<int64_t>(f), session[f]);
    std::vector<Eigen::Vector3d> head, world;
    for (const auto& p : t.points) {
      EXPECT_LT((t.world_from_head * p.head_mm - p.world_mm).norm(), 1e-9);
      if (p.name.rfind("ref", 0) == 0) {
        head.push_back(p.head_mm);
        world.push_back(p.world_mm);
      }
    }
    // The head frame is recovered from the three references, as docs/geometry.md says.
    const calib::Rigid3 est = RigidFromPoints(head, world);
    EXPECT_LT((est.rotation - t.world_from_head.rotation).norm(), 1e-9);
    EXPECT_LT((est.translation - t.world_from_head.translation).norm(), 1e-6);
    // The measures are those of the head-frame points.
    std::array<Eigen::Vector3d, 30> lips;
    for (int i = 0; i < 30; ++i) lips[i] = t.points[1 + i].head_mm;
    const Measures m = ComputeMeasures(t.points[0].head_mm, lips);
    EXPECT_EQ(m.AsArray(), t.measures.AsArray());
  }
  // The head moves between frames (but only a little).
  const auto a = renderer.WorldFromHead(0), b = renderer.WorldFromHead(40);
  const double moved = (a.translation - b.translation).norm();
  EXPECT_GT(moved, 0.05);
  EXPECT_LT(moved, 5.0);
}

TEST(DrawBead, SilhouetteCentreIsSubPixelExact) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> off(0, 1);
  double worst = 0;
  for (int trial = 0; trial < 40; ++trial) {
    cv::Mat img(40, 40, CV_8UC3, cv::Scalar(0, 0, 0));
    const Eigen::Vector2d c(19 + off(rng), 18 + off(rng));
    const double r = 2.0 + 2.0 * off(rng);
    // Light from the viewer: radially symmetric shading, so the brightness centroid is the
    // silhouette centre.
    DrawBead(img, c, r, cv::Vec3b(200, 200, 200), Eigen::Vector3d(0, 0, -1), 4);
    cv::Mat grey;
    cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
    const cv::Moments m = cv::moments(grey);
    worst = std::max(worst, (Eigen::Vector2d(m.m10 / m.m00, m.m01 / m.m00) - c).norm());
  }
  EXPECT_LT(worst, 0.03);
  // With an oblique light the brightness centroid is biased toward the light (the highlight).
  cv::Mat img(40, 40, CV_8UC3, cv::Scalar(0, 0, 0));
  DrawBead(img, {20, 20}, 3.5, cv::Vec3b(200, 200, 200),
           Eigen::Vector3d(-0.6, -0.5, -0.62).normalized(), 4);
  cv::Mat grey;
  cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  const cv::Moments m = cv::moments(grey);
  EXPECT_LT(m.m10 / m.m00, 19.7);
}

TEST(Scene, RenderingIsDeterministicAndBeadsAppearAtTheirTruth) {
  SceneOptions o;
  o.seed = 11;
  o.effects.noise_sigma_grey = 0;
  o.effects.blur_sigma_px = 0;
  o.effects.lighting_drift_amplitude = 0;
  const auto session = GenerateSession({"e"}, 4, 1);
  const SceneRenderer renderer(DefaultRig(640, 360), DefaultBeadLayout(), o);
  cv::Mat a, b;
  const FrameTruth truth = renderer.Render(1, session[1], a);
  renderer.Render(1, session[1], b);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0);
  // Remove one bead (lost from frame 0): the image changes only around its true positions.
  o.occlusions.push_back({"skin13", 0, 0, true, std::nullopt});
  const SceneRenderer without(DefaultRig(640, 360), DefaultBeadLayout(), o);
  cv::Mat c;
  without.Render(1, session[1], c);
  cv::Mat diff;
  cv::absdiff(a, c, diff);
  cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
  const PointTruth* bead = nullptr;
  for (const auto& p : truth.points)
    if (p.name == "skin13") bead = &p;
  ASSERT_NE(bead, nullptr);
  ASSERT_TRUE(bead->visible[0] && bead->visible[1]);
  for (int v = 0; v < 2; ++v) {
    const calib::ViewRegion& r = renderer.rig().Region(static_cast<calib::View>(v));
    const cv::Moments m = cv::moments(diff(cv::Rect(r.x, r.y, r.width, r.height)));
    ASSERT_GT(m.m00, 0);
    const Eigen::Vector2d centroid(m.m10 / m.m00 + r.x, m.m01 / m.m00 + r.y);
    // The difference is shaded (highlight), hence a loose bound; DrawBead's own test checks
    // the silhouette to 0.03 px.
    EXPECT_LT((centroid - bead->image_px[v]).norm(), 1.0) << "view " << v;
  }
  // Different seeds give different images.
  o.occlusions.clear();
  o.seed = 12;
  const SceneRenderer other(DefaultRig(640, 360), DefaultBeadLayout(), o);
  cv::Mat d;
  other.Render(1, session[1], d);
  EXPECT_GT(cv::norm(a, d, cv::NORM_INF), 0);
}

// A hidden bead's occluder (a grey disc 9 px in radius) hides the other points whose image
// centres it covers in that view: in the default rig, skin12 lies 8.8 px from skin07 in the
// profile view.
TEST(Scene, AnOccluderHidesThePointsItCovers) {
  SceneOptions o;
  const auto session = GenerateSession({"a"}, 3, 1);
  const SceneRenderer clear(DefaultRig(), DefaultBeadLayout(), o);
  o.occlusions.push_back({"skin07", 0, 0, false, std::nullopt});
  const SceneRenderer occluded(DefaultRig(), DefaultBeadLayout(), o);
  const FrameTruth before = clear.Truth(0, session[0]);
  const FrameTruth after = occluded.Truth(0, session[0]);
  ASSERT_EQ(before.points.size(), after.points.size());
  const PointTruth* under = nullptr;
  for (const auto& p : after.points)
    if (p.name == "skin07") under = &p;
  ASSERT_NE(under, nullptr);
  int covered = 0;
  for (size_t i = 0; i < after.points.size(); ++i) {
    const PointTruth& p = after.points[i];
    for (int v = 0; v < 2; ++v) {
      if (!p.projects[v]) continue;
      const bool under_disc = (p.image_px[v] - under->image_px[v]).norm() < 9;
      if (under_disc) {
        EXPECT_FALSE(p.visible[v]) << p.name << " view " << v;
        covered += p.name != "skin07" && before.points[i].visible[v];
      } else {
        EXPECT_EQ(p.visible[v], before.points[i].visible[v]) << p.name << " view " << v;
      }
    }
    if (p.name == "skin12") {
      EXPECT_TRUE(before.points[i].visible[1]);
      EXPECT_FALSE(p.visible[1]);
    }
  }
  EXPECT_GE(covered, 1);
}

// A bead's covered share is the area its disc shares with the occluder's (kOccluderRadiusPx),
// counted here on a fine grid of sub-pixel points over the bead's disc.
TEST(Scene, ThePartlyCoveredShareIsTheDiscsOverlap) {
  SceneOptions o;
  o.occlusions.push_back({"skin12", 0, 0, false, calib::View::kProfile});
  const SceneRenderer occluded(DefaultRig(), DefaultBeadLayout(), o);
  const FrameTruth truth = occluded.Truth(0, GenerateSession({"a"}, 3, 1)[0]);
  const PointTruth* under = nullptr;
  for (const auto& p : truth.points)
    if (p.name == "skin12") under = &p;
  ASSERT_NE(under, nullptr);
  EXPECT_DOUBLE_EQ(under->covered[1], 1.0);
  EXPECT_DOUBLE_EQ(under->covered[0], 0.0);  // not occluded in the front view
  int partly = 0;
  for (const auto& p : truth.points) {
    for (int v = 0; v < 2; ++v) {
      if (!p.drawn || !p.projects[v]) {
        EXPECT_EQ(p.covered[v], 0.0) << p.name;
        continue;
      }
      const double r = p.radius_px[v];
      ASSERT_GT(r, 0.5) << p.name;
      constexpr int kSteps = 400;
      int in = 0, inside = 0;
      for (int iy = 0; iy < kSteps; ++iy)
        for (int ix = 0; ix < kSteps; ++ix) {
          const Eigen::Vector2d d(r * (2.0 * (ix + 0.5) / kSteps - 1),
                                  r * (2.0 * (iy + 0.5) / kSteps - 1));
          if (d.norm() > r) continue;
          ++in;
          inside += v == 1 && (p.image_px[v] + d - under->image_px[1]).norm() < kOccluderRadiusPx;
        }
      const double share = static_cast<double>(inside) / in;
      EXPECT_NEAR(p.covered[v], share, 0.005) << p.name << " view " << v;
      partly += p.covered[v] > 0.01 && p.covered[v] < 0.99;
    }
  }
  EXPECT_GE(partly, 1);  // skin17 beside skin12 in the profile view
}

TEST(Scene, UnknownOccludedMarkerIsAnInputError) {
  SceneOptions o;
  o.occlusions.push_back({"skin99", 0, 1, false, std::nullopt});
  EXPECT_THROW(SceneRenderer(DefaultRig(320, 180), DefaultBeadLayout(), o), InputError);
}

}  // namespace
}  // namespace artiface::synth

namespace artiface::synth {
namespace {

TEST(Scene, TheChinMovesWithTheJaw) {
  SceneOptions o;
  o.effects.noise_sigma_grey = 0;
  o.effects.blur_sigma_px = 0;
  o.effects.lighting_drift_amplitude = 0;
  SceneOptions fixed = o;
  fixed.moving_jaw = false;
  const SceneRenderer moving(DefaultRig(640, 360), DefaultBeadLayout(), o);
  const SceneRenderer still(DefaultRig(640, 360), DefaultBeadLayout(), fixed);
  FrameArticulation open;
  open.params = FindCorpusItem("a").target;
  FrameArticulation rest;
  rest.params = NeutralParams();
  rest.params.jaw_rotation_deg = 0;
  cv::Mat a, b, c, d;
  moving.Render(0, open, a);
  still.Render(0, open, b);
  moving.Render(0, rest, c);
  still.Render(0, rest, d);
  auto changed = [](const cv::Mat& x, const cv::Mat& y) {
    cv::Mat diff;
    cv::absdiff(x, y, diff);
    cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
    return cv::countNonZero(diff > 20);
  };
  EXPECT_GT(changed(a, b), 1000);  // an open jaw moves the chin's skin and texture
  EXPECT_EQ(changed(c, d), 0);     // at rest both heads are the same
}

}  // namespace
}  // namespace artiface::synth
