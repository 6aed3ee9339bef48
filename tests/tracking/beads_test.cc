// Bead centroids on rendered frames of the synthetic scene (noise sigma 2 grey levels, blur,
// head motion, textured skin) against the renderer's exact projections, beside the two
// baselines on the same beads.
#include "tracking/beads.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "synth/articulation.h"
#include "synth/image_effects.h"
#include "synth/scene.h"
#include "tests/tracking/scene_fixture.h"
#include "tracking/normal.h"
#include "tracking/sphere_table.h"

namespace artiface::tracking {
namespace {

using testing::BeadRadiusPx;
using testing::MarkerColour;
using testing::RegionRect;

struct Rms {
  double sum2 = 0;
  int n = 0, missed = 0;
  void Add(const Eigen::Vector2d& e) {
    sum2 += e.squaredNorm();
    ++n;
  }
  double Value() const { return n > 0 ? std::sqrt(sum2 / n) : NAN; }
};

// The bead tests' scene: sensor noise of sigma 2 grey levels, the optics' blur 0.6 px.
synth::SceneOptions NoisyBlurredScene() {
  synth::SceneOptions options;
  options.effects.noise_sigma_grey = 2.0;
  options.effects.blur_sigma_px = 0.6;
  return options;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / M_PI;
}

// The outline fit's tabulated normal cdf and density against erfc and exp, on a grid of 1e-4
// across the table's range and beyond it (where the exact functions are used).
TEST(Normal, TheTableIsWithinItsStatedErrorOfErfcAndExp) {
  double worst_cdf = 0, worst_pdf = 0, lowest = 1, highest = 0;
  for (int k = -100000; k <= 100000; ++k) {
    const double z = k * 1e-4;
    double cdf = 0, pdf = 0;
    NormalCdfAndPdf(z, &cdf, &pdf);
    lowest = std::min(lowest, cdf);
    highest = std::max(highest, cdf);
    worst_cdf = std::max(worst_cdf, std::abs(cdf - NormalCdf(z)));
    worst_pdf = std::max(worst_pdf, std::abs(pdf - std::exp(-0.5 * z * z) / std::sqrt(2 * M_PI)));
  }
  std::printf("tabulated normal over [-10, 10]: cdf within %.3g, density within %.3g\n", worst_cdf,
              worst_pdf);
  EXPECT_LT(worst_cdf, 3e-9);
  EXPECT_LT(worst_pdf, 3e-9);
  EXPECT_GE(lowest, 0.0);
  EXPECT_LE(highest, 1.0);
  // At the knots, the table's own values.
  for (const double z : {-8.0, -3.0, 0.0, 0.03125, 7.96875}) {
    double cdf = 0, pdf = 0;
    NormalCdfAndPdf(z, &cdf, &pdf);
    EXPECT_NEAR(cdf, NormalCdf(z), 1e-15) << z;
  }
}

// The shaded fit's pixel integrals for a known lamp and a held radius, tabulated every 1/8 px,
// against their direct evaluation from the 4x4 sub-samples: the same at the table's points,
// within the stated interpolation error between them (first order: each sub-sample's ramp is
// clamped, so the integrals have kinks), zero where the direct ones are; the derivatives
// those of the interpolation.
TEST(SphereTable, MatchesTheDirectPixelIntegrals) {
  const Eigen::Vector3d light = Eigen::Vector3d(0.3, -0.4, -0.8).normalized();
  std::mt19937 rng(5);
  for (const double radius : {2.5, 4.0, 6.3}) {
    const ShadedSphereTable table(light, radius, 32);
    std::uniform_real_distribution<double> offset(-radius - 1.5, radius + 1.5);
    double worst_grid = 0, worst = 0, worst_slope = 0, ss = 0;
    int n = 0;
    for (int k = 0; k < 20000; ++k) {
      const double ux = offset(rng), uy = offset(rng);
      double value[3], dx[3], dy[3], direct[3];
      table.Sample(ux, uy, value, dx, dy);
      ShadedSphereTable::Direct(light, radius, 32, ux, uy, direct);
      for (int c = 0; c < 3; ++c) {
        worst = std::max(worst, std::abs(value[c] - direct[c]));
        ss += (value[c] - direct[c]) * (value[c] - direct[c]);
        ++n;
      }
      // On a row of the grid: the value at the nearest point, the slope between the two.
      const double gy = std::round(uy * 8) / 8, x0 = std::floor(ux * 8) / 8, x1 = x0 + 0.125;
      double left[3], right[3];
      table.Sample(ux, gy, value, dx, dy);
      ShadedSphereTable::Direct(light, radius, 32, x0, gy, left);
      ShadedSphereTable::Direct(light, radius, 32, x1, gy, right);
      double at_point[3], unused[3], unused2[3];
      table.Sample(x0, gy, at_point, unused, unused2);
      for (int c = 0; c < 3; ++c) {
        worst_grid = std::max(worst_grid, std::abs(at_point[c] - left[c]));
        if (std::abs(x1) < table.extent_px() && std::abs(x0) < table.extent_px())
          worst_slope = std::max(worst_slope, std::abs(dx[c] - 8 * (right[c] - left[c])));
      }
    }
    const double rms = std::sqrt(ss / n);
    std::printf(
        "sphere table, radius %.1f px: at its points within %.2g, between them %.3g "
        "RMS, %.3g at worst; slopes within %.2g\n",
        radius, worst_grid, rms, worst, worst_slope);
    EXPECT_LT(worst_grid, 1e-6);  // float storage
    EXPECT_LT(rms, 4e-3);
    EXPECT_LT(worst, 0.03);
    EXPECT_LT(worst_slope, 1e-4);
    // Beyond the extent, nothing; the direct integrals are zero there too.
    double value[3], dx[3], dy[3], direct[3];
    for (const double u : {table.extent_px(), table.extent_px() + 0.01}) {
      table.Sample(u, 0.2, value, dx, dy);
      ShadedSphereTable::Direct(light, radius, 32, u, 0.2, direct);
      for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(value[c], 0.0);
        EXPECT_EQ(direct[c], 0.0);
      }
    }
    // Near the centre the pixel is covered: a share of 1.
    table.Sample(0.03, -0.07, value, dx, dy);
    EXPECT_NEAR(value[0], 1.0, 1e-6);
  }
  // The cache: the radius rounded to within 0.25 %, one table for one lamp and radius.
  const ShadedSphereTable& a = CachedShadedSphereTable(light, 4.0, 32);
  EXPECT_NEAR(a.radius_px(), 4.0, 0.0025 * 4.0);
  EXPECT_EQ(&a, &CachedShadedSphereTable(light, 4.0, 32));
  EXPECT_NE(&a, &CachedShadedSphereTable(-light, 4.0, 32));
  EXPECT_NE(&a, &CachedShadedSphereTable(light, 4.1, 32));
}

// The bead measure: every bead image of 12 rendered frames, predictions off by up to
// +-2 px, against the renderer's exact projections; the lamp direction of each view is
// estimated once, from the first frame's beads (as the tracker does).
TEST(Beads, SilhouetteFitBeatsBaselinesOnTexturedSkin) {
  const synth::BeadLayout layout = synth::DefaultBeadLayout();
  const synth::SceneRenderer scene(synth::DefaultRig(), layout, NoisyBlurredScene());
  const auto session = synth::GenerateSession({"a", "u", "i"}, 8, 7);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> offset(-2.0, 2.0);
  Rms ours, chroma, moments, blobs;
  Rms ours_view[2], chroma_view[2];
  int total = 0, rejected = 0, crowded = 0, chroma_rejected = 0;
  Rms crowded_rms;
  std::array<std::optional<Eigen::Vector3d>, 2> light;
  cv::Mat bgr;
  for (size_t f = 0; f < session.size(); f += 2) {
    const synth::FrameTruth truth = scene.Render(static_cast<int64_t>(f), session[f], bgr);
    auto prior_of = [&](const synth::PointTruth& p, int v) {
      const auto view = static_cast<calib::View>(v);
      BeadPrior prior;
      prior.predicted_px = p.image_px[v] + Eigen::Vector2d(offset(rng), offset(rng));
      prior.radius_px = BeadRadiusPx(scene.rig(), view, p.world_mm, layout.bead_diameter_mm);
      prior.colour_bgr = MarkerColour(layout, p.name);
      prior.region = RegionRect(scene.rig(), view);
      // Without a known light, the shaded fit may stand in for low chroma only where the
      // light is on the camera's side (the front view).
      prior.shaded_fit = v == 0;
      // A splint marker: the splint's arms leaving it, toward the other ends' predictions (as
      // the tracker gives them).
      for (const auto& arm : layout.splint_arms) {
        for (size_t e = 0; e < 2; ++e) {
          if (layout.splint[static_cast<size_t>(arm[e])].name != p.name) continue;
          const std::string& other = layout.splint[static_cast<size_t>(arm[1 - e])].name;
          for (const synth::PointTruth& q : truth.points) {
            if (q.name != other) continue;
            prior.bars.push_back(
                {prior.predicted_px, q.image_px[v] + Eigen::Vector2d(offset(rng), offset(rng)),
                 prior.radius_px * layout.splint_arm_width_mm / layout.bead_diameter_mm});
          }
        }
      }
      return prior;
    };
    if (f == 0) {  // the lamp of each view, from the beads found by their outline alone
      for (int v = 0; v < 2; ++v) {
        std::vector<BeadPrior> found;
        for (const synth::PointTruth& p : truth.points) {
          if (!p.drawn || !p.visible[v] || testing::HasNeighbour(truth, p, v, 8)) continue;
          BeadPrior prior = prior_of(p, v);
          prior.shaded_fit = false;
          const BeadMeasurement m = MeasureBead(bgr, prior);
          if (!m.found()) continue;
          prior.predicted_px = m.centre_px;
          found.push_back(prior);
        }
        light[v] = EstimateViewLight(bgr, found);
        ASSERT_TRUE(light[v]) << "view " << v << ": " << found.size() << " beads";
        const Eigen::Vector3d true_light = scene.LightInView(static_cast<calib::View>(v));
        std::printf("view %d: lamp direction estimated from %zu beads, %.1f deg from the truth\n",
                    v, found.size(), AngleDeg(*light[v], true_light));
        EXPECT_LT(AngleDeg(*light[v], true_light), 10.0) << v;
      }
    }
    for (const synth::PointTruth& p : truth.points) {
      if (!p.drawn) continue;
      for (int v = 0; v < 2; ++v) {
        if (!p.visible[v]) continue;
        BeadPrior prior = prior_of(p, v);
        const BeadMeasurement mc = MeasureBead(bgr, prior);  // outline only
        prior.light_in_view = light[v];
        const BeadMeasurement m = MeasureBead(bgr, prior);
        if (m.status == BeadStatus::kOutside) continue;  // at the mirror's edge
        // Beads whose images touch another's (the profile view foreshortens the cheek) need a
        // joint fit: counted apart.
        if (testing::HasNeighbour(truth, p, v, 2 * prior.radius_px + 3)) {
          ++crowded;
          if (m.found()) crowded_rms.Add(m.centre_px - p.image_px[v]);
          continue;
        }
        ++total;
        if (mc.found()) {
          chroma.Add(mc.centre_px - p.image_px[v]);
          chroma_view[v].Add(mc.centre_px - p.image_px[v]);
        } else {
          ++chroma_rejected;
        }
        if (!m.found()) {
          ++rejected;
          continue;
        }
        const Eigen::Vector2d e = m.centre_px - p.image_px[v];
        if (std::getenv("ARTIFACE_BEAD_DEBUG")) {
          std::printf("  %s view %d brightness %d err %.3f r %.2f/%.2f res %.4f contrast %.1f\n",
                      p.name.c_str(), v, static_cast<int>(m.used_brightness), e.norm(), m.radius_px,
                      prior.radius_px, m.rms_residual, m.contrast_grey);
        }
        ours.Add(e);
        ours_view[v].Add(e);
        const auto tm = ThresholdMomentsCentroid(bgr, prior);
        if (tm)
          moments.Add(*tm - p.image_px[v]);
        else
          ++moments.missed;
        const auto sb = SimpleBlobCentroid(bgr, prior);
        if (sb)
          blobs.Add(*sb - p.image_px[v]);
        else
          ++blobs.missed;
      }
    }
  }
  std::printf("bead 2D centroid RMS error over %d bead images (noise sigma 2, blur 0.6 px):\n",
              total);
  std::printf("  ours, with each view's lamp  %.4f px  (front %.4f, profile %.4f; %d rejected)\n",
              ours.Value(), ours_view[0].Value(), ours_view[1].Value(), rejected);
  std::printf("  ours, outline only           %.4f px  (front %.4f, profile %.4f; %d rejected)\n",
              chroma.Value(), chroma_view[0].Value(), chroma_view[1].Value(), chroma_rejected);
  std::printf("  threshold + moments          %.4f px  (%d missed)\n", moments.Value(),
              moments.missed);
  std::printf("  cv::SimpleBlobDetector       %.4f px  (%d missed)\n", blobs.Value(), blobs.missed);
  std::printf("  (%d crowded bead images left out: touching another bead; ours %.4f px on them)\n",
              crowded, crowded_rms.Value());
  ASSERT_GT(total, 400);
  // The bound, 0.05 px, over the beads measured. (Not every bead is: the profile
  // view's beads on the face's outline are refused, see docs/tracking.md.)
  EXPECT_LE(rejected, total * 3 / 10);
  EXPECT_LE(ours.Value(), 0.05);
  EXPECT_LE(ours_view[0].Value(), 0.04);
  EXPECT_LE(ours_view[1].Value(), 0.065);
  EXPECT_LT(ours.Value(), 0.7 * chroma.Value());
  EXPECT_LT(ours.Value(), 0.1 * moments.Value());
  EXPECT_LT(ours.Value(), 0.2 * blobs.Value());
}

// On a flat background the silhouette fit is unbiased by the bead's shading, while the
// brightness centroid is pulled toward the light.
TEST(Beads, SilhouetteIsUnbiasedByShadingOnFlatBackground) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  const Eigen::Vector3d light = Eigen::Vector3d(-0.29, -0.45, -0.84).normalized();
  Rms ours, moments;
  for (double radius : {2.0, 3.0}) {
    for (int t = 0; t < 40; ++t) {
      cv::Mat img(48, 48, CV_8UC3, cv::Scalar(100, 115, 150));
      const Eigen::Vector2d c(24 + u(rng), 24 + u(rng));
      synth::DrawBead(img, c, radius, cv::Vec3b(235, 235, 240), light, 4);
      synth::ApplyBlur(img, 0.6);
      synth::AddSensorNoiseExact(img, 2.0, static_cast<uint64_t>(t + 1));
      BeadPrior prior;
      prior.predicted_px = c + Eigen::Vector2d(3 * u(rng), 3 * u(rng));
      prior.radius_px = radius;
      const BeadMeasurement m = MeasureBead(img, prior);
      ASSERT_TRUE(m.found()) << "radius " << radius << " trial " << t << ": "
                             << BeadStatusName(m.status);
      ours.Add(m.centre_px - c);
      EXPECT_NEAR(m.radius_px, radius, 0.3);
      const auto tm = ThresholdMomentsCentroid(img, prior);
      ASSERT_TRUE(tm.has_value());
      moments.Add(*tm - c);
    }
  }
  std::printf(
      "flat background, noise sigma 2: silhouette fit %.4f px, threshold + moments %.4f px\n",
      ours.Value(), moments.Value());
  EXPECT_LE(ours.Value(), 0.05);
  EXPECT_GT(moments.Value(), 4 * ours.Value());
}

// Beside a shading edge (the side of the nose, the lips' shadow) the skin's brightness curves
// across a bead. The shaded fit's background is then a quadratic surface fitted on the ring
// (BeadDetectorOptions::curved_background); the ring's plane would bias the centre.
TEST(Beads, TheShadedFitFollowsACurvedBackground) {
  std::mt19937 rng(33);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  const Eigen::Vector3d light = Eigen::Vector3d(-0.29, -0.45, -0.84).normalized();
  const cv::Vec3d skin(100, 115, 150);
  Rms curved, plane;
  for (int t = 0; t < 120; ++t) {
    const double radius = 2.2 + 0.8 * (u(rng) + 0.5);
    const Eigen::Vector2d c(24 + u(rng), 24 + u(rng));
    // A soft shadow edge 4-7 px from the centre, in any direction: the skin's brightness
    // falls from 1 to 0.45 across it (a logistic of 2.5 px).
    const double angle = 2 * M_PI * (u(rng) + 0.5);
    const Eigen::Vector2d normal(std::cos(angle), std::sin(angle));
    const double edge = 5.5 + 3 * u(rng);
    cv::Mat img(48, 48, CV_8UC3);
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x) {
        const double s = normal.dot(Eigen::Vector2d(x, y) - c) - edge;
        const double f = 0.45 + 0.55 / (1 + std::exp(s / 2.5));
        img.at<cv::Vec3b>(y, x) =
            cv::Vec3b(cv::saturate_cast<uchar>(f * skin[0]), cv::saturate_cast<uchar>(f * skin[1]),
                      cv::saturate_cast<uchar>(f * skin[2]));
      }
    synth::DrawBead(img, c, radius, cv::Vec3b(235, 235, 240), light, 4);
    synth::ApplyBlur(img, 0.6);
    synth::AddSensorNoiseExact(img, 2.0, static_cast<uint64_t>(300 + t));
    BeadPrior prior;
    prior.predicted_px = c + Eigen::Vector2d(u(rng), u(rng));
    prior.radius_px = radius;
    prior.expected_radius_px = prior.shaded_radius_px = radius;
    prior.light_in_view = light;
    BeadDetectorOptions options;
    const BeadMeasurement m = MeasureBead(img, prior, options);
    options.curved_background = false;
    const BeadMeasurement p = MeasureBead(img, prior, options);
    ASSERT_TRUE(m.found()) << "trial " << t << ": " << BeadStatusName(m.status);
    ASSERT_TRUE(p.found()) << "trial " << t << ": " << BeadStatusName(p.status);
    curved.Add(m.centre_px - c);
    plane.Add(p.centre_px - c);
  }
  std::printf(
      "a bead beside a shadow edge, with the lamp: %.4f px on a curved background, %.4f px "
      "on the ring's plane\n",
      curved.Value(), plane.Value());
  EXPECT_LE(curved.Value(), 0.05);
  EXPECT_LT(curved.Value(), 0.75 * plane.Value());
}

// A splint marker sits on the splint's grey arms. Left out of the background model, an arm
// beside the bead pulls its fitted centre away from it; modelled as a band of its own level
// (BeadPrior::bars, where the arm leaves the bead), it does not.
TEST(Beads, TheSplintsArmBesideAMarkerDoesNotPullItsCentre) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  const cv::Vec3b yellow(40, 200, 240);
  Rms with_bars, without;
  for (const Eigen::Vector3d& light : {Eigen::Vector3d(-0.3, -0.4, -0.86).normalized(),
                                       Eigen::Vector3d(0.75, -0.3, 0.6).normalized()}) {
    for (int t = 0; t < 30; ++t) {
      const double radius = 2.2 + 0.8 * (u(rng) + 0.5);
      cv::Mat img(48, 48, CV_8UC3, cv::Scalar(58, 60, 64));
      const Eigen::Vector2d c(24 + u(rng), 24 + u(rng));
      const double angle = 2 * M_PI * (u(rng) + 0.5);
      const Eigen::Vector2d far = c + 30 * Eigen::Vector2d(std::cos(angle), std::sin(angle));
      const double arm_px = 2 * radius * 1.6 / 3.0;  // an arm of 1.6 mm by a bead of 3 mm
      constexpr int kShift = 4;
      auto fixed = [](const Eigen::Vector2d& p) {
        return cv::Point(static_cast<int>(std::lround(p.x() * (1 << kShift))),
                         static_cast<int>(std::lround(p.y() * (1 << kShift))));
      };
      cv::line(img, fixed(c), fixed(far), cv::Scalar(85, 88, 92),
               std::max(1, static_cast<int>(std::lround(arm_px))), cv::LINE_AA, kShift);
      synth::DrawBead(img, c, radius, yellow, light, 4);
      synth::ApplyBlur(img, 0.6);
      synth::AddSensorNoiseExact(img, 2.0, static_cast<uint64_t>(100 + t));
      BeadPrior prior;
      prior.predicted_px = c + Eigen::Vector2d(0.6 * u(rng), 0.6 * u(rng));
      prior.radius_px = radius;
      prior.colour_bgr = cv::Vec3d(yellow[0], yellow[1], yellow[2]);
      const BeadMeasurement plain = MeasureBead(img, prior);
      prior.bars.push_back({prior.predicted_px, far, 0.5 * arm_px});
      const BeadMeasurement modelled = MeasureBead(img, prior);
      ASSERT_TRUE(modelled.found()) << "trial " << t << ": " << BeadStatusName(modelled.status);
      with_bars.Add(modelled.centre_px - c);
      if (plain.found()) without.Add(plain.centre_px - c);
    }
  }
  std::printf("a splint marker beside its arm: %.4f px with the arm modelled, %.4f px without\n",
              with_bars.Value(), without.Value());
  EXPECT_LE(with_bars.Value(), 0.07);
  EXPECT_LT(with_bars.Value(), 0.5 * without.Value());
}

// A bead searched for again in the profile view (faint chroma against the skin, lit from
// behind), its outline taken under the view's noise bound, with the view's lamp known: the
// lamp's own path (BeadPrior::light_in_view, a locked-on bead's) holds the outline to a fraction
// of the chroma contrast and refuses many of these; BeadPrior::refine_light keeps the bound
// that found the outline and refines it by the shading. Where that shaded fit passes near the
// outline it is the measure; elsewhere the outline's measure stands unchanged.
TEST(Beads, AnOutlineTakenByTheNoiseBoundIsRefinedByTheLamp) {
  const synth::BeadLayout layout = synth::DefaultBeadLayout();
  const synth::SceneRenderer scene(synth::DefaultRig(), layout, NoisyBlurredScene());
  const auto session = synth::GenerateSession({"a", "u", "i"}, 6, 11);
  const Eigen::Vector3d lamp = scene.LightInView(calib::View::kProfile);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> offset(-1.0, 1.0);
  BeadDetectorOptions opt;
  opt.image_noise_grey = 2.0;  // the view's noise, as the tracker estimates it
  Rms outline, refined, refined_outline;
  int outlines = 0, refused_by_the_lamps_path = 0, rescued = 0, refined_n = 0, kept = 0, lost = 0,
      moved_kept = 0;
  cv::Mat bgr;
  for (size_t f = 0; f < session.size(); ++f) {
    const synth::FrameTruth truth = scene.Render(static_cast<int64_t>(f), session[f], bgr);
    for (const synth::PointTruth& p : truth.points) {
      constexpr int v = 1;
      if (!p.drawn || !p.visible[v] || p.name.rfind("skin", 0) != 0) continue;
      BeadPrior prior;
      prior.predicted_px = p.image_px[v] + Eigen::Vector2d(offset(rng), offset(rng));
      prior.radius_px =
          BeadRadiusPx(scene.rig(), calib::View::kProfile, p.world_mm, layout.bead_diameter_mm);
      prior.expected_radius_px = prior.radius_px;
      prior.shaded_radius_px = prior.radius_px;
      prior.colour_bgr = MarkerColour(layout, p.name);
      prior.region = RegionRect(scene.rig(), calib::View::kProfile);
      prior.shaded_fit = false;
      if (testing::HasNeighbour(truth, p, v, 2 * prior.radius_px + 3)) continue;
      const BeadMeasurement m0 = MeasureBead(bgr, prior, opt);
      if (!m0.found()) continue;
      ++outlines;
      BeadPrior locked = prior;
      locked.light_in_view = lamp;
      const bool refused = !MeasureBead(bgr, locked, opt).found();
      refused_by_the_lamps_path += refused;
      BeadPrior again = prior;
      again.refine_light = lamp;
      const BeadMeasurement m = MeasureBead(bgr, again, opt);
      if (!m.found()) {
        ++lost;
        continue;
      }
      if (m.used_brightness) {
        ++refined_n;
        rescued += refused;
        refined.Add(m.centre_px - p.image_px[v]);
        refined_outline.Add(m0.centre_px - p.image_px[v]);
        EXPECT_LE((m.centre_px - m0.centre_px).norm(), opt.refine_px) << p.name;
        EXPECT_EQ(m.ring_noise_grey, m0.ring_noise_grey) << p.name;
      } else {
        ++kept;
        moved_kept += (m.centre_px - m0.centre_px).norm() > 0;
      }
      outline.Add(m0.centre_px - p.image_px[v]);
    }
  }
  std::printf(
      "profile view, %d outlines taken by the noise bound (%d of them refused on the lamp's "
      "path, %d of those refined here): %d refined by the lamp, %.4f px RMS against %.4f px by "
      "their outline; %d kept as the outline; all outlines %.4f px RMS\n",
      outlines, refused_by_the_lamps_path, rescued, refined_n, refined.Value(),
      refined_outline.Value(), kept, outline.Value());
  ASSERT_GT(outlines, 60);
  EXPECT_GT(refused_by_the_lamps_path, 5);  // the case the refinement is for
  EXPECT_GT(rescued, refused_by_the_lamps_path / 2);
  EXPECT_EQ(lost, 0);        // no measure lost
  EXPECT_EQ(moved_kept, 0);  // an outline not refined stands as it was
  EXPECT_GT(refined_n, outlines / 2);
  EXPECT_LT(refined.Value(), 0.6 * refined_outline.Value());
  EXPECT_LT(refined.Value(), 0.08);
}

// The shaded fit keeps its planes per thread from one fit to the next, sized but not
// cleared: a fit must read none of the values the fit before it left there. Every bead of a
// frame with its view's lamp, in the frame's order, in reverse order and on a new thread,
// measures the same to the last bit (the two views' beads differ in size, so each fit finds
// planes of another layout left by the one before).
TEST(Beads, AShadedFitDoesNotDependOnTheFitsBeforeIt) {
  const synth::BeadLayout layout = synth::DefaultBeadLayout();
  const synth::SceneRenderer scene(synth::DefaultRig(), layout, NoisyBlurredScene());
  const auto session = synth::GenerateSession({"a"}, 3, 2);
  cv::Mat bgr;
  const synth::FrameTruth truth = scene.Render(1, session[1], bgr);
  BeadDetectorOptions opt;
  opt.image_noise_grey = 2.0;
  std::vector<BeadPrior> priors;
  for (const synth::PointTruth& p : truth.points)
    for (int v = 0; v < 2; ++v) {
      if (!p.drawn || !p.visible[v]) continue;
      const auto view = static_cast<calib::View>(v);
      BeadPrior prior;
      prior.predicted_px = p.image_px[v] + Eigen::Vector2d(0.4, -0.3);
      prior.radius_px = BeadRadiusPx(scene.rig(), view, p.world_mm, layout.bead_diameter_mm);
      prior.expected_radius_px = prior.shaded_radius_px = prior.radius_px;
      prior.colour_bgr = MarkerColour(layout, p.name);
      prior.region = RegionRect(scene.rig(), view);
      prior.light_in_view = scene.LightInView(view);
      priors.push_back(prior);
    }
  auto measure_all = [&](bool reverse) {
    std::vector<BeadMeasurement> out(priors.size());
    for (size_t k = 0; k < priors.size(); ++k) {
      const size_t i = reverse ? priors.size() - 1 - k : k;
      out[i] = MeasureBead(bgr, priors[i], opt);
    }
    return out;
  };
  const std::vector<BeadMeasurement> forward = measure_all(false);
  const std::vector<BeadMeasurement> backward = measure_all(true);
  std::vector<BeadMeasurement> fresh;
  std::thread([&] { fresh = measure_all(false); }).join();
  int shaded = 0;
  for (size_t i = 0; i < priors.size(); ++i) {
    shaded += forward[i].used_brightness;
    for (const BeadMeasurement* other :
         std::array<const BeadMeasurement*, 2>{&backward[i], &fresh[i]}) {
      EXPECT_EQ(other->status, forward[i].status) << i;
      EXPECT_EQ(other->centre_px.x(), forward[i].centre_px.x()) << i;
      EXPECT_EQ(other->centre_px.y(), forward[i].centre_px.y()) << i;
      EXPECT_EQ(other->rms_residual, forward[i].rms_residual) << i;
    }
  }
  std::printf("%zu bead images, %d measured by the shaded fit with the lamp\n", priors.size(),
              shaded);
  EXPECT_GT(shaded, static_cast<int>(priors.size()) / 2);  // the fit in question ran
}

TEST(Beads, FlagsAWindowWithoutABead) {
  cv::Mat img(48, 48, CV_8UC3, cv::Scalar(100, 115, 150));
  synth::AddSensorNoiseExact(img, 2.0, 4);
  BeadPrior prior;
  prior.predicted_px = Eigen::Vector2d(24, 24);
  EXPECT_FALSE(MeasureBead(img, prior).found());
  // A grey occluder over the bead: it has the bead's (lack of) chroma.
  synth::DrawBead(img, Eigen::Vector2d(24.3, 23.8), 3.0, cv::Vec3b(235, 235, 240),
                  Eigen::Vector3d(0, 0, -1), 4);
  cv::circle(img, cv::Point(24, 24), 9, cv::Scalar(70, 75, 80), cv::FILLED);
  EXPECT_FALSE(MeasureBead(img, prior).found());
  // A window leaving the image or the view region.
  prior.predicted_px = Eigen::Vector2d(2, 24);
  EXPECT_EQ(MeasureBead(img, prior).status, BeadStatus::kOutside);
}

// A white bead lit from behind on dark skin (the profile view's case: chroma contrast about
// 10 grey levels at noise sigma 2) with the painted lips touching it: the lips differ from the
// window's border far more than the bead does and drew the coarse start onto them (the fit
// then diverged: skin15 in the tracker test). The second start, by the chroma step from the
// surround to the disc, finds the bead in a good part of the trials; the occluder's rim near a
// hidden bead stays refused.
TEST(Beads, FindsAWhiteBeadTouchingThePaintedLips) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  const Eigen::Vector3d behind = Eigen::Vector3d(0.5, -0.3, 0.81).normalized();
  Rms ours, held;
  for (int t = 0; t < 200; ++t) {
    cv::Mat img(48, 48, CV_8UC3, cv::Scalar(38, 46, 62));
    const Eigen::Vector2d c(24 + u(rng), 24 + u(rng));
    const double radius = 2.0;
    // The lips' corner: a blue disc whose edge passes 2 px from the bead's rim (in its ring).
    const double lips_radius = 5;
    cv::circle(img,
               cv::Point(static_cast<int>(std::lround(c.x() + radius + 2 + lips_radius)),
                         static_cast<int>(std::lround(c.y()))),
               static_cast<int>(lips_radius), cv::Scalar(150, 60, 45), cv::FILLED, cv::LINE_AA);
    synth::DrawBead(img, c, radius, cv::Vec3b(235, 235, 240), behind, 4);
    synth::ApplyBlur(img, 0.6);
    synth::AddSensorNoiseExact(img, 2.0, static_cast<uint64_t>(t + 100));
    BeadPrior prior;
    prior.predicted_px = c + Eigen::Vector2d(u(rng), u(rng));
    prior.radius_px = radius;
    prior.shaded_fit = false;  // lit from behind
    BeadDetectorOptions options;
    options.image_noise_grey = 2.0;
    const BeadMeasurement m = MeasureBead(img, prior, options);
    if (m.found()) ours.Add(m.centre_px - c);
    prior.expected_radius_px = radius;  // as the tracker gives it
    const BeadMeasurement mh = MeasureBead(img, prior, options);
    if (mh.found()) held.Add(mh.centre_px - c);
  }
  // 199 of the 200 found (0 from the coarse start alone; 73 before the pixels within 2 px of
  // the lips' paint were set aside in the second start's fit), 0.165 px RMS; 200 with the
  // radius held at the expected one (the tracker gives it), 0.173 px RMS.
  std::printf(
      "white bead lit from behind, the lips 2 px from it: %d of 200 found, %.3f px RMS; "
      "%d found, %.3f px RMS with the expected radius given\n",
      ours.n, ours.Value(), held.n, held.Value());
  EXPECT_GE(ours.n, 180);
  EXPECT_LT(ours.Value(), 0.25);
  EXPECT_GE(held.n, 180);
  EXPECT_LT(held.Value(), 0.25);
  // A bead under an occluder, its prediction a few pixels off: the occluder's rim is not taken
  // for it.
  for (int t = 0; t < 20; ++t) {
    cv::Mat img(48, 48, CV_8UC3, cv::Scalar(100, 115, 150));
    synth::DrawBead(img, Eigen::Vector2d(24, 24), 3.0, cv::Vec3b(235, 235, 240),
                    Eigen::Vector3d(0, 0, -1), 4);
    cv::circle(img, cv::Point(24, 24), 9, cv::Scalar(70, 75, 80), cv::FILLED, cv::LINE_AA);
    synth::ApplyBlur(img, 0.6);
    synth::AddSensorNoiseExact(img, 2.0, static_cast<uint64_t>(t + 200));
    BeadPrior prior;
    const double a = 2 * M_PI * t / 20;
    prior.predicted_px = Eigen::Vector2d(24 + 4 * std::cos(a), 24 + 4 * std::sin(a));
    prior.radius_px = 3.0;
    BeadDetectorOptions options;
    options.image_noise_grey = 2.0;
    options.search_radius_px = 6.0;
    EXPECT_FALSE(MeasureBead(img, prior, options).found()) << "trial " << t;
  }
}

}  // namespace
}  // namespace artiface::tracking
