// The rig file (JSON): what is known about the station before calibration: the camera's
// sensor size and an intrinsics guess, the two view regions of the sensor image, and
// optionally a nominal camera pose and mirror plane. The format is in docs/calibration.md.
#pragma once

#include <filesystem>
#include <string>

#include "calib/camera.h"

namespace artiface::calib {

struct RigFile {
  /// Camera (intrinsics guess), view regions, and the nominal pose and mirror if given.
  MirrorRig rig;
  /// True if the file gave "nominal": {cam_from_world, mirror_in_world}.
  bool has_nominal_geometry = false;
  /// Free text from the file ("name"), empty if none.
  std::string name;
};

/// Reads a rig file. Throws InputError naming the file, line/column (syntax) or field
/// (content) at fault: missing fields, non-positive focal lengths or sizes, view regions
/// outside the sensor or overlapping, a mirror normal of zero length, a non-rotation.
RigFile LoadRig(const std::filesystem::path& path);

/// Parses rig JSON text; `source` names it in error messages.
RigFile ParseRig(const std::string& text, const std::filesystem::path& source);

/// The JSON text of a rig file (always with the nominal geometry of `rig.rig`).
std::string RigToJson(const RigFile& rig);

/// Writes a rig file atomically. Throws InputError if it cannot be written.
void SaveRig(const std::filesystem::path& path, const RigFile& rig);

}  // namespace artiface::calib
