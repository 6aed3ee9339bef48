// The ground-truth files of a synthetic session (docs/synth.md): the true rig (camera,
// mirror, view regions) as JSON, and per frame the points (3D world and head, 2D per view,
// visibility) and the frame's measures, generator parameters and head pose as CSV. Written
// row by row (flushed per frame) so that a long session can be read while it is written.
#pragma once

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "calib/camera.h"
#include "synth/scene.h"

namespace artiface::synth {

/// The rig as JSON ("artiface-rig", version 1) and back. Reading throws InputError naming
/// the file and the field.
std::string RigToJson(const calib::MirrorRig& rig);
calib::MirrorRig RigFromJson(const std::string& json, const std::string& file_name);

/// Appends frames to `<dir>/truth_points.csv` and `<dir>/truth_frames.csv` (created with
/// their header; numbers with 10 decimals, enough for the 1e-6 px consistency check).
class TruthWriter {
 public:
  explicit TruthWriter(const std::filesystem::path& dir);
  ~TruthWriter();
  TruthWriter(const TruthWriter&) = delete;
  TruthWriter& operator=(const TruthWriter&) = delete;

  void Append(const FrameTruth& truth);

 private:
  std::filesystem::path points_path_, frames_path_;
  std::FILE* points_ = nullptr;
  std::FILE* frames_ = nullptr;
};

/// One row of truth_points.csv.
struct TruthPointRow {
  int64_t frame = 0;
  std::string name;
  Eigen::Vector3d world_mm, head_mm;
  std::array<bool, 2> projects{false, false};
  std::array<Eigen::Vector2d, 2> image_px;
  std::array<bool, 2> visible{false, false};
  bool lost = false;
};

/// Reads truth_points.csv. Throws InputError naming the file and line on a malformed row.
std::vector<TruthPointRow> ReadTruthPoints(const std::filesystem::path& path);

}  // namespace artiface::synth
