// What the Label page draws over a frame and how a drag becomes a correction: the session's
// view cameras (its current calibration, else the rig's nominal geometry), the order of the
// stored points (station file `result_layout`), and each frame's head pose (the frame
// result's quality JSON, key `world_from_head`). A stored point (head frame, mm) is drawn
// where it projects in each view; a point dragged in one view is triangulated with its
// image in the other view (or, where the other view does not see it, moved at constant
// depth) and stored back in the head frame. The contract is in docs/studio.md.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calib/camera.h"
#include "calib/view_camera.h"
#include "session/store.h"

namespace artiface::gui {

struct SessionGeometry {
  std::optional<std::array<calib::ViewCamera, 2>> cameras;
  double sigma_px = 0.5;  // image noise for the triangulation of a dragged point
  std::vector<calib::ViewRegion> regions;
  std::vector<std::string> point_names;  // the order of FrameResult::points
  std::string cameras_from;              // "calibration", "rig nominal geometry" or ""
  std::string problem;                   // why there are no cameras, if so
};

/// Reads the cameras, regions and point names of a session. Never throws: a damaged file
/// leaves `problem` saying which.
SessionGeometry LoadSessionGeometry(session::SessionStore& store);

/// The pose in a result's quality JSON: {"world_from_head": {"rotation": [9, row-major],
/// "translation_mm": [3]}}; nothing if absent or malformed.
std::optional<calib::Rigid3> PoseFromQuality(const std::string& quality_json);
/// The quality JSON holding a pose (for writers of results and tests).
std::string QualityWithPose(const calib::Rigid3& world_from_head);

struct OverlayPoint {
  std::string name;
  Eigen::Vector3d head_mm = Eigen::Vector3d::Zero();  // NaN when missing
  std::array<std::optional<Eigen::Vector2d>, 2> px;   // by View; inside the view's region
  bool lip = false;                                   // a lip contour point (name "lip..")
};

/// The stored points of a result where they fall in each view.
std::vector<OverlayPoint> ProjectResult(const SessionGeometry& geometry,
                                        const session::FrameResult& result,
                                        const calib::Rigid3& world_from_head);

/// The head-frame position of `point` after its image in `view` was moved to `px`;
/// nothing if the geometry has no cameras or the rays do not meet.
std::optional<Eigen::Vector3d> MovedPoint(const SessionGeometry& geometry,
                                          const calib::Rigid3& world_from_head,
                                          const OverlayPoint& point, calib::View view,
                                          const Eigen::Vector2d& px);

}  // namespace artiface::gui
