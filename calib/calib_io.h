// The calibration result file (JSON): the two models, which one is used, and the two view
// cameras the tracker triangulates with. The format is in docs/calibration.md.
#pragma once

#include <array>
#include <filesystem>
#include <string>

#include "calib/calibrate.h"
#include "calib/view_camera.h"

namespace artiface::calib {

/// What a consumer of a calibration needs.
struct CalibrationFile {
  std::string used;                   // "mirror" or "two-dlt"
  std::array<ViewCamera, 2> cameras;  // of the used model, by View
  double sigma_px = 0;                // the used model's residual sigma per coordinate
  std::array<double, 2> rms_px{};
};

/// The JSON text of a calibration result (both models, the choice and its reason).
std::string CalibrationToJson(const CalibrationResult& result);
/// Writes it atomically (no partial file on failure).
void SaveCalibration(const std::filesystem::path& path, const CalibrationResult& result);
/// Reads the used model of a calibration file. Throws InputError naming file and field.
CalibrationFile LoadCalibration(const std::filesystem::path& path);
/// Parses a calibration file's text (as a session keeps it); `source` names it in errors.
CalibrationFile ParseCalibration(const std::string& text, const std::filesystem::path& source);

}  // namespace artiface::calib
