// Calibration of the mirror-stereo station from a known 3D object seen in both views over a
// sequence of frames. Two models are fitted to the same observations:
//  - "two-dlt": an independent camera per view, each initialised by the 11-parameter DLT and
//    refined with lens distortion; the profile camera's pose (a reflection) is free.
//  - "mirror": the physical model: one camera (intrinsics and distortion shared by both
//    views) and a mirror plane; the profile view is the reflected camera (determinant -1).
// Both are refined jointly over all frames with the object's pose per frame as unknowns.
// World frame of the result: the camera (the front camera of the two-dlt model).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calib/calib_object.h"
#include "calib/camera.h"
#include "calib/view_camera.h"

namespace artiface::calib {

/// One detected object point in one view of one frame.
struct PointObservation {
  int point_id = 0;
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();
};

/// The detections of one frame in the two views (index static_cast<int>(View)).
struct FrameObservations {
  int frame_index = 0;
  std::array<std::vector<PointObservation>, 2> views;
};

struct CalibrationOptions {
  /// Fit the 6th-order radial coefficient k3 (otherwise kept at 0).
  bool estimate_k3 = false;
  /// An observation whose residual exceeds outlier_sigmas times the robust per-coordinate
  /// sigma of its view (and at least outlier_min_px) is rejected and reported.
  double outlier_sigmas = 5.0;
  double outlier_min_px = 0.05;
  int max_outlier_rounds = 4;
  int max_iterations = 100;
  /// Frames with fewer points than this (both views together) are skipped.
  int min_points_per_frame = 6;
  /// The mirror model is used unless its per-coordinate residual sigma exceeds the
  /// two-dlt model's by more than this factor (the mirror model does not explain the data).
  double mirror_acceptance_ratio = 1.25;
};

/// The residual of one observation after the fit.
struct ObservationResidual {
  int frame_index = 0;
  View view = View::kFront;
  int point_id = 0;
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();
  Eigen::Vector2d residual_px = Eigen::Vector2d::Zero();  // projected - observed
  bool outlier = false;
};

/// One fitted model.
struct ModelFit {
  std::string name;                   // "mirror" or "two-dlt"
  std::array<ViewCamera, 2> cameras;  // by View; world = the (front) camera's frame
  std::array<double, 2> rms_px{};     // per view: RMS of the 2D residual distance (inliers)
  std::array<int, 2> num_points{};    // per view: inlier observations
  /// Per view: the number of parameters the view's residuals use up (sum of leverages);
  /// the expected RMS under noise of RMS s is s * sqrt(1 - dof_used / (2 num_points)).
  std::array<double, 2> dof_used{};
  int num_parameters = 0;
  int num_residuals = 0;
  /// sqrt(sum of squared residuals / (num_residuals - num_parameters)), px per coordinate.
  double sigma_px = 0;
  int iterations = 0;
  bool converged = false;
  std::vector<int> frame_indices;       // the frames used, in order
  std::vector<Rigid3> cam_from_object;  // the object's pose in each used frame
  std::vector<ObservationResidual> residuals;
};

struct CalibrationResult {
  ModelFit mirror;
  ModelFit two_dlt;
  /// The mirror model's camera and mirror plane, in the camera's frame.
  Intrinsics camera;
  Plane mirror_in_cam;
  /// Angle between the mirror plane and the camera's optical axis, degrees.
  double mirror_to_axis_deg = 0;
  /// 1-sigma uncertainty of the mirror normal's direction, degrees (from the covariance).
  double mirror_normal_sigma_deg = 0;
  /// "mirror" or "two-dlt", and why.
  std::string used;
  std::string choice_reason;
  int reference_frame_index = 0;
  /// The linear DLT cameras of the reference frame (object frame), before refinement.
  std::array<ViewCamera, 2> dlt_initial;
  std::vector<std::string> warnings;  // skipped frames and the like

  const ModelFit& Used() const { return used == "mirror" ? mirror : two_dlt; }
};

/// Calibrates both models.
/// @param object  the calibration object (its point ids name the observations).
/// @param sensor  sensor size and an intrinsics guess (only the size is required).
/// @param frames  detections; frames with too few points are skipped with a warning.
/// @throws InputError with a message naming the frame, view or point when: an observation
///   names a point not in the object; no frame sees at least 6 points in a view; the points
///   seen are coplanar (the DLT needs a non-planar object or known intrinsics); the
///   configuration is degenerate (e.g. the object seen edge-on, or the profile view not a
///   mirror image); the fit does not determine the mirror.
CalibrationResult Calibrate(const CalibObject& object, const Intrinsics& sensor,
                            const std::vector<FrameObservations>& frames,
                            const CalibrationOptions& options = {});

}  // namespace artiface::calib
