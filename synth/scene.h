// The synthetic mirrored-face scene: a virtual camera of the station. One sensor image holds
// the front view (direct) and the profile view (through a 45-degree mirror), rendered from
// a 3D head with textured skin, beads, blue-painted lips with the dark mouth opening, a jaw
// splint with markers and three head-reference markers; with small head motion, lens
// distortion, lighting drift, blur, sensor noise and optional occlusions. Every frame comes
// with its exact ground truth (see docs/synth.md).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calib/camera.h"
#include "synth/articulation.h"
#include "synth/head_model.h"
#include "synth/image_effects.h"

namespace artiface::synth {

/// The default station: 1280x720, fx = fy = 1000 px, mild barrel distortion, camera at the
/// world origin looking along +z, mirror plane through (190, 0, 470) mm with normal
/// (-1, 0, -1)/sqrt(2); front view in the left half, profile view in the right half.
/// Other sizes scale the intrinsics (same field of view).
calib::MirrorRig DefaultRig(int width_px = 1280, int height_px = 720);

/// The speaker's rest pose: head origin (upper-incisor tip) at (-125, -10, 470) mm, facing the
/// camera, turned 20 degrees toward the mirror.
calib::Rigid3 DefaultWorldFromHead();

/// The radius (px) of the grey disc drawn over a hidden bead (Occlusion).
inline constexpr double kOccluderRadiusPx = 9;

/// A marker hidden (something passes in front of it in one view or both) or lost (it falls
/// off and is gone in every later frame) during frames [first_frame, last_frame].
struct Occlusion {
  std::string marker;  // e.g. "skin07"
  int64_t first_frame = 0;
  int64_t last_frame = 0;  // inclusive; ignored for lost
  bool lost = false;
  std::optional<calib::View> view;  // hidden in this view only; both if empty
};

struct SceneOptions {
  uint64_t seed = 1;
  SensorEffects effects;
  double head_motion_mm = 0.8;   // amplitude of the head's translation per axis
  double head_motion_deg = 0.6;  // amplitude of its rotation per axis
  double head_motion_period_frames = 150;
  int bead_supersample = 4;  // sub-samples per pixel side for beads
  // The jaw-chin skin follows the jaw (the lower face is re-rendered once per bucket of
  // 1.5 degrees of jaw rotation and 1 mm of advance, then cached); false: a static head.
  bool moving_jaw = true;
  // Skin colour (B, G, R) before shading and texture; e.g. {70, 90, 130} for a darker skin.
  std::array<double, 3> skin_bgr{128, 150, 200};
  std::vector<Occlusion> occlusions;
};

/// The ground truth of one point in one frame.
struct PointTruth {
  std::string name;  // incisor, lip01..lip30, skin01..skin32, ref1..ref3, splint1..splint3
  Eigen::Vector3d world_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d head_mm = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector2d, 2> image_px{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  std::array<bool, 2> projects{false, false};  // a projection exists (in front of camera/mirror)
  std::array<bool, 2> visible{false, false};   // projects, inside the view region, facing the
                                               // view, not hidden by the head or an occlusion
  bool lost = false;                           // the bead fell off
  bool drawn = false;  // a bead drawn in the image (skin, ref, splint); incisor/lips: false
  /// A drawn bead's silhouette radius (px) in each view where it projects.
  std::array<double, 2> radius_px{0, 0};
  /// The share of that silhouette's disc under an occluder's disc (SceneOptions::occlusions)
  /// in each view, exact (the two discs' intersection), the largest over the occluders: 0 for
  /// a bead clear of them. A bead whose centre is under one is not visible; one with a share
  /// above 0 and its centre clear is visible but partly covered.
  std::array<double, 2> covered{0, 0};
};

struct FrameTruth {
  int64_t frame = 0;
  FrameArticulation articulation;
  Measures measures;  // from the true head-frame geometry
  calib::Rigid3 world_from_head;
  double lighting_gain = 1;
  std::vector<PointTruth> points;  // incisor, lips, skin, refs, splint, in that order
};

/// Draws an anti-aliased shaded sphere (bead) whose silhouette is the disc of `radius_px`
/// centred at `centre_px` (sub-pixel), by supersampling the patch: coverage-weighted blend
/// over the background. `light_in_view` is the unit vector toward the light in the view's
/// camera frame (z forward); shading gives the highlight (its brightness centroid is biased
/// toward the light, as a real bead's; the silhouette is not).
void DrawBead(cv::Mat& bgr, const Eigen::Vector2d& centre_px, double radius_px,
              const cv::Vec3b& colour_bgr, const Eigen::Vector3d& light_in_view, int supersample);

class SceneRenderer {
 public:
  SceneRenderer(calib::MirrorRig rig, BeadLayout layout, SceneOptions options);

  const calib::MirrorRig& rig() const { return rig_; }
  const BeadLayout& layout() const { return layout_; }
  /// The unit direction toward the scene's lamp in a view's camera frame (z forward; for the
  /// profile view, the mirror's virtual camera), as the beads are shaded.
  Eigen::Vector3d LightInView(calib::View view) const;
  const SceneOptions& options() const { return options_; }

  /// The head pose at a frame (rest pose composed with the seeded smooth motion).
  calib::Rigid3 WorldFromHead(int64_t frame) const;

  /// The ground truth of a frame (no rendering).
  FrameTruth Truth(int64_t frame, const FrameArticulation& articulation) const;

  /// Renders a frame into `bgr` (CV_8UC3, the rig's size) and returns its truth.
  FrameTruth Render(int64_t frame, const FrameArticulation& articulation, cv::Mat& bgr) const;

  /// The ideal pinhole projection (no distortion) into a view, used for drawing large
  /// surfaces before the distortion warp.
  std::optional<Eigen::Vector2d> ProjectIdeal(calib::View view, const Eigen::Vector3d& world) const;

 private:
  void RenderStaticHead();
  void RenderHead(cv::Mat& image, const JawMotion* jaw, const cv::Rect& rect) const;
  std::shared_ptr<const cv::Mat> HeadImage(const ArticulationParams& params) const;

  calib::MirrorRig rig_;
  BeadLayout layout_;
  SceneOptions options_;
  calib::Rigid3 rest_world_from_head_;
  DistortionWarp warp_;
  NoiseTable noise_;
  cv::Mat static_head_;               // ideal image of the head at rest, both views
  std::array<cv::Rect, 2> jaw_rect_;  // per view, the pixels the jaw can change
  mutable std::mutex cache_mutex_;
  mutable std::map<std::pair<int, int>, std::shared_ptr<const cv::Mat>> jaw_cache_;
  Eigen::Vector3d light_in_world_;
  std::array<Eigen::Vector3d, 2> camera_centre_;  // real and virtual camera centres (world)
};

}  // namespace artiface::synth
