// Finding the calibration object's points in the two view regions of a sensor image.
//  - Coded objects (ArUco): markers are detected in each region; the profile region is seen
//    in the mirror, so it is flipped back before detection and the corners mapped back
//    (x -> right - x). Corners are refined to subpixel precision.
//  - Plain dots (semi-automatic, as in DLTcal): at least 6 seeded points per view (from a
//    seeds file, later from the GUI) give a DLT that predicts every other dot; each
//    prediction is snapped to the intensity-weighted centroid of the dark dot near it, the
//    DLT is refitted on all snapped dots and the predictions repeated; dots that cannot be
//    found, are ambiguous, or lie far from the refitted DLT are rejected and reported.
#pragma once

#include <array>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calib/calib_object.h"
#include "calib/calibrate.h"
#include "calib/camera.h"

namespace artiface::calib {

/// A point that was looked for and not accepted, and why.
struct RejectedPoint {
  int frame_index = 0;
  View view = View::kFront;
  int point_id = 0;
  std::string reason;
};

struct FrameDetection {
  FrameObservations observations;
  std::vector<RejectedPoint> rejected;
  /// Coded objects: the object's marker ids found per view.
  std::array<std::vector<int>, 2> markers_found;
  /// Dots: the refitted DLT of each view (to seed the next frame), if any.
  std::array<std::optional<Eigen::Matrix<double, 3, 4>>, 2> dlt;
};

/// Detects the object's ArUco markers in both views of an 8-bit grey or BGR image. Corners
/// are intersections of lines fitted to the markers' edges; with `lens` (a calibrated
/// camera) the edge points are undistorted first, so that the edges are straight lines.
FrameDetection DetectArucoFrame(const cv::Mat& image, const MirrorRig& rig,
                                const CalibObject& object, int frame_index,
                                const Intrinsics* lens = nullptr);

/// A hand-placed seed: the approximate image of one object point.
struct Seed {
  int frame_index = 0;
  View view = View::kFront;
  int point_id = 0;
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();
};

/// Reads a seeds file ("seed <frame> <front|profile> <point_id> <x_px> <y_px>" per line,
/// '#' comments). Throws InputError naming the file and line.
std::vector<Seed> LoadSeeds(const std::filesystem::path& path, const CalibObject& object);

struct DotOptions {
  /// Snapped dots farther than this from the refitted DLT's prediction are rejected, px.
  double max_residual_px = 1.5;
  /// Refit-and-predict rounds.
  int rounds = 3;
};

/// Detects the dots of a plain-dot object in both views of one frame. `seeds` are this
/// frame's seeds; a view with fewer than 6 seeds uses `previous` (the last frame's DLT) if
/// given. A view that has neither gives no points (and a RejectedPoint explaining why).
FrameDetection DetectDotsFrame(
    const cv::Mat& image, const MirrorRig& rig, const CalibObject& object, int frame_index,
    const std::vector<Seed>& seeds,
    const std::array<std::optional<Eigen::Matrix<double, 3, 4>>, 2>& previous = {},
    const DotOptions& options = {});

/// The detections of a whole calibration sequence, frame by frame (dots frames without
/// seeds are predicted from the previous frame's DLT).
class SequenceDetector {
 public:
  SequenceDetector(const MirrorRig& rig, const CalibObject& object, std::vector<Seed> seeds = {});
  /// Detects the object in one frame. Throws InputError on a bad image size or bad seeds.
  void Add(const cv::Mat& image, int frame_index);
  /// The observations of all frames. Throws InputError when a view has no frame with at
  /// least 6 points; for a coded object the message names the markers that were never
  /// found (and any found instead).
  std::vector<FrameObservations> Finish() const;
  const std::vector<RejectedPoint>& rejected() const { return rejected_; }
  /// Coded objects: the object's markers never found in a view (for the report).
  std::vector<int> MarkersNeverFound(View view) const;
  /// Coded objects: detects every frame again with a calibrated lens, so that the marker
  /// edges are fitted as straight lines in the undistorted image (the first pass fits them
  /// in the distorted image, where they bend slightly). Keeps the frames in memory (one
  /// grey image per frame). No effect for plain dots.
  void RedetectWithLens(const Intrinsics& lens);
  /// Plain dots: the second pass. Each dot's centroid, in the frames the calibration used, is
  /// corrected by the bias of the centroid of its predicted image (DotCentroidBias, through
  /// the calibration's model and the object's pose in that frame); frames the calibration
  /// did not use are left as detected. Starts from the first pass's centroids each time.
  /// Returns the number of observations corrected. No effect for coded objects.
  int CorrectDotsWithModel(const CalibrationResult& calibration);

 private:
  MirrorRig rig_;
  CalibObject object_;
  std::vector<Seed> seeds_;
  std::vector<FrameObservations> frames_;
  std::vector<FrameObservations> first_pass_;  // dots: the centroids as detected
  std::vector<std::pair<int, cv::Mat>> images_;  // coded objects: for RedetectWithLens
  std::vector<RejectedPoint> rejected_;
  std::array<std::vector<int>, 2> markers_seen_;
  std::array<std::optional<Eigen::Matrix<double, 3, 4>>, 2> previous_;
  int frames_added_ = 0;
};

/// Calibrates from a detected sequence in two passes, as `artiface calibrate` and the
/// application do: both models from the first detection, then the object's second pass
/// (coded: RedetectWithLens with the calibrated lens; dots: CorrectDotsWithModel) and both
/// models again. `frames_used` (optional) receives the final observations; `stage`
/// (optional) is told what each step is, before it starts ("calibrate", "second pass: ...").
CalibrationResult CalibrateSequence(SequenceDetector& detector, const CalibObject& object,
                                    const Intrinsics& sensor,
                                    const CalibrationOptions& options = {},
                                    std::vector<FrameObservations>* frames_used = nullptr,
                                    const std::function<void(const std::string&)>& stage = {});

/// Intensity-weighted centroid of the dark blob nearest `guess` in a window of half-size
/// `radius_px`; nothing if no isolated blob is found (touching the window's edge, or of
/// implausible size for `expected_radius_px`).
std::optional<Eigen::Vector2d> DotCentroid(const cv::Mat& grey, const Eigen::Vector2d& guess,
                                           int radius_px, double expected_radius_px,
                                           const ViewRegion& region, std::string* why = nullptr);

}  // namespace artiface::calib
