// Per-frame 3D: triangulation of every marker seen in both views, the head frame from the
// three references (least-squares rigid fit onto their layout positions), the jaw (splint)
// pose, the lower-incisor tip and the jaw measures, all in the head frame (docs/geometry.md).
#pragma once

#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "calib/camera.h"
#include "calib/view_camera.h"
#include "tracking/layout.h"

namespace artiface::tracking {

/// The least-squares rigid transform (rotation with det +1, no scale) mapping `from` onto
/// `to` (Kabsch), with its residuals. Needs at least 3 non-collinear pairs.
struct RigidFit {
  calib::Rigid3 to_from_from;
  double rms_residual_mm = 0;
  double max_residual_mm = 0;
  bool valid = false;  // false: fewer than 3 points or (nearly) collinear
};
RigidFit FitRigid(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to);

/// One marker's images in a frame (nothing where it was not measured).
struct MarkerImages {
  std::array<std::optional<Eigen::Vector2d>, 2> image_px;
};

struct MarkerPoint {
  bool valid = false;  // seen in both views and triangulated
  Eigen::Vector3d world_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d head_mm = Eigen::Vector3d::Zero();  // valid when the head frame is
  double residual_px = 0;                             // RMS reprojection residual
  double uncertainty_mm = 0;
};

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct FrameGeometry {
  std::vector<MarkerPoint> markers;  // as the layout's markers
  bool head_valid = false;
  calib::Rigid3 world_from_head;
  double head_fit_rms_mm = kNaN;
  int head_references = 0;  // triangulated references the head pose rests on (2: and a ray)
  bool jaw_valid = false;
  calib::Rigid3 head_from_splint;
  double jaw_fit_rms_mm = kNaN;
  Eigen::Vector3d incisor_head_mm = Eigen::Vector3d::Constant(kNaN);
  double jaw_hei_mm = kNaN, jaw_adv_mm = kNaN;
};

struct GeometryOptions {
  /// Each view's image noise (front, profile; px per coordinate): the weights of the
  /// triangulation and of the poses' refinement, and the scale of the triangulation's
  /// covariance. The defaults are the bead centres' RMS errors measured on the synthetic scene
  /// (noise sigma 2, blur; docs/tracking.md): the profile view's beads, smaller and lit from
  /// behind, are measured about 1.7 times less precisely than the front view's.
  std::array<double, 2> view_sigma_px{0.03, 0.053};
  double max_residual_px = 1.0;  // a larger reprojection residual rejects the point
  /// With two splint markers triangulated and the others seen in one view only, the jaw
  /// pose is found from their rays; a pose turned more than this from the splint frame's
  /// rest orientation is taken for a wrong image and dropped.
  double max_jaw_rotation_deg = 30.0;
  /// With two references triangulated and the third seen in one view only, the head pose is
  /// found from their rays (given the expected pose, e.g. the previous frame's); a pose turned
  /// more than this from the expected one is taken for a wrong image and dropped.
  double max_head_turn_deg = 10.0;
  /// The head and jaw poses refined on the images of their triangulated markers (least
  /// squares on the reprojection error, each view weighted by 1/view_sigma_px^2) rather than
  /// left at the rigid fit of the triangulated points.
  bool refine_on_images = true;
};

/// Triangulates the markers (`images` indexed like `layout.markers`), fits the head frame
/// from the references (three or more triangulated; or, given `expected_world_from_head`,
/// two and the third's image in one view) and the splint pose (from three or more
/// triangulated splint markers; or from two and the others' images in one view), and gives
/// the incisor and JawHei/JawAdv.
FrameGeometry ComputeFrameGeometry(const std::array<calib::ViewCamera, 2>& cameras,
                                   const TrackingLayout& layout,
                                   const std::vector<MarkerImages>& images,
                                   const GeometryOptions& options = {},
                                   const calib::Rigid3* expected_world_from_head = nullptr);

}  // namespace artiface::tracking
