// `artiface calibrate`, `artiface triangulate` and `artiface synth calibration`: the
// command-line face of calib/ (mirror-stereo calibration) and of the synthetic calibration
// sequence. Errors are artiface::InputError, reported by main() with exit code 2; no
// calibration file is written unless the calibration succeeded.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>

#include "calib/calib_io.h"
#include "calib/calibrate_job.h"
#include "calib/triangulate.h"
#include "synth/calibration/calibration_scene.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::cli {
namespace {

Eigen::Vector2d ParsePixel(const std::string& text, const std::string& what) {
  std::istringstream in(text);
  double x = 0, y = 0;
  char comma = 0;
  if (!(in >> x >> comma >> y) || comma != ',') {
    throw InputError(what + ": expected x,y in pixels, found '" + text + "'");
  }
  return {x, y};
}

std::string FormatTriangulation(const std::string& id, const calib::Triangulation& t) {
  char line[256];
  std::snprintf(line, sizeof line, "%s,%.4f,%.4f,%.4f,%.4f,%.4f,%s\n", id.c_str(), t.point_mm.x(),
                t.point_mm.y(), t.point_mm.z(), t.rms_residual_px, t.uncertainty_mm,
                t.valid ? "ok" : "invalid");
  return line;
}

}  // namespace

void RegisterCalibCommands(CLI::App& app) {
  // calibrate
  auto job = std::make_shared<calib::CalibrateJob>();
  auto seeds = std::make_shared<std::string>();
  CLI::App* cal = app.add_subcommand(
      "calibrate",
      "Calibrate the mirror-stereo station from a known 3D object seen in both views: fits two "
      "independent DLT cameras and the physical mirror model, prints the per-view RMS, writes "
      "the calibration file and a report (only if the calibration succeeds).");
  cal->add_option("--rig", job->rig, "rig file (JSON): sensor, view regions")->required();
  cal->add_option("--object", job->object, "calibration object file")->required();
  auto* video = cal->add_option("--video", job->video, "calibration video");
  auto* images = cal->add_option("--images", job->images, "folder of calibration images");
  video->excludes(images);
  cal->add_option("--seeds", *seeds, "seeds file (plain-dot objects): >= 6 points per view");
  cal->add_option("--out", job->out, "calibration file to write (JSON)")->required();
  cal->add_option("--report", job->report, "report folder (default: <out>_report beside it)");
  cal->add_option("--max-frames", job->max_frames, "use at most this many frames (0: all)");
  cal->add_flag("--k3", job->options.estimate_k3, "also fit the radial coefficient k3");
  cal->callback([job, seeds] {
    calib::CalibrateJob j = *job;
    if (!seeds->empty()) j.seeds = *seeds;
    calib::RunCalibrateJob(j, std::cout);
  });

  // triangulate
  auto calib_path = std::make_shared<std::string>();
  auto points = std::make_shared<std::string>();
  auto front = std::make_shared<std::string>();
  auto profile = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto sigma = std::make_shared<double>(-1);
  CLI::App* tri = app.add_subcommand(
      "triangulate",
      "3D points (mm, camera frame) from their front and profile images with a calibration "
      "file; prints id,x_mm,y_mm,z_mm,residual_px,uncertainty_mm,status as CSV.");
  tri->add_option("--calib", *calib_path, "calibration file")->required();
  auto* pts_opt =
      tri->add_option("--points", *points,
                      "CSV file: id,front_x,front_y,profile_x,profile_y per line ('#' comments)");
  auto* f_opt = tri->add_option("--front", *front, "one point's front image: x,y");
  auto* p_opt = tri->add_option("--profile", *profile, "one point's profile image: x,y");
  f_opt->needs(p_opt);
  p_opt->needs(f_opt);
  pts_opt->excludes(f_opt);
  tri->add_option("--sigma", *sigma,
                  "image noise per coordinate for the 3D uncertainty, px (default: the "
                  "calibration's residual sigma)");
  tri->add_option("--out", *out, "write the CSV here instead of standard output");
  tri->callback([calib_path, points, front, profile, out, sigma] {
    const calib::CalibrationFile c = calib::LoadCalibration(*calib_path);
    const double s = *sigma > 0 ? *sigma : c.sigma_px;
    std::string csv = "id,x_mm,y_mm,z_mm,residual_px,uncertainty_mm,status\n";
    if (!front->empty()) {
      csv += FormatTriangulation("point",
                                 calib::TriangulatePoint(c.cameras, ParsePixel(*front, "--front"),
                                                         ParsePixel(*profile, "--profile"), s));
    } else if (!points->empty()) {
      std::istringstream in(ReadFile(*points));
      std::string line;
      for (int n = 1; std::getline(in, line); ++n) {
        if (line.empty() || line[0] == '#' || line.rfind("id,", 0) == 0) continue;
        std::istringstream ls(line);
        std::string id, field;
        double v[4];
        bool ok = static_cast<bool>(std::getline(ls, id, ','));
        for (double& x : v) {
          ok = ok && std::getline(ls, field, ',');
          if (!ok) break;
          try {
            x = std::stod(field);
          } catch (const std::exception&) {
            ok = false;
          }
        }
        if (!ok) {
          throw InputError(*points + ":" + std::to_string(n) +
                           ": expected id,front_x,front_y,profile_x,profile_y");
        }
        csv += FormatTriangulation(
            id, calib::TriangulatePoint(c.cameras, {v[0], v[1]}, {v[2], v[3]}, s));
      }
    } else {
      throw InputError("triangulate: give --points FILE or --front x,y --profile x,y");
    }
    if (out->empty()) {
      std::cout << csv;
    } else {
      WriteFileAtomically(*out, csv);
    }
  });
}

void RegisterSynthCalibrationCommand(CLI::App& synth_subcommand) {
  auto o = std::make_shared<synth::CalibrationSceneOptions>();
  auto dir = std::make_shared<std::string>();
  auto kind = std::make_shared<std::string>("aruco");
  CLI::App* c = synth_subcommand.add_subcommand(
      "calibration",
      "Render the synthetic calibration sequence: a known non-planar object (three faces of a "
      "box, ArUco markers or plain dots) in both views, with noise; writes frame_NNNN.png, "
      "rig.json, object.txt, truth.json and (dots) seeds.txt.");
  c->add_option("--out", *dir, "output folder")->required();
  c->add_option("--kind", *kind, "aruco or dots")->check(CLI::IsMember({"aruco", "dots"}));
  c->add_option("--frames", o->num_frames, "number of frames (object poses)");
  c->add_option("--noise", o->noise_sigma_grey, "sensor noise sigma, grey levels");
  c->add_option("--seed", o->seed, "random seed");
  c->callback([o, dir, kind] {
    synth::CalibrationSceneOptions opts = *o;
    opts.kind = *kind == "dots" ? calib::DetectionKind::kDots : calib::DetectionKind::kAruco;
    const synth::CalibrationScene scene = synth::MakeCalibrationScene(opts);
    synth::WriteCalibrationSequence(*dir, scene, opts);
    std::cout << "wrote " << opts.num_frames << " frames of the " << *kind
              << " calibration object to " << *dir << "\n";
  });
}

}  // namespace artiface::cli
