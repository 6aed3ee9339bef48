// Shared helpers for the tracking tests: the synthetic scene with its true rig, and bead
// priors taken from the ground truth (perturbed like a prediction would be).
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calib/camera.h"
#include "synth/scene.h"
#include "tracking/beads.h"
#include "tracking/geometry.h"
#include "tracking/layout.h"

namespace artiface::tracking::testing {

/// The silhouette radius (px) of a bead of `diameter_mm` at `world_mm` in `view`.
inline double BeadRadiusPx(const calib::MirrorRig& rig, calib::View view,
                           const Eigen::Vector3d& world_mm, double diameter_mm) {
  const double depth = (rig.CamFromWorld(view) * world_mm.homogeneous()).z();
  return rig.camera.fx_px * 0.5 * diameter_mm / depth;
}

inline cv::Rect RegionRect(const calib::MirrorRig& rig, calib::View view) {
  const calib::ViewRegion& r = rig.Region(view);
  return {r.x, r.y, r.width, r.height};
}

inline cv::Vec3d MarkerColour(const synth::BeadLayout& layout, const std::string& name) {
  const auto& c = name.rfind("splint", 0) == 0 ? layout.splint_bead_bgr : layout.bead_bgr;
  return {static_cast<double>(c[0]), static_cast<double>(c[1]), static_cast<double>(c[2])};
}

/// True if another drawn, visible marker lies within `distance_px` of `p` in `view`.
inline bool HasNeighbour(const synth::FrameTruth& truth, const synth::PointTruth& p, int view,
                         double distance_px) {
  for (const synth::PointTruth& q : truth.points) {
    if (&q == &p || !q.drawn || !q.visible[view]) continue;
    if ((q.image_px[view] - p.image_px[view]).norm() < distance_px) return true;
  }
  return false;
}

/// The initial labelling from a frame's truth: each marker's image in every view where it is
/// visible, rounded to the nearest pixel like a click if `round_to_pixel`.
inline std::vector<MarkerImages> ClicksFromTruth(const TrackingLayout& layout,
                                                 const synth::FrameTruth& truth,
                                                 bool round_to_pixel) {
  std::vector<MarkerImages> clicks(layout.markers.size());
  for (const auto& p : truth.points) {
    const int i = layout.IndexOf(p.name);
    if (i < 0) continue;
    for (int v = 0; v < 2; ++v) {
      if (!p.visible[v]) continue;
      const Eigen::Vector2d q = p.image_px[v];
      clicks[static_cast<size_t>(i)].image_px[static_cast<size_t>(v)] =
          round_to_pixel ? Eigen::Vector2d(std::round(q.x()), std::round(q.y())) : q;
    }
  }
  return clicks;
}

}  // namespace artiface::tracking::testing
