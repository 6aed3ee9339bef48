// The calibration report: per-view RMS and residuals of both models, the outliers and the
// points the detector rejected, the mirror angle, which model is used and why, OpenCV's
// calibrateCamera on the same data as a peer baseline, and a residual picture per view.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calib/calib_object.h"
#include "calib/calibrate.h"
#include "calib/detect.h"

namespace artiface::calib {

/// OpenCV's cv::calibrateCamera on each view alone (the profile view's image flipped so
/// that its reflected camera is a proper one), initialised from the linear DLT intrinsics
/// (CALIB_USE_INTRINSIC_GUESS; it refuses a non-planar object otherwise), same distortion
/// terms as ours (k1 k2 p1 p2).
struct PeerBaseline {
  bool ran = false;
  std::string message;             // why not, if it did not run
  std::array<double, 2> rms_px{};  // its reported RMS per view (2D distance)
  std::array<double, 2> fx_px{};
  /// Per view, where its Levenberg-Marquardt started ("from the linear guess", or from our
  /// fitted camera when it failed from there, with why).
  std::array<std::string, 2> start;
  /// Per view, the frames left out because OpenCV's own initial pose failed on them.
  std::array<std::vector<int>, 2> frames_left_out;
  double milliseconds = 0;
};

PeerBaseline RunOpenCvBaseline(const CalibObject& object,
                               const std::vector<FrameObservations>& frames,
                               const CalibrationResult& result, const Intrinsics& sensor);

/// A short text summary (the numbers `artiface calibrate` prints).
std::string SummaryText(const CalibrationResult& result);

/// The residual picture of one view: `background` (a frame of the sequence) dimmed, each
/// inlier's residual drawn as a line magnified `gain` times from its observed position,
/// outliers circled in red. BGR, the size of the view region. gain <= 0: chosen so that the
/// view's RMS residual is drawn about 20 px long.
cv::Mat ResidualPicture(const CalibrationResult& result, View view, const ViewRegion& region,
                        const cv::Mat& background, double gain = 0);

/// Writes report.md, residuals_front.png and residuals_profile.png to `dir` (atomically).
void WriteCalibrationReport(const std::filesystem::path& dir, const CalibrationResult& result,
                            const PeerBaseline& baseline,
                            const std::vector<RejectedPoint>& rejected, const MirrorRig& rig,
                            const cv::Mat& background);

}  // namespace artiface::calib
