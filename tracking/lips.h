// The blue-painted lips: chroma-key segmentation in both views, sub-pixel outer contours,
// the dark opening between the lips, the 30 lip control points of docs/geometry.md in the
// head frame, and the lip measures ProTop, LipHei, LipTop and LipWid (docs/tracking.md,
// section "Lips", says how and what accuracy is reached).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calib/camera.h"
#include "calib/view_camera.h"

namespace artiface::tracking {

struct LipOptions {
  /// The lip paint's colour (B, G, R), as it looks under the station's light. Only its
  /// chromaticity matters: a pixel is a key pixel if its normalised (r, g) chromaticity
  /// lies within `key_chroma_radius` of the key's, whatever its brightness.
  std::array<double, 3> key_bgr{190, 84, 34};
  double key_chroma_radius = 0.12;
  /// Key pixels must also be brighter (B+G+R) than this fraction of the key colour's.
  double key_min_brightness = 0.3;
  /// The mouth opening: pixels darker (B+G+R) than this fraction of the lips' median.
  double dark_fraction = 0.3;
  /// The mouth's level along the key's chroma direction as a fraction of the lips', used
  /// when the opening is too thin to measure it (the previous frame's is preferred).
  double mouth_level_fraction = 0.06;
  /// Diagnosis: a lip region smaller than this (px) is "mask empty"; one larger than
  /// `max_area_fraction` of the view region, or wider than `max_width_fraction` of it, is
  /// "mask covers the face".
  int min_area_px = 120;
  double max_area_fraction = 0.05;
  double max_width_fraction = 0.45;
  /// Margin (px) of the region of interest around the previous frame's lips.
  int roi_margin_px = 14;
  /// Step (px) of the coarse key scan of a whole view region (cold start).
  int coarse_step_px = 4;
};

enum class LipStatus {
  kOk = 0,
  kMaskEmpty,         // no (or too few) key pixels: lips not there, or wrong key colour
  kMaskCoversFace,    // the key takes a region far larger than lips: wrong key colour
  kContourNotClosed,  // the lip region touches the view region's border
  kFitFailed,         // contours found but the control points could not be placed
};
const char* LipStatusName(LipStatus status);

/// What one view gave.
struct LipViewResult {
  LipStatus status = LipStatus::kMaskEmpty;
  cv::Rect roi;                        // the part of the image searched (image pixels)
  cv::Rect lips_box;                   // bounding box of the lip region (image pixels)
  int key_area_px = 0;                 // key pixels found (over the whole region when cold)
  std::vector<Eigen::Vector2d> outer;  // sub-pixel outer contour, image pixels, closed loop
  bool open = false;                   // a dark opening was found between the lips
  double lip_level = 0;                // the lips' level along the key's chroma direction
  double mouth_level = 0;              // the opening's level (measured or assumed)
};

struct LipResult {
  LipStatus status = LipStatus::kMaskEmpty;  // kOk only if both views are ok and fitted
  std::string message;                       // what went wrong, for a diagnosis
  /// lip01..lip30, head frame, mm (valid if status == kOk). When the lips are closed the
  /// inner points (lip17..lip30) are placed on the straight line between the commissures
  /// and `inner_observed` is false: the contact line is not visible in the images.
  std::array<Eigen::Vector3d, 30> points_head{};
  bool open = false;
  bool inner_observed = false;
  /// The inner midline points' depth was measured (the opening's front edge in the profile);
  /// false: a default depth behind the outer contour (docs/tracking.md, "Lips").
  bool inner_depth_measured = false;
  double pro_top = 0, lip_hei = 0, lip_top = 0, lip_wid = 0;  // docs/geometry.md, mm
  std::array<LipViewResult, 2> views;                         // front, profile
};

/// Measures the lips in one frame. `bgr`: the whole 1280x720 (any size) 8-bit BGR image;
/// `cameras`: front and profile views (calib::ViewCamerasOf or a calibration); `regions`:
/// each view's rectangle of the image; `world_from_head`: this frame's head pose.
/// `previous`: the last frame's result (its lip boxes bound the search, its mouth level is
/// reused); nullptr or a failed result: the whole view regions are scanned.
/// Throws InputError if the options are unusable (e.g. a grey key colour).
LipResult MeasureLips(const cv::Mat& bgr, const std::array<calib::ViewCamera, 2>& cameras,
                      const std::array<cv::Rect, 2>& regions, const calib::Rigid3& world_from_head,
                      const LipOptions& options, const LipResult* previous = nullptr);

}  // namespace artiface::tracking
