#include "calib/calibrate_job.h"

#include <algorithm>
#include <ostream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "calib/calib_io.h"
#include "calib/detect.h"
#include "calib/rig_io.h"
#include "util/error.h"

namespace artiface::calib {

CalibrateJobResult RunCalibrateJob(const CalibrateJob& job, std::ostream& log) {
  const RigFile rig = LoadRig(job.rig);
  const CalibObject object = LoadCalibObject(job.object);
  std::vector<Seed> seeds;
  if (!job.seeds.empty()) seeds = LoadSeeds(job.seeds, object);
  if (object.detection == DetectionKind::kDots && seeds.empty()) {
    throw InputError(job.object.string() +
                     ": a plain-dot object needs seeds (--seeds): at least 6 points per view");
  }
  if (job.video.empty() == job.images.empty()) {
    throw InputError("give exactly one of a video (--video) or an image folder (--images)");
  }
  SequenceDetector detector(rig.rig, object, seeds);
  CalibrateJobResult out;
  cv::Mat first;
  auto add = [&](const cv::Mat& frame, int index, const std::string& name) {
    if (frame.empty()) throw InputError(name + ": cannot decode the image");
    if (frame.cols != rig.rig.camera.width_px || frame.rows != rig.rig.camera.height_px) {
      throw InputError(name + ": frame is " + std::to_string(frame.cols) + "x" +
                       std::to_string(frame.rows) + ", the rig's sensor is " +
                       std::to_string(rig.rig.camera.width_px) + "x" +
                       std::to_string(rig.rig.camera.height_px));
    }
    if (first.empty()) first = frame.clone();
    detector.Add(frame, index);
    ++out.frames_read;
  };
  if (!job.images.empty()) {
    if (!std::filesystem::is_directory(job.images)) {
      throw InputError(job.images.string() + ": not a folder");
    }
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::directory_iterator(job.images)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
      if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff" ||
          ext == ".bmp") {
        files.push_back(e.path());
      }
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) throw InputError(job.images.string() + ": no images in the folder");
    for (size_t i = 0; i < files.size(); ++i) {
      if (job.max_frames > 0 && static_cast<int>(i) >= job.max_frames) break;
      add(cv::imread(files[i].string(), cv::IMREAD_GRAYSCALE), static_cast<int>(i),
          files[i].string());
    }
  } else {
    cv::VideoCapture cap(job.video.string());
    if (!cap.isOpened()) throw InputError(job.video.string() + ": cannot open the video");
    cv::Mat frame;
    for (int i = 0; cap.read(frame); ++i) {
      if (job.max_frames > 0 && i >= job.max_frames) break;
      add(frame, i, job.video.string() + " frame " + std::to_string(i));
    }
    if (out.frames_read == 0) throw InputError(job.video.string() + ": no frames");
  }
  log << "detected the object in " << out.frames_read << " frames\n";
  detector.Finish();  // throws if a view has no frame with 6 points
  for (View v : {View::kFront, View::kProfile}) {
    const std::vector<int> missing = detector.MarkersNeverFound(v);
    if (object.detection == DetectionKind::kAruco && !missing.empty()) {
      log << "note: " << ViewName(v) << " view: markers never found:";
      for (int id : missing) log << " " << id;
      log << "\n";
    }
  }
  std::vector<FrameObservations> used_frames;
  out.calibration = CalibrateSequence(detector, object, rig.rig.camera, job.options, &used_frames,
                                      [&](const std::string& what) {
                                        if (what != "calibrate") log << what << "\n";
                                      });
  const std::vector<FrameObservations>& final_frames = used_frames;
  out.baseline = RunOpenCvBaseline(object, final_frames, out.calibration, rig.rig.camera);
  log << SummaryText(out.calibration);
  if (out.baseline.ran) {
    char line[160];
    std::snprintf(
        line, sizeof line,
        "OpenCV calibrateCamera per view (baseline): RMS front %.4f px, profile %.4f px\n",
        out.baseline.rms_px[0], out.baseline.rms_px[1]);
    log << line;
  }
  std::filesystem::path report = job.report;
  if (report.empty()) {
    report = job.out.parent_path() / (job.out.stem().string() + "_report");
  }
  WriteCalibrationReport(report, out.calibration, out.baseline, detector.rejected(), rig.rig,
                         first);
  SaveCalibration(job.out, out.calibration);  // last: only a complete calibration is written
  log << "wrote " << job.out.string() << " and " << report.string() << "/report.md\n";
  return out;
}

}  // namespace artiface::calib
