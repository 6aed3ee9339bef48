// The synthetic calibration sequence: a known non-planar calibration object (three faces of
// a box) moved through the face volume and seen in both views of the mirror-stereo station,
// rendered at the sensor's resolution by exact ray casting (lens distortion and the mirror
// included, edge pixels integrated over a Fibonacci lattice of 610 samples), with Gaussian sensor
// noise. Two kinds of object: coded (ArUco markers of OpenCV's dictionary on the three faces) and
// plain dots. The ground truth (the rig, the object, its pose per frame and the exact 2D projection
// of every visible point) is written beside the images.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calib/calib_object.h"
#include "calib/calibrate.h"
#include "calib/camera.h"
#include "calib/detect.h"

namespace artiface::synth {

struct CalibrationSceneOptions {
  calib::DetectionKind kind = calib::DetectionKind::kAruco;
  int num_frames = 20;
  /// Sensor noise, grey levels (standard deviation).
  double noise_sigma_grey = 2.0;
  uint64_t seed = 1;
  /// Edge of the box, mm; the three marked faces are x = side, y = 0 and z = 0.
  double box_side_mm = 80;
  /// Where the box's centre moves about (world, mm): the face volume of the station. The
  /// default suits DefaultCalibrationRig(); a session of the face scene uses its head's place.
  Eigen::Vector3d centre_mm{-80, 0, 600};
  /// Coded object: markers per face edge (n x n per face), DICT_4X4_50.
  int markers_per_edge = 2;
  /// Dots object: dots per face edge and their diameter.
  int dots_per_edge = 5;
  double dot_diameter_mm = 2;
  /// Supersampling: pixels that straddle an edge are integrated (box filter) over a
  /// Fibonacci lattice of at least n^2 samples (n = 24: 610 samples; see docs/calibration.md
  /// for why fewer are not enough).
  int supersampling = 24;
  /// Seeds written for the dots object: this many per view per frame, perturbed by up to
  /// seed_error_px (as clicked by hand).
  int seeds_per_view = 8;
  double seed_error_px = 1.0;
};

struct CalibrationScene {
  calib::MirrorRig rig;
  calib::CalibObject object;
  std::vector<calib::Rigid3> world_from_object;  // per frame
  /// Exact distorted 2D projections of each visible point (the truth), per frame.
  std::vector<calib::FrameObservations> truth;
};

/// The station used by the synthetic calibration sequence: 1280x720, fx 2400 px with mild
/// distortion, camera at the world origin looking +z, face centre near (-80, 0, 600) mm, a
/// mirror at 45 degrees through (100, 0, 600); front view = left half, profile = right half.
calib::MirrorRig DefaultCalibrationRig();

/// Builds the object, the poses and the truth (no rendering).
CalibrationScene MakeCalibrationScene(const CalibrationSceneOptions& options,
                                      const calib::MirrorRig& rig = DefaultCalibrationRig());

/// Renders one frame (8-bit grey, sensor size), noise included.
cv::Mat RenderCalibrationFrame(const CalibrationScene& scene, int frame,
                               const CalibrationSceneOptions& options);

/// Seeds as a person would click them for the dots object: options.seeds_per_view points per
/// view per frame, spread over the view's points (and so over the object's faces), each off
/// by up to options.seed_error_px.
std::vector<calib::Seed> SimulatedSeeds(const CalibrationScene& scene,
                                        const CalibrationSceneOptions& options);

/// Writes the sequence to `dir`: frame_0000.png ..., rig.json (with the true geometry as
/// "nominal"), object.txt, truth.json (poses and exact 2D points) and, for the dots object,
/// seeds.txt (see docs/calibration.md). Creates `dir` if needed.
void WriteCalibrationSequence(const std::filesystem::path& dir, const CalibrationScene& scene,
                              const CalibrationSceneOptions& options);

}  // namespace artiface::synth
