// The tracker over a short rendered session with head motion: identities kept (no swap),
// hidden and lost markers flagged, a frame without a face flagged and tracking resumed.
#include "tracking/tracker.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include <gtest/gtest.h>

#include "calib/view_camera.h"
#include "synth/articulation.h"
#include "synth/scene.h"
#include "tests/tracking/scene_fixture.h"
#include "tracking/layout.h"
#include "util/error.h"

namespace artiface::tracking {
namespace {

// A tracker on the scene's true cameras and view regions, labelled by a click on each marker
// of the first frame (`first`), to the nearest pixel.
Tracker LabelledTracker(const synth::SceneRenderer& scene, const TrackingLayout& layout,
                        const synth::FrameArticulation& first, const TrackerOptions& options) {
  Tracker tracker(calib::ViewCamerasOf(scene.rig()),
                  {testing::RegionRect(scene.rig(), calib::View::kFront),
                   testing::RegionRect(scene.rig(), calib::View::kProfile)},
                  layout, synth::DefaultWorldFromHead(), options);
  tracker.SetInitialImages(
      testing::ClicksFromTruth(layout, scene.Truth(0, first), /*round_to_pixel=*/true));
  return tracker;
}

// With or without the lamps (TrackerOptions::estimate_light: the shaded refinement of
// locked-on beads). The take has `partly_expected` partly covered images (below), of which at
// most `max_partly_off` are measured more than kPartlyOffPx off.
void FlagsHiddenBeadsAndResumesAfterABlankFrame(const synth::SceneOptions& options,
                                                bool estimate_light, int partly_expected,
                                                int max_partly_off) {
  const synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  const synth::SceneRenderer scene(synth::DefaultRig(), synth_layout, options);
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "default");
  Tracker tracker(calib::ViewCamerasOf(scene.rig()),
                  {testing::RegionRect(scene.rig(), calib::View::kFront),
                   testing::RegionRect(scene.rig(), calib::View::kProfile)},
                  layout, synth::DefaultWorldFromHead(), [&] {
                    TrackerOptions o;
                    o.estimate_light = estimate_light;
                    return o;
                  }());
  // 40 frames per item: the chin beads move up to ~2 px per frame.
  const auto session = synth::GenerateSession({"a", "u"}, 40, 3);
  {
    // The initial labelling: a click on each marker of the first frame, to the nearest pixel.
    tracker.SetInitialImages(
        testing::ClicksFromTruth(layout, scene.Truth(0, session[0]), /*round_to_pixel=*/true));
  }
  // Frames with no face (every bead lost): three in a row.
  constexpr int kBlank = 47, kBlankLast = 49;
  auto blank = [&](size_t f) {
    return static_cast<int>(f) >= kBlank && static_cast<int>(f) <= kBlankLast;
  };
  const size_t n = layout.markers.size();
  // The markers this detector measures when nothing hides them: those found in frame 0.
  std::vector<std::array<bool, 2>> measurable(n, {false, false});
  std::map<std::string, int> why_hidden, why_visible;
  int hidden = 0, flagged = 0, hit = 0, swaps = 0, found_after_blank = 0, found_frame0 = 0,
      found_before_blank = 1 << 20, head_frames = 0;
  // Partly covered: visible (the centre clear of every occluder) but at least kPartly of the
  // disc under one; clear: less than that. A partly covered image is neither counted as
  // hidden nor as visible in the flags' precision and recall below (flagging it is as right
  // as measuring it well: its outline is cut); its fate is counted on its own (measured more
  // than kPartlyOffPx off: neither flagged nor measured well), and counted as visible in
  // `strict_precision`.
  constexpr double kPartly = 0.05, kPartlyOffPx = 0.3;
  int partly = 0, partly_flagged = 0, partly_measured = 0, partly_off = 0, flagged_clear = 0;
  double partly_sq = 0, partly_worst = 0;
  cv::Mat bgr;
  for (size_t f = 0; f < session.size(); ++f) {
    const synth::FrameTruth truth = scene.Render(static_cast<int64_t>(f), session[f], bgr);
    if (blank(f)) bgr.setTo(cv::Scalar(0, 0, 0));
    const TrackedFrame out = tracker.Track(static_cast<int64_t>(f), bgr);
    std::map<std::string, const synth::PointTruth*> by_name;
    for (const auto& p : truth.points) by_name[p.name] = &p;
    int found = 0;
    for (size_t i = 0; i < n; ++i) {
      const synth::PointTruth& p = *by_name.at(layout.markers[i].name);
      for (int v = 0; v < 2; ++v) {
        const bool measured =
            !out.flags[i].MissingIn(v) || (out.beads[i][static_cast<size_t>(v)].found() &&
                                           !out.flags[i].ambiguous[static_cast<size_t>(v)]);
        if (f == 0) measurable[i][static_cast<size_t>(v)] = measured;
        if (measured) {
          ++found;
          // An identity swap would put the measure on another marker's image.
          // (markers are at least ~10 px apart; a measure error is a fraction of a pixel)
          if ((out.beads[i][static_cast<size_t>(v)].centre_px - p.image_px[v]).norm() > 3.0) {
            ++swaps;
            std::printf("frame %zu %s view %d: %.2f px from its truth\n", f, p.name.c_str(), v,
                        (out.beads[i][static_cast<size_t>(v)].centre_px - p.image_px[v]).norm());
          }
        }
        if (!measurable[i][static_cast<size_t>(v)] || blank(f)) continue;
        const bool truly_hidden = !p.visible[v];
        if (!truly_hidden && p.covered[v] >= kPartly) {
          ++partly;
          partly_flagged += !measured;
          if (measured) {
            const double e =
                (out.beads[i][static_cast<size_t>(v)].centre_px - p.image_px[v]).norm();
            ++partly_measured;
            partly_sq += e * e;
            partly_worst = std::max(partly_worst, e);
            partly_off += e > kPartlyOffPx;
          }
          continue;
        }
        hidden += truly_hidden;
        flagged += !measured;
        flagged_clear += !truly_hidden && !measured;
        hit += truly_hidden && !measured;
        if (!measured) {
          const MarkerFlags& fl = out.flags[i];
          const std::string why = fl.ambiguous[static_cast<size_t>(v)] ? "ambiguous"
                                  : fl.inconsistent
                                      ? "inconsistent"
                                      : BeadStatusName(fl.detection[static_cast<size_t>(v)]);
          ++(truly_hidden ? why_hidden : why_visible)[why];
        }
      }
    }
    if (f == 0) found_frame0 = found;
    head_frames += out.quality.head_valid;
    if (blank(f)) {
      EXPECT_FALSE(out.quality.head_valid);
      EXPECT_EQ(found, 0) << "a blank frame has no bead";
      EXPECT_EQ(out.quality.missing, static_cast<int>(n));
    }
    // The count varies by a few from frame to frame (intermittent rejections in the profile
    // view): the first frame after the blank ones is compared with the least of the five
    // frames before them.
    if (static_cast<int>(f) >= kBlank - 5 && static_cast<int>(f) < kBlank)
      found_before_blank = std::min(found_before_blank, found);
    if (static_cast<int>(f) == kBlankLast + 1) found_after_blank = found;
  }
  for (const auto& [why, count] : why_hidden)
    std::printf("hidden, flagged %s: %d\n", why.c_str(), count);
  for (const auto& [why, count] : why_visible)
    std::printf("visible, flagged %s: %d\n", why.c_str(), count);
  const double recall = hidden > 0 ? static_cast<double>(hit) / hidden : 0;
  const double precision = flagged > 0 ? static_cast<double>(hit) / flagged : 0;
  const double strict_precision =
      flagged + partly_flagged > 0 ? static_cast<double>(hit) / (flagged + partly_flagged) : 0;
  std::printf(
      "tracker%s: %d marker images measured in frame 0 (of %zu x 2); hidden %d, flagged %d "
      "(%d of them visible), correct %d: precision %.3f recall %.3f; partly covered (%.2f of "
      "the disc or more) %d: flagged %d, measured %d at %.3f px RMS (worst %.3f; %d more than "
      "%.1f px off); precision with those counted visible %.3f; swaps %d; measured in the 5 "
      "frames before the blank frames: at least %d, in the frame after them: %d; a head frame "
      "in %d of %zu frames\n",
      estimate_light ? " (lamps)" : "", found_frame0, n, hidden, flagged, flagged_clear, hit,
      precision, recall, kPartly, partly, partly_flagged, partly_measured,
      partly_measured > 0 ? std::sqrt(partly_sq / partly_measured) : 0.0, partly_worst, partly_off,
      kPartlyOffPx, strict_precision, swaps, found_before_blank, found_after_blank, head_frames,
      session.size());
  EXPECT_GT(hidden, 50);
  // The criterion, on the images that are hidden or clear (less than kPartly of the
  // disc covered).
  EXPECT_GE(recall, 0.99);
  EXPECT_GE(precision, 0.99);

  // A head frame in every frame but the blank ones: a reference lost in one view (ref3, hidden
  // in the front view for 7 frames; ref2, whose small profile bead the fit loses now and then)
  // leaves two triangulated and the third's ray, and a reference lost is found again through
  // the last head pose.
  EXPECT_EQ(head_frames, static_cast<int>(session.size()) - (kBlankLast - kBlank + 1));
  // No marker takes another's bead (beads whose images overlap in a view, seen edge-on, are
  // not measured there).
  EXPECT_EQ(swaps, 0);
  // Partly covered images (in the first take): skin17, a fifth to a quarter of its disc under
  // skin12's occluder, which in the profile view has the colour of the bead's unlit body
  // (docs/tracking.md). Its outline is cut, and most of its fits are refused by their radius
  // (below 0.75 of the one its depth gives); the others are measured 0.26-0.63 px off. These
  // bounds guard what holds today; they are not the issue's: a partly covered bead should be
  // flagged or measured to the precision of a clear one, and in a few of its 21 frames it is
  // neither.
  EXPECT_EQ(partly, partly_expected);
  EXPECT_LE(partly_off, max_partly_off);
  EXPECT_LT(partly_worst, 0.7);
  // Tracking resumes after the blank frames (in the first take skin20 is lost by then).
  EXPECT_GE(found_after_blank, found_before_blank);
}

// Three occlusions (skin07 in both views, skin12 in the profile view, beside skin17, ref3 in
// the front view) and a bead lost (skin20).
synth::SceneOptions HiddenBeadsTake() {
  synth::SceneOptions options;
  options.occlusions.push_back({"skin07", 10, 25, false, std::nullopt});
  options.occlusions.push_back({"skin12", 20, 40, false, calib::View::kProfile});
  options.occlusions.push_back({"ref3", 30, 36, false, calib::View::kFront});
  options.occlusions.push_back({"skin20", 55, 0, true, std::nullopt});
  return options;
}

// Five other occlusions and another noise seed. (skin05's occluder in the front view: its
// rim was taken as the bead, 6 px off, before fits smaller than 0.75 of the radius the depth
// gives were refused.)
synth::SceneOptions OtherHiddenBeadsTake() {
  synth::SceneOptions options;
  options.seed = 7;
  options.occlusions.push_back({"skin10", 8, 30, false, calib::View::kFront});
  options.occlusions.push_back({"skin15", 12, 28, false, std::nullopt});
  options.occlusions.push_back({"skin25", 30, 50, false, calib::View::kProfile});
  options.occlusions.push_back({"skin05", 45, 60, false, calib::View::kFront});
  options.occlusions.push_back({"skin18", 62, 75, false, std::nullopt});
  return options;
}

TEST(Tracker, FlagsHiddenBeadsAndResumesAfterABlankFrame) {
  FlagsHiddenBeadsAndResumesAfterABlankFrame(HiddenBeadsTake(), /*estimate_light=*/false, 21, 3);
}

TEST(Tracker, FlagsHiddenBeadsAndResumesAfterABlankFrameWithTheLamps) {
  FlagsHiddenBeadsAndResumesAfterABlankFrame(HiddenBeadsTake(), /*estimate_light=*/true, 21, 3);
}

TEST(Tracker, FlagsHiddenBeadsOfAnotherTake) {
  FlagsHiddenBeadsAndResumesAfterABlankFrame(OtherHiddenBeadsTake(), /*estimate_light=*/false, 0,
                                             0);
}

TEST(Tracker, FlagsHiddenBeadsOfAnotherTakeWithTheLamps) {
  FlagsHiddenBeadsAndResumesAfterABlankFrame(OtherHiddenBeadsTake(), /*estimate_light=*/true, 0, 0);
}

TEST(Tracker, RejectsAFrameOfTheWrongSize) {
  const synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "default");
  const calib::MirrorRig rig = synth::DefaultRig();
  Tracker tracker(calib::ViewCamerasOf(rig),
                  {testing::RegionRect(rig, calib::View::kFront),
                   testing::RegionRect(rig, calib::View::kProfile)},
                  layout, synth::DefaultWorldFromHead());
  const cv::Mat small(100, 100, CV_8UC3, cv::Scalar(0, 0, 0));
  try {
    tracker.Track(17, small);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 17"), std::string::npos);
  }
}

// With estimate_light, the tracker finds each view's lamp on the first frame and then refines
// every locked-on bead by its shading: the tracked centres come closer to the truth.
TEST(Tracker, EstimatesEachViewsLampAndRefinesTheBeads) {
  const synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  const synth::SceneRenderer scene(synth::DefaultRig(), synth_layout, synth::SceneOptions{});
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "default");
  const auto session = synth::GenerateSession({"a", "i"}, 6, 4);
  std::array<double, 2> rms{};
  for (int with_light = 0; with_light < 2; ++with_light) {
    TrackerOptions options;
    options.estimate_light = with_light == 1;
    Tracker tracker(calib::ViewCamerasOf(scene.rig()),
                    {testing::RegionRect(scene.rig(), calib::View::kFront),
                     testing::RegionRect(scene.rig(), calib::View::kProfile)},
                    layout, synth::DefaultWorldFromHead(), options);
    double ss = 0;
    int count = 0;
    cv::Mat bgr;
    for (size_t f = 0; f < session.size(); ++f) {
      const synth::FrameTruth truth = scene.Render(static_cast<int64_t>(f), session[f], bgr);
      const TrackedFrame out = tracker.Track(static_cast<int64_t>(f), bgr);
      if (f < 2) continue;  // the lamp is estimated on the first frame, used from the second
      for (const auto& p : truth.points) {
        const int i = layout.IndexOf(p.name);
        if (i < 0) continue;
        for (size_t v = 0; v < 2; ++v) {
          const auto& b = out.beads[static_cast<size_t>(i)][v];
          if (!p.visible[v] || !b.found() ||
              out.flags[static_cast<size_t>(i)].MissingIn(static_cast<int>(v)))
            continue;
          const double e2 = (b.centre_px - p.image_px[v]).squaredNorm();
          if (e2 > 1.0) continue;  // a wrong bead is the other test's business
          ss += e2;
          ++count;
        }
      }
    }
    ASSERT_GT(count, 300);
    rms[static_cast<size_t>(with_light)] = std::sqrt(ss / count);
    if (with_light) {
      for (int v = 0; v < 2; ++v) {
        const auto& l = tracker.light_in_view()[static_cast<size_t>(v)];
        ASSERT_TRUE(l) << "view " << v;
        const Eigen::Vector3d t = scene.LightInView(static_cast<calib::View>(v));
        const double deg = std::atan2(l->cross(t).norm(), l->dot(t)) * 180 / M_PI;
        std::printf("view %d: lamp %.1f deg from the truth\n", v, deg);
        EXPECT_LT(deg, 5.0) << v;
      }
    } else {
      EXPECT_FALSE(tracker.light_in_view()[0]);
    }
  }
  std::printf("tracked bead centres: %.4f px RMS by their outline, %.4f px with the lamps\n",
              rms[0], rms[1]);
  EXPECT_LT(rms[1], 0.8 * rms[0]);
}

// One lamp lights both views: the profile view's lamp is the front's carried through the
// cameras. Estimated from the profile's own beads (lit from behind, a rim each) it lands 17.3,
// 1.7 and 3.6 deg off on these takes' first frames (the corpus items i, e and O, as the session
// pipeline renders them: scene seed 1000 + index; printed, not asserted); carried over it is as
// good as the front's.
TEST(Tracker, TheProfileViewsLampFollowsTheFrontsAcrossTakes) {
  const synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "default");
  const std::vector<std::pair<std::string, int>> takes{{"i", 0}, {"e", 1}, {"O", 4}};
  for (const auto& [item, index] : takes) {
    synth::SceneOptions so;
    so.seed = static_cast<uint64_t>(1000 + index);
    const synth::SceneRenderer scene(synth::DefaultRig(), synth_layout, so);
    const auto session = synth::GenerateSession({item}, 4, static_cast<uint64_t>(1000 + index));
    for (const bool one_lamp : {true, false}) {
      TrackerOptions options;
      options.estimate_light = true;
      options.one_lamp = one_lamp;
      Tracker tracker = LabelledTracker(scene, layout, session[0], options);
      cv::Mat bgr;
      for (size_t f = 0; f < 2; ++f) {
        scene.Render(static_cast<int64_t>(f), session[f], bgr);
        tracker.Track(static_cast<int64_t>(f), bgr);
      }
      std::array<double, 2> deg{};
      for (int v = 0; v < 2; ++v) {
        const auto& l = tracker.light_in_view()[static_cast<size_t>(v)];
        ASSERT_TRUE(l) << item << " view " << v;
        const Eigen::Vector3d t = scene.LightInView(static_cast<calib::View>(v));
        deg[static_cast<size_t>(v)] = std::atan2(l->cross(t).norm(), l->dot(t)) * 180 / M_PI;
      }
      std::printf("take %s, %s: lamp %.2f deg (front), %.2f deg (profile) from the truth\n",
                  item.c_str(), one_lamp ? "one lamp" : "each view's own", deg[0], deg[1]);
      EXPECT_LT(deg[0], 2.0) << item;
      if (one_lamp) {
        EXPECT_LT(deg[1], 2.0) << item;
      }
    }
  }
}

// The labelled first frame's beads are found by their outline (their tracks are not locked
// on yet) and then refined by the lamps, as a locked-on bead is (TrackerOptions::
// refine_step_px): with the lamps given, and with the lamps estimated on that frame. The
// refinement must not cost a bead in the frames after (a refined measure has no ring noise of
// its own; the view's noise, estimated from the beads' ring noise, was once left unset).
TEST(Tracker, RefinesTheLabelledFrameByTheLamps) {
  const synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "default");
  const std::vector<std::pair<std::string, int>> takes{{"i", 0}, {"u", 2}, {"apa", 12}};
  for (const bool given : {true, false}) {
    // Per view: frame 0's squared errors and count; the measures found in frames 1-2.
    std::array<std::array<double, 2>, 2> ss{}, count{};
    std::array<int, 2> found_after{0, 0};
    for (const auto& [item, index] : takes) {
      synth::SceneOptions so;
      so.seed = static_cast<uint64_t>(1000 + index);
      const synth::SceneRenderer scene(synth::DefaultRig(), synth_layout, so);
      const auto session = synth::GenerateSession({item}, 3, static_cast<uint64_t>(1000 + index));
      for (int refine = 0; refine < 2; ++refine) {
        TrackerOptions options;
        if (given) {
          options.light_in_view = {scene.LightInView(calib::View::kFront),
                                   scene.LightInView(calib::View::kProfile)};
        } else {
          options.estimate_light = true;
        }
        if (!refine) options.refine_step_px = 0;
        Tracker tracker = LabelledTracker(scene, layout, session[0], options);
        cv::Mat bgr;
        for (size_t f = 0; f < session.size(); ++f) {
          const synth::FrameTruth truth = scene.Render(static_cast<int64_t>(f), session[f], bgr);
          const TrackedFrame out = tracker.Track(static_cast<int64_t>(f), bgr);
          std::map<std::string, const synth::PointTruth*> by_name;
          for (const auto& p : truth.points) by_name[p.name] = &p;
          for (size_t i = 0; i < layout.markers.size(); ++i)
            for (size_t v = 0; v < 2; ++v) {
              const BeadMeasurement& b = out.beads[i][v];
              if (!b.found() || out.flags[i].ambiguous[v] || out.flags[i].inconsistent) continue;
              if (f > 0) {
                found_after[static_cast<size_t>(refine)]++;
                continue;
              }
              const double e =
                  (b.centre_px - by_name.at(layout.markers[i].name)->image_px[static_cast<int>(v)])
                      .norm();
              if (e > 1.5) continue;  // not this bead (none expected)
              ss[static_cast<size_t>(refine)][v] += e * e;
              count[static_cast<size_t>(refine)][v] += 1;
            }
        }
      }
    }
    auto rms = [&](int refine, size_t v) {
      return std::sqrt(ss[static_cast<size_t>(refine)][v] / count[static_cast<size_t>(refine)][v]);
    };
    std::printf(
        "labelled frame, lamps %s: front %.4f -> %.4f px, profile %.4f -> %.4f px refined; "
        "measures in the next two frames %d -> %d\n",
        given ? "given" : "estimated on it", rms(0, 0), rms(1, 0), rms(0, 1), rms(1, 1),
        found_after[0], found_after[1]);
    EXPECT_EQ(count[1][0], count[0][0]);
    EXPECT_EQ(count[1][1], count[0][1]);
    EXPECT_LT(rms(1, 0), 0.7 * rms(0, 0));
    EXPECT_LT(rms(1, 1), 0.7 * rms(0, 1));
    EXPECT_LE(rms(1, 1), 0.08);
    EXPECT_GE(found_after[1], found_after[0]);
  }
}

// The bead 3D measure: every marker triangulated in every frame of a spread of the
// corpus's takes (every fourth of the 34, 16 frames each; the lamps estimated on each take's
// labelled first frame), in the head frame, against the generator's truth, over the takes and
// in each of them. Over all 34 takes from the references' clicks (docs/tracking.md) it is
// 0.044 mm, every take under 0.05.
TEST(Tracker, BeadsIn3DInTheHeadFrameWithinATwentiethOfAMillimetre) {
  const synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "default");
  const std::vector<synth::CorpusItem> corpus = synth::ReferenceCorpus();
  constexpr size_t kFrames = 16;
  std::array<double, 3> ss{0, 0, 0};  // per marker kind
  std::array<int, 3> count{0, 0, 0};
  int takes = 0;
  double worst_take = 0;
  std::string worst_item;
  for (size_t index = 0; index < corpus.size(); index += 4) {
    ++takes;
    double take_ss = 0;
    int take_count = 0;
    synth::SceneOptions so;
    so.seed = 1000 + index;
    const synth::SceneRenderer scene(synth::DefaultRig(), synth_layout, so);
    const auto session = synth::GenerateSession({corpus[index].id}, kFrames, 1000 + index);
    TrackerOptions options;
    options.estimate_light = true;
    Tracker tracker = LabelledTracker(scene, layout, session[0], options);
    cv::Mat bgr;
    for (size_t f = 0; f < session.size(); ++f) {
      const synth::FrameTruth truth = scene.Render(static_cast<int64_t>(f), session[f], bgr);
      const TrackedFrame out = tracker.Track(static_cast<int64_t>(f), bgr);
      if (!out.geometry.head_valid) continue;
      std::map<std::string, const synth::PointTruth*> by_name;
      for (const auto& p : truth.points) by_name[p.name] = &p;
      for (size_t i = 0; i < layout.markers.size(); ++i) {
        const MarkerPoint& m = out.geometry.markers[i];
        if (!m.valid || out.flags[i].inconsistent) continue;
        const size_t kind = static_cast<size_t>(layout.markers[i].kind);
        const double e2 = (m.head_mm - by_name.at(layout.markers[i].name)->head_mm).squaredNorm();
        ss[kind] += e2;
        ++count[kind];
        take_ss += e2;
        ++take_count;
      }
    }
    const double take_rms = std::sqrt(take_ss / std::max(1, take_count));
    if (take_rms > worst_take) {
      worst_take = take_rms;
      worst_item = corpus[index].id;
    }
  }
  const double all = std::sqrt((ss[0] + ss[1] + ss[2]) / (count[0] + count[1] + count[2]));
  auto rms = [&](size_t kind) { return std::sqrt(ss[kind] / count[kind]); };
  std::printf(
      "bead 3D in the head frame, %d takes of %zu frames: %.4f mm RMS over %d marker points "
      "(skin %.4f, references %.4f, splint %.4f); the worst take %s %.4f mm\n",
      takes, kFrames, all, count[0] + count[1] + count[2], rms(0), rms(1), rms(2),
      worst_item.c_str(), worst_take);
  EXPECT_EQ(takes, 9);
  // Not a vacuous pass: most markers are triangulated in most frames.
  EXPECT_GT(count[0] + count[1] + count[2], 9 * static_cast<int>(kFrames) * 25);
  EXPECT_LE(all, 0.05);
  EXPECT_LE(worst_take, 0.05) << worst_item;
}

struct FastestTakes {
  int takes = 0, checked = 0, swaps = 0, jaw_frames = 0, frames = 0;
  int points = 0, points_off = 0;  // 3D marker points in the head frame; more than 3 mm off
  int head_frames = 0, first_frame_heads = 0;  // frames with a head pose; first frames with one
  double worst = 0, incisor_ss = 0, incisor_worst = 0, head_ss = 0;
  std::string worst_at;
};

// Takes (corpus item, seed of its scene and articulation) of `frames` frames, tracked with
// the lamps from their first frame's clicks: on every marker visible there, or on the three
// references only.
FastestTakes TrackTakes(const std::vector<std::pair<std::string, int>>& takes, size_t frames,
                        bool references_only, const TrackerOptions& tracker_options = {},
                        bool expect_coverage = true, double blur_sigma_px = 0) {
  const synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "default");
  const size_t kFrames = frames;
  FastestTakes r;
  for (const auto& [item, seed] : takes) {
    ++r.takes;
    synth::SceneOptions so;
    so.seed = seed;
    if (blur_sigma_px > 0) so.effects.blur_sigma_px = blur_sigma_px;
    const synth::SceneRenderer scene(synth::DefaultRig(), synth_layout, so);
    const auto session = synth::GenerateSession({item}, kFrames, seed);
    TrackerOptions options = tracker_options;
    options.estimate_light = true;
    Tracker tracker(calib::ViewCamerasOf(scene.rig()),
                    {testing::RegionRect(scene.rig(), calib::View::kFront),
                     testing::RegionRect(scene.rig(), calib::View::kProfile)},
                    layout, synth::DefaultWorldFromHead(), options);
    std::vector<MarkerImages> clicks =
        testing::ClicksFromTruth(layout, scene.Truth(0, session[0]), /*round_to_pixel=*/true);
    if (references_only)
      for (size_t i = 0; i < layout.markers.size(); ++i)
        if (layout.markers[i].kind != MarkerKind::kReference) clicks[i] = MarkerImages{};
    tracker.SetInitialImages(clicks);
    cv::Mat bgr;
    int take_checked = 0, take_swaps = 0;
    for (size_t f = 0; f < session.size(); ++f) {
      const synth::FrameTruth truth = scene.Render(static_cast<int64_t>(f), session[f], bgr);
      const TrackedFrame out = tracker.Track(static_cast<int64_t>(f), bgr);
      ++r.frames;
      if (out.geometry.head_valid) {
        ++r.head_frames;
        if (f == 0) ++r.first_frame_heads;
      }
      std::map<std::string, const synth::PointTruth*> by_name;
      for (const auto& p : truth.points) by_name[p.name] = &p;
      // The jaw opens fastest here (the splint moves more than max_step_mm in a frame).
      if (out.geometry.jaw_valid) {
        ++r.jaw_frames;
        const double e = (out.geometry.incisor_head_mm - by_name.at("incisor")->head_mm).norm();
        r.incisor_ss += e * e;
        r.incisor_worst = std::max(r.incisor_worst, e);
      }
      for (size_t i = 0; i < layout.markers.size(); ++i) {
        const synth::PointTruth& p = *by_name.at(layout.markers[i].name);
        for (size_t v = 0; v < 2; ++v) {
          const BeadMeasurement& b = out.beads[i][v];
          if (!b.found() || out.flags[i].ambiguous[v] || out.flags[i].inconsistent) continue;
          const double e = (b.centre_px - p.image_px[static_cast<int>(v)]).norm();
          ++take_checked;
          if (e > r.worst) {
            r.worst = e;
            r.worst_at =
                item + " frame " + std::to_string(f) + " " + p.name + " view " + std::to_string(v);
          }
          if (e > 3.0) {
            ++take_swaps;
            std::printf("  on another bead: take %s frame %zu %s view %zu, %.2f px off\n",
                        item.c_str(), f, p.name.c_str(), v, e);
          }
        }
        const MarkerPoint& m = out.geometry.markers[i];
        if (!out.geometry.head_valid || !m.valid || out.flags[i].inconsistent) continue;
        const double e = (m.head_mm - p.head_mm).norm();
        ++r.points;
        if (e > 3.0) {
          ++r.points_off;
        } else {
          r.head_ss += e * e;
        }
      }
    }
    std::printf("take %s: %d measures, %d more than 3 px off\n", item.c_str(), take_checked,
                take_swaps);
    // Not a vacuous pass: most of the ~64 images a frame are measured.
    if (expect_coverage) {
      EXPECT_GT(take_checked, 50 * static_cast<int>(kFrames)) << item;
    }
    r.checked += take_checked;
    r.swaps += take_swaps;
  }
  std::printf("%d takes, %d single-view measures: %d more than 3 px off; worst %.2f px (%s)\n",
              r.takes, r.checked, r.swaps, r.worst, r.worst_at.c_str());
  std::printf("jaw pose in %d of %d frames, incisor RMS %.3f mm, worst %.3f mm\n", r.jaw_frames,
              r.frames, std::sqrt(r.incisor_ss / std::max(1, r.jaw_frames)), r.incisor_worst);
  std::printf("%d marker points in the head frame, %d more than 3 mm off, the others %.4f mm RMS\n",
              r.points, r.points_off, std::sqrt(r.head_ss / std::max(1, r.points - r.points_off)));
  return r;
}

// No single-view measure more than 3 px off, no 3D point more than 3 mm off, a jaw pose in
// every frame.
void ExpectEachMarkerOnItsBeadAndTheJawInEveryFrame(const FastestTakes& r) {
  EXPECT_EQ(r.swaps, 0);
  EXPECT_EQ(r.points_off, 0);
  EXPECT_EQ(r.jaw_frames, r.frames);
}

// The six fastest takes of the corpus, 16 frames each, with the seeds of the corpus scratch
// runs (take index + 1000, in which item a swapped).
FastestTakes TrackTheFastestTakes(bool references_only) {
  const std::vector<std::string> items{"a", "E", "O", "apa", "ata", "aka"};
  const std::vector<synth::CorpusItem> corpus = synth::ReferenceCorpus();
  std::vector<std::pair<std::string, int>> takes;
  for (size_t index = 0; index < corpus.size(); ++index)
    if (std::find(items.begin(), items.end(), corpus[index].id) != items.end())
      takes.emplace_back(corpus[index].id, static_cast<int>(1000 + index));
  const FastestTakes r = TrackTakes(takes, 16, references_only);
  EXPECT_EQ(r.takes, static_cast<int>(items.size()));
  return r;
}

// No identity swap in a single view (issue 5): the fastest jaw movements of the reference
// corpus (16 frames a take, the jaw's chin beads moving up to ~20 px a frame), tracked with the
// lamps as the session pipeline does, from each take's first-frame clicks. Each view's found,
// non-ambiguous, consistent measure is compared with its marker's true image: none may lie
// more than 3 px off (beads are 10 px or more apart, a measure's error a fraction of a pixel).
// Beads seen in one view only (skin01..08 in the front view) have no 3D position, so the 3D
// identity check cannot catch them; before they were predicted from their last one-view
// sighting, item a's skin02 and skin07 took their neighbours' beads in the front view at the
// jaw's first frames and kept them (28 such measures in that take).
TEST(Tracker, NoSingleViewSwapAndTheJawInEveryFrameOfTheFastestCorpusTakes) {
  const FastestTakes r = TrackTheFastestTakes(/*references_only=*/false);
  ExpectEachMarkerOnItsBeadAndTheJawInEveryFrame(r);
  EXPECT_LE(r.incisor_worst, 0.3);
}

// A few clicks label a frame (issue 5): the same takes with only the three references clicked
// in the first frame (six clicks a take). The other markers, the splint's too, are found from
// them: each skin marker not labelled at its rest position moved as the references and the
// skin beads found around it have moved, nearest to them first (TrackerOptions::
// grow_unlabelled), the splint by its colour's pattern around its rest pose. These takes open
// the jaw from their first frame: predicted at their rest positions, as before, the chin's
// markers took their neighbours' beads (678 single-view measures more than 3 px off and jaw
// poses in 49 of 544 frames over the 34 corpus takes; now none off and 544).
TEST(Tracker, TheReferencesClicksAloneLabelTheFastestCorpusTakes) {
  const FastestTakes r = TrackTheFastestTakes(/*references_only=*/true);
  ExpectEachMarkerOnItsBeadAndTheJawInEveryFrame(r);
  EXPECT_LE(r.incisor_worst, 0.3);
  // Nearly as much measured as from every marker's clicks, and as accurately in 3D.
  const FastestTakes every = TrackTheFastestTakes(/*references_only=*/false);
  const double rms = std::sqrt(r.head_ss / std::max(1, r.points - r.points_off));
  const double every_rms = std::sqrt(every.head_ss / std::max(1, every.points - every.points_off));
  std::printf(
      "references' clicks against every marker's: %d / %d marker points (%.3f), %d / %d "
      "single-view measures, %.4f / %.4f mm RMS\n",
      r.points, every.points, static_cast<double>(r.points) / every.points, r.checked,
      every.checked, rms, every_rms);
  EXPECT_GE(r.points, 0.9 * every.points);
  EXPECT_GE(r.checked, 0.9 * every.checked);
  EXPECT_LE(rms, 1.1 * every_rms);
}

// The same from the references' clicks on fast takes of 12 frames (the jaw opens in about
// three frames), whose seeds gave these failures before (2026-12-16):
// - item a, seed 3003: the two references' fits in the profile view of frame 0 were refused
//   (the view's noise was not known yet, and the residual bound without it is the faint
//   skin's noise), so frame 0 had no head pose; the chin's markers, searched at their rest
//   positions in that frame, and grown out a frame later with the jaw already open, took their
//   neighbours' beads (88 single-view measures more than 3 px off). Now the first frame's
//   references are refitted with the noise of its first fits (TrackerOptions::
//   noise_from_first_fits), and no marker is grown without a head pose.
// - item aRa, seed 3028 (and item a, seed 3000, the pipeline tests' study, through its
//   video): skin11's profile image on skin06's bead, 6.3 mm off. The chin's markers seen in
//   the front view only (skin01/06, 02/07 and 03/08 overlap in the profile view) were placed at
//   the depth of their first placement as the chin receded, so skin06's prediction in the
//   profile view drifted off its bead and no longer bounded skin11's search. Now a one-view
//   marker is placed where its ray passes nearest to the jaw's displacement of its rest
//   position (TrackerOptions::placement_along_jaw).
// - item a, seed 4003 (2026-12-22): skin17's profile image on another bead, 21 px off, in
//   frames 2-9. Its front fit at frame 1, on its bead, was refused 9.7 px from the
//   re-acquisition's prediction: moved as its neighbours of the chin had, which the jaw moves
//   more. Now it is moved by its own fraction of the jaw's displacement
//   (TrackerOptions::predict_along_jaw).
TEST(Tracker, TheReferencesClicksAloneLabelFastTwelveFrameTakes) {
  const std::vector<std::pair<std::string, int>> takes{
      {"a", 3000}, {"a", 3003}, {"aRa", 3028}, {"a", 4003}};
  const FastestTakes r = TrackTakes(takes, 12, /*references_only=*/true);
  EXPECT_EQ(r.first_frame_heads, 4);
  EXPECT_EQ(r.head_frames, r.frames);
  ExpectEachMarkerOnItsBeadAndTheJawInEveryFrame(r);
  EXPECT_GT(r.points, 4 * 12 * 24);
  // Each change on its own matters (printed: a later change may make one of them redundant).
  TrackerOptions no_noise;
  no_noise.noise_from_first_fits = false;
  const FastestTakes a = TrackTakes({takes[1]}, 12, true, no_noise, false);
  TrackerOptions no_jaw;
  no_jaw.placement_along_jaw = false;
  const FastestTakes b = TrackTakes({takes[2]}, 12, true, no_jaw, false);
  TrackerOptions no_prediction;
  no_prediction.predict_along_jaw = false;
  const FastestTakes c = TrackTakes({takes[3]}, 12, true, no_prediction, false);
  std::printf(
      "without the first frame's noise (seed 3003): head in frame 0 %d, %d measures more than 3 "
      "px off; without the placement along the jaw (aRa, seed 3028): %d, %d 3D points more than 3 "
      "mm off; without the prediction along the jaw (a, seed 4003): %d measures more than 3 px "
      "off\n",
      a.first_frame_heads, a.swaps, b.swaps, b.points_off, c.swaps);
}

// The scene blurred by 1.0 px instead of 0.6, wider than the detector's edge spread (0.7 px):
// every outline fit is smaller, and a fixed bound on the fitted radius against the one the
// depth gives (0.75) refuses many good fits. Taken relative to the view's median ratio where
// that is more than 0.1 off 1 (TrackerOptions::radius_scale_tolerance), the bound keeps most
// of the measures that no bound at all gives, and no measure is on another bead.
TEST(Tracker, TheRadiusBoundFollowsAWiderBlur) {
  const std::vector<std::pair<std::string, int>> takes{{"a", 1003}, {"i", 1000}, {"apa", 1010}};
  constexpr double kBlur = 1.0;
  const FastestTakes with_scale = TrackTakes(takes, 16, false, {}, false, kBlur);
  TrackerOptions fixed;
  fixed.radius_scale_tolerance = 1e9;
  const FastestTakes fixed_bound = TrackTakes(takes, 16, false, fixed, false, kBlur);
  TrackerOptions unbounded;
  unbounded.bead.min_expected_radius_ratio = 0;
  unbounded.bead.max_expected_radius_ratio = 1e9;
  const FastestTakes none = TrackTakes(takes, 16, false, unbounded, false, kBlur);
  std::printf(
      "blur %.1f px: marker points %d with the bound following the view (measures %d), %d with "
      "the fixed bound (%d), %d without a bound (%d)\n",
      kBlur, with_scale.points, with_scale.checked, fixed_bound.points, fixed_bound.checked,
      none.points, none.checked);
  EXPECT_EQ(with_scale.swaps, 0);
  EXPECT_EQ(with_scale.points_off, 0);
  EXPECT_GE(with_scale.points, 0.9 * none.points);
  EXPECT_GT(with_scale.points, fixed_bound.points);
}

// A take run forward and back three times (228 frames; the chroma fit alone, as in
// bench_tracking's fastest case): each measured bead's radius stays near the one its
// diameter and depth give. (Each
// measure was taken as the next frame's prior radius, and a measure may be accepted down to
// 0.6 of its prior: over a long take the radius could ratchet down until the detector's
// precondition failed and the process aborted.)
TEST(Tracker, RadiiHoldOverALongTake) {
  const synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  const synth::SceneRenderer scene(synth::DefaultRig(), synth_layout, synth::SceneOptions{});
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "default");
  TrackerOptions options;
  options.shaded_fit = {false, false};
  Tracker tracker(calib::ViewCamerasOf(scene.rig()),
                  {testing::RegionRect(scene.rig(), calib::View::kFront),
                   testing::RegionRect(scene.rig(), calib::View::kProfile)},
                  layout, synth::DefaultWorldFromHead(), options);
  const auto session = synth::GenerateSession({"a", "u"}, 20, 3);
  std::vector<cv::Mat> frames(session.size());
  std::vector<synth::FrameTruth> truths;
  for (size_t f = 0; f < session.size(); ++f)
    truths.push_back(scene.Render(static_cast<int64_t>(f), session[f], frames[f]));
  tracker.SetInitialImages(testing::ClicksFromTruth(layout, truths[0], /*round_to_pixel=*/false));
  const size_t period = 2 * frames.size() - 2;
  double worst_low = 1e9, worst_high = 0;
  int measured = 0;
  for (size_t f = 0; f < 3 * period; ++f) {
    const size_t k = f % period < frames.size() ? f % period : period - f % period;
    const TrackedFrame out = tracker.Track(static_cast<int64_t>(f), frames[k]);
    std::map<std::string, const synth::PointTruth*> by_name;
    for (const auto& p : truths[k].points) by_name[p.name] = &p;
    for (size_t i = 0; i < layout.markers.size(); ++i)
      for (int v = 0; v < 2; ++v) {
        const BeadMeasurement& b = out.beads[i][static_cast<size_t>(v)];
        if (!b.found()) continue;
        const synth::PointTruth& p = *by_name.at(layout.markers[i].name);
        const double expected = testing::BeadRadiusPx(scene.rig(), static_cast<calib::View>(v),
                                                      p.world_mm, synth_layout.bead_diameter_mm);
        worst_low = std::min(worst_low, b.radius_px / expected);
        worst_high = std::max(worst_high, b.radius_px / expected);
        ++measured;
      }
  }
  std::printf("%d bead measures over %zu frames: radius / expected from %.2f to %.2f\n", measured,
              3 * period, worst_low, worst_high);
  EXPECT_GT(measured, 3000);
  EXPECT_GE(worst_low, 0.45);
  EXPECT_LE(worst_high, 1.9);
}

}  // namespace
}  // namespace artiface::tracking
