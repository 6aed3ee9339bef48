// The calibration object: a known rigid 3D object, its point ids and coordinates (mm), and
// how its points are found in an image: coded ArUco markers (the corners of each marker are
// points) or plain dots (found semi-automatically from seeds). The text format is in
// docs/calibration.md.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace artiface::calib {

enum class DetectionKind { kAruco, kDots };

/// One coded marker: its id in the dictionary and the ids of the four object points at its
/// corners, in OpenCV's order (the marker image's top-left, top-right, bottom-right,
/// bottom-left, seen from the front of the marker).
struct ObjectMarker {
  int marker_id = 0;
  std::array<int, 4> corner_point_ids{};
};

struct CalibObject {
  std::string name;
  DetectionKind detection = DetectionKind::kDots;
  /// For kAruco: an OpenCV predefined dictionary, by name ("DICT_4X4_50") and value.
  std::string dictionary_name;
  int dictionary_id = -1;
  /// For kDots: the dots' diameter (used to size the detector's search window).
  double dot_diameter_mm = 0;
  /// Point id -> coordinates in the object's frame, mm.
  std::map<int, Eigen::Vector3d> points_mm;
  /// For kDots, optional: the surface normal at a dot (object frame, unit length), used by the
  /// second detection pass to predict the dot's oblique image (see calib/dot_model.h).
  std::map<int, Eigen::Vector3d> normals;
  std::vector<ObjectMarker> markers;

  /// The coordinates of a point; InputError if the id is not in the object.
  const Eigen::Vector3d& Point(int id) const;
};

/// Reads a calibration object file. Throws InputError naming the file and line on any
/// malformed line, unknown keyword or dictionary, duplicate or unknown id, or an object
/// with fewer than 6 points; names the file when required lines are missing.
CalibObject LoadCalibObject(const std::filesystem::path& path);
/// Parses calibration object text; `source` names it in messages.
CalibObject ParseCalibObject(const std::string& text, const std::filesystem::path& source);
/// The text of a calibration object file (round-trips through ParseCalibObject).
std::string CalibObjectToText(const CalibObject& object);
void SaveCalibObject(const std::filesystem::path& path, const CalibObject& object);

/// OpenCV's predefined ArUco dictionary value for a name such as "DICT_4X4_50", or -1.
int ArucoDictionaryByName(const std::string& name);
/// The number of markers in a predefined dictionary (by value), or 0 if unknown.
int ArucoDictionarySize(int dictionary_id);

/// How far the points are from the best-fitting plane (RMS, mm) relative to their spread
/// (RMS distance from their centroid). Near 0 for coplanar points.
double NonPlanarity(const std::vector<Eigen::Vector3d>& points_mm);

}  // namespace artiface::calib
