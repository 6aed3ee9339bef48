// The lips on rendered synthetic frames (noise sigma 2, blur 0.6 px, head motion): the lip
// measures against the renderer's ground truth, with the default lighting, with a 20 %
// lighting drift and a darker skin, and the diagnosis of a wrong chroma key. The head pose
// comes from the ground truth (the bead tracker supplies it in the pipeline).
#include "tracking/lips.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/view_camera.h"
#include "synth/articulation.h"
#include "synth/scene.h"
#include "tests/tracking/scene_fixture.h"
#include "util/error.h"

namespace artiface::tracking {
namespace {

using testing::RegionRect;

struct Errors {
  double pro_top = 0, lip_hei = 0, lip_top = 0, lip_wid = 0, points = 0;
  int frames = 0, open_frames = 0, closed_frames = 0, failed = 0;
  double closed_lip_top = 0;
  double Rms(double sum_sq, int n) const { return n > 0 ? std::sqrt(sum_sq / n) : 0; }
};

// Frames of a session over items that open, round, spread and close the lips.
std::vector<synth::FrameArticulation> TestFrames() {
  const std::vector<std::string> items{"a", "i", "u", "y", "E", "apa", "uSu", "O"};
  const auto session = synth::GenerateSession(items, 12, 7);
  std::vector<synth::FrameArticulation> out;
  for (size_t i = 0; i < session.size(); i += 3) out.push_back(session[i]);
  return out;
}

// The default scene, built once (ray-casting the head takes a second or two).
const synth::SceneRenderer& DefaultScene() {
  static const synth::SceneRenderer scene(synth::DefaultRig(), synth::DefaultBeadLayout(),
                                          synth::SceneOptions{});
  return scene;
}

Errors MeasureSession(const synth::SceneRenderer& scene, const std::string& label,
                      int frame_offset = 0) {
  const auto cameras = calib::ViewCamerasOf(scene.rig());
  const std::array<cv::Rect, 2> regions{RegionRect(scene.rig(), calib::View::kFront),
                                        RegionRect(scene.rig(), calib::View::kProfile)};
  Errors e;
  LipResult previous;
  cv::Mat bgr;
  const auto frames = TestFrames();
  for (size_t f = 0; f < frames.size(); ++f) {
    const int64_t index = static_cast<int64_t>(f) * 5 + frame_offset;
    const synth::FrameTruth truth = scene.Render(index, frames[f], bgr);
    const LipResult r =
        MeasureLips(bgr, cameras, regions, truth.world_from_head, LipOptions{}, &previous);
    previous = r;
    ++e.frames;
    if (const char* dump = std::getenv("ARTIFACE_LIPS_DUMP"); dump != nullptr) {
      for (int v = 0; v < 2; ++v) {
        const LipViewResult& vr = r.views[static_cast<size_t>(v)];
        if (vr.roi.area() == 0) continue;
        cv::Mat crop;
        cv::resize(bgr(vr.roi), crop, {}, 6, 6, cv::INTER_NEAREST);
        for (const auto& q : vr.outer)
          cv::circle(crop,
                     cv::Point(static_cast<int>((q.x() - vr.roi.x + 0.5) * 6),
                               static_cast<int>((q.y() - vr.roi.y + 0.5) * 6)),
                     1, cv::Scalar(0, 255, 255), -1);
        for (int i = 0; i < 30; ++i) {
          const auto t = truth.points[static_cast<size_t>(1 + i)];
          if (t.projects[v])
            cv::circle(crop,
                       cv::Point(static_cast<int>((t.image_px[v].x() - vr.roi.x + 0.5) * 6),
                                 static_cast<int>((t.image_px[v].y() - vr.roi.y + 0.5) * 6)),
                       3, cv::Scalar(0, 255, 0), -1);
          const auto m = cameras[static_cast<size_t>(v)].Project(
              truth.world_from_head * r.points_head[static_cast<size_t>(i)]);
          if (m && r.status == LipStatus::kOk)
            cv::circle(crop,
                       cv::Point(static_cast<int>((m->x() - vr.roi.x + 0.5) * 6),
                                 static_cast<int>((m->y() - vr.roi.y + 0.5) * 6)),
                       3, cv::Scalar(0, 0, 255), 1);
        }
        cv::imwrite(std::string(dump) + "/" + std::to_string(f) + "_" + std::to_string(v) + ".png",
                    crop);
      }
    }
    if (r.status != LipStatus::kOk) {
      ++e.failed;
      std::printf("  %s frame %zu (%s): %s\n", label.c_str(), f, frames[f].item.c_str(),
                  r.message.c_str());
      continue;
    }
    const synth::Measures& m = truth.measures;
    const double d_pro = r.pro_top - m.pro_top, d_hei = r.lip_hei - m.lip_hei,
                 d_top = r.lip_top - m.lip_top, d_wid = r.lip_wid - m.lip_wid;
    e.pro_top += d_pro * d_pro;
    e.lip_hei += d_hei * d_hei;
    e.lip_wid += d_wid * d_wid;
    if (m.lip_hei > 0) {
      e.lip_top += d_top * d_top;
      ++e.open_frames;
    } else {
      e.closed_lip_top += d_top * d_top;
      ++e.closed_frames;
    }
    for (int i = 0; i < 30; ++i)
      e.points +=
          (r.points_head[static_cast<size_t>(i)] - truth.points[static_cast<size_t>(1 + i)].head_mm)
              .squaredNorm();
    if (std::getenv("ARTIFACE_LIPS_VERBOSE") != nullptr) {
      std::printf("  %s %3zu %-4s hei %6.2f  dPro %+6.3f dHei %+6.3f dTop %+6.3f dWid %+6.3f\n",
                  label.c_str(), f, frames[f].item.c_str(), m.lip_hei, d_pro, d_hei, d_top, d_wid);
      for (int i : {0, 4, 8, 12, 19, 26}) {
        const auto& t = truth.points[static_cast<size_t>(1 + i)];
        std::printf("     lip%02d d3 %+6.2f %+6.2f %+6.2f", i + 1,
                    r.points_head[i].x() - t.head_mm.x(), r.points_head[i].y() - t.head_mm.y(),
                    r.points_head[i].z() - t.head_mm.z());
        for (int v = 0; v < 2; ++v) {
          const auto mp = cameras[static_cast<size_t>(v)].Project(
              truth.world_from_head * r.points_head[static_cast<size_t>(i)]);
          if (mp && t.projects[v])
            std::printf("  v%d du %+6.2f dv %+6.2f", v, mp->x() - t.image_px[v].x(),
                        mp->y() - t.image_px[v].y());
        }
        std::printf("\n");
      }
    }
  }
  const int ok = e.frames - e.failed;
  std::printf(
      "%s: %d frames (%d failed), RMS error ProTop %.3f mm, LipHei %.3f mm, LipTop %.3f mm "
      "(%d open frames), LipWid %.3f mm, 30 points 3D %.3f mm; closed frames (%d): LipTop "
      "%.3f mm (contact line not visible)\n",
      label.c_str(), e.frames, e.failed, e.Rms(e.pro_top, ok), e.Rms(e.lip_hei, ok),
      e.Rms(e.lip_top, e.open_frames), e.open_frames, e.Rms(e.lip_wid, ok),
      e.Rms(e.points, 30 * ok), e.closed_frames, e.Rms(e.closed_lip_top, e.closed_frames));
  e.pro_top = e.Rms(e.pro_top, ok);
  e.lip_hei = e.Rms(e.lip_hei, ok);
  e.lip_top = e.Rms(e.lip_top, e.open_frames);
  e.lip_wid = e.Rms(e.lip_wid, ok);
  e.points = e.Rms(e.points, 30 * ok);
  e.closed_lip_top = e.Rms(e.closed_lip_top, e.closed_frames);
  return e;
}

TEST(Lips, MeasuresMatchTheTruthOnRenderedFrames) {
  // noise 2, blur 0.6, head motion, 3 % drift
  const Errors e = MeasureSession(DefaultScene(), "default lighting");
  EXPECT_EQ(e.failed, 0);
  EXPECT_GT(e.open_frames, 10);
  EXPECT_LE(e.pro_top, 0.1);
  EXPECT_LE(e.lip_hei, 0.1);
  EXPECT_LE(e.lip_top, 0.1);
  // The commissures (LipWid) within 0.15 mm; the 30 points within 0.6 mm, a bound set by the
  // inner points of lips too closed for the opening to show (placed by a default depth).
  EXPECT_LE(e.lip_wid, 0.15);
  EXPECT_LE(e.points, 0.6);
}

}  // namespace
}  // namespace artiface::tracking

namespace artiface::tracking {
namespace {

TEST(Lips, LightingDriftAndDarkerSkinKeepTheBound) {
  synth::SceneOptions options;
  options.seed = 5;
  options.effects.lighting_drift_amplitude = 0.2;  // gain 0.8 .. 1.2
  options.effects.lighting_drift_period_frames = 40;
  options.skin_bgr = {70, 92, 135};  // a darker, browner skin than the default 128, 150, 200
  const synth::SceneRenderer scene(synth::DefaultRig(), synth::DefaultBeadLayout(), options);
  const Errors e = MeasureSession(scene, "20 % lighting drift, darker skin", 3);
  EXPECT_EQ(e.failed, 0);
  EXPECT_GT(e.open_frames, 10);
  EXPECT_LE(e.pro_top, 0.1);
  EXPECT_LE(e.lip_hei, 0.1);
  EXPECT_LE(e.lip_top, 0.1);
  // The commissures (LipWid) within 0.15 mm; the 30 points within 0.6 mm, a bound set by the
  // inner points of lips too closed for the opening to show (placed by a default depth).
  EXPECT_LE(e.lip_wid, 0.15);
  EXPECT_LE(e.points, 0.6);
}

TEST(Lips, AWrongChromaKeyIsDiagnosedNotMeasured) {
  const synth::SceneRenderer& scene = DefaultScene();
  const auto cameras = calib::ViewCamerasOf(scene.rig());
  const std::array<cv::Rect, 2> regions{RegionRect(scene.rig(), calib::View::kFront),
                                        RegionRect(scene.rig(), calib::View::kProfile)};
  const auto frames = TestFrames();
  cv::Mat bgr;
  const synth::FrameTruth truth = scene.Render(4, frames[2], bgr);
  LipOptions right;
  EXPECT_EQ(MeasureLips(bgr, cameras, regions, truth.world_from_head, right).status,
            LipStatus::kOk);
  // A key on the skin's colour: the mask covers the face.
  LipOptions skin;
  skin.key_bgr = {128, 150, 200};
  const LipResult on_skin = MeasureLips(bgr, cameras, regions, truth.world_from_head, skin);
  EXPECT_EQ(on_skin.status, LipStatus::kMaskCoversFace) << on_skin.message;
  std::printf("key on the skin colour: %s (%s)\n", LipStatusName(on_skin.status),
              on_skin.message.c_str());
  // A green key: nothing.
  LipOptions green;
  green.key_bgr = {40, 200, 60};
  const LipResult none = MeasureLips(bgr, cameras, regions, truth.world_from_head, green);
  EXPECT_EQ(none.status, LipStatus::kMaskEmpty) << none.message;
  std::printf("green key: %s (%s)\n", LipStatusName(none.status), none.message.c_str());
  // A key far too wide takes the face with the lips.
  LipOptions wide = right;
  wide.key_chroma_radius = 0.45;
  const LipResult too_wide = MeasureLips(bgr, cameras, regions, truth.world_from_head, wide);
  EXPECT_EQ(too_wide.status, LipStatus::kMaskCoversFace) << too_wide.message;
  // The lips out of the picture (a frame of skin only): empty.
  cv::Mat no_lips = bgr.clone();
  for (int v = 0; v < 2; ++v) {
    const cv::Rect box = MeasureLips(bgr, cameras, regions, truth.world_from_head, right)
                             .views[static_cast<size_t>(v)]
                             .lips_box;
    no_lips(box).setTo(cv::Scalar(120, 140, 185));
  }
  EXPECT_EQ(MeasureLips(no_lips, cameras, regions, truth.world_from_head, right).status,
            LipStatus::kMaskEmpty);
  // A view region cut through the lips (through the upper lip, above the opening): the
  // contour is not closed.
  const LipResult whole = MeasureLips(bgr, cameras, regions, truth.world_from_head, right);
  std::array<cv::Rect, 2> cut = regions;
  const cv::Rect lips_front = whole.views[0].lips_box;
  cut[0].height = lips_front.y + lips_front.height / 4 - cut[0].y;
  const LipResult cut_result = MeasureLips(bgr, cameras, cut, truth.world_from_head, right);
  EXPECT_EQ(cut_result.status, LipStatus::kContourNotClosed) << cut_result.message;
  // A grey key has no chroma: bad input.
  LipOptions grey;
  grey.key_bgr = {120, 120, 120};
  EXPECT_THROW(MeasureLips(bgr, cameras, regions, truth.world_from_head, grey), InputError);
}

TEST(Lips, TheSearchWindowGivesTheColdStartsResult) {
  const synth::SceneRenderer& scene = DefaultScene();
  const auto cameras = calib::ViewCamerasOf(scene.rig());
  const std::array<cv::Rect, 2> regions{RegionRect(scene.rig(), calib::View::kFront),
                                        RegionRect(scene.rig(), calib::View::kProfile)};
  const auto frames = TestFrames();
  cv::Mat a, b;
  const synth::FrameTruth ta = scene.Render(10, frames[5], a);
  const synth::FrameTruth tb = scene.Render(11, frames[6], b);
  const LipResult first = MeasureLips(a, cameras, regions, ta.world_from_head, LipOptions{});
  ASSERT_EQ(first.status, LipStatus::kOk);
  const LipResult locked =
      MeasureLips(b, cameras, regions, tb.world_from_head, LipOptions{}, &first);
  const LipResult cold = MeasureLips(b, cameras, regions, tb.world_from_head, LipOptions{});
  ASSERT_EQ(locked.status, LipStatus::kOk);
  ASSERT_EQ(cold.status, LipStatus::kOk);
  EXPECT_LT(locked.views[0].roi.area(), regions[0].area() / 8);
  EXPECT_NEAR(locked.pro_top, cold.pro_top, 1e-6);
  EXPECT_NEAR(locked.lip_hei, cold.lip_hei, 1e-6);
  EXPECT_NEAR(locked.lip_top, cold.lip_top, 1e-6);
  // Lips far from the previous window: found again by the scan.
  LipResult moved = first;
  for (auto& v : moved.views) v.lips_box.x -= 150;
  const LipResult found =
      MeasureLips(b, cameras, regions, tb.world_from_head, LipOptions{}, &moved);
  ASSERT_EQ(found.status, LipStatus::kOk) << found.message;
  EXPECT_NEAR(found.lip_top, cold.lip_top, 1e-6);
}

}  // namespace
}  // namespace artiface::tracking
