// One calibration run from files, as `artiface calibrate` does it: read the rig, the object
// and the seeds, detect the object in every frame of a video or an image folder, calibrate
// both models, write the report and, only if everything succeeded, the calibration file.
#pragma once

#include <filesystem>
#include <iosfwd>
#include <string>

#include "calib/calibrate.h"
#include "calib/report.h"

namespace artiface::calib {

struct CalibrateJob {
  std::filesystem::path rig;     // rig file (JSON)
  std::filesystem::path object;  // calibration object file
  std::filesystem::path video;   // a video file, or
  std::filesystem::path images;  // a folder of images (sorted by name; png, jpg, tif, bmp)
  std::filesystem::path seeds;   // seeds file (plain-dot objects)
  std::filesystem::path out;     // calibration file to write
  std::filesystem::path report;  // report folder (default: beside `out`, <out stem>_report)
  int max_frames = 0;            // 0: all
  CalibrationOptions options;
};

struct CalibrateJobResult {
  CalibrationResult calibration;
  PeerBaseline baseline;
  int frames_read = 0;
};

/// Runs the job. Prints progress and the summary to `log`. Throws InputError (and writes no
/// calibration file) on any bad input: unreadable or malformed files, no frames, markers
/// not found, too few points, coplanar points, a degenerate pose.
CalibrateJobResult RunCalibrateJob(const CalibrateJob& job, std::ostream& log);

}  // namespace artiface::calib
