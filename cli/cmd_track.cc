// `artiface track`: the marker tracking of one take (tracking/track_take.h) from the station
// files (rig, calibration, bead layout), a video and the initial labelling of the first
// frame; writes one CSV row per frame (docs/formats.md). Nothing is written unless the whole
// take was tracked.
#include <cstdio>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "calib/calib_io.h"
#include "calib/rig_io.h"
#include "calib/view_camera.h"
#include "capture/recording.h"
#include "capture/video_file_source.h"
#include "cli/commands.h"
#include "synth/ground_truth.h"
#include "tracking/layout.h"
#include "tracking/track_take.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::cli {
namespace {

struct TrackArgs {
  std::string rig, calib, layout, video, labels, out;
  bool quiet = false;
};

std::unique_ptr<capture::SeekableFrameSource> OpenVideo(const std::string& path) {
  std::unique_ptr<capture::SeekableFrameSource> src;
  if (path.ends_with(".afv")) {
    src = std::make_unique<capture::RecordingReader>(path);
  } else {
    src = std::make_unique<capture::VideoFileSource>(path);
  }
  src->Open();
  return src;
}

cv::Rect RegionRect(const calib::ViewRegion& r) { return {r.x, r.y, r.width, r.height}; }

void RunTrack(const TrackArgs& a) {
  const calib::RigFile rig = calib::LoadRig(a.rig);
  std::array<calib::ViewCamera, 2> cameras;
  if (!a.calib.empty()) {
    cameras = calib::LoadCalibration(a.calib).cameras;
  } else if (rig.has_nominal_geometry) {
    cameras = calib::ViewCamerasOf(rig.rig);
  } else if (ReadFile(a.rig).find("\"mirror_in_world\"") != std::string::npos) {
    // A synthetic session's rig.json holds the true rig (synth/ground_truth.h's format).
    cameras = calib::ViewCamerasOf(synth::RigFromJson(ReadFile(a.rig), a.rig));
  } else {
    throw InputError(a.rig + ": the rig has no nominal geometry; give --calib");
  }
  const tracking::TrackingLayout layout = tracking::ReadTrackingLayout(a.layout);
  tracking::TrackTakeOptions options;
  options.initial_images = tracking::ParseMarkerLabels(ReadFile(a.labels), layout, a.labels);
  auto src = OpenVideo(a.video);
  const calib::Intrinsics& k = cameras[0].intrinsics;
  if (src->width() != k.width_px || src->height() != k.height_px) {
    throw InputError(a.video + ": frames are " + std::to_string(src->width()) + "x" +
                     std::to_string(src->height()) + ", the calibration's sensor is " +
                     std::to_string(k.width_px) + "x" + std::to_string(k.height_px));
  }
  const int64_t total = src->FrameCount();
  int64_t index = 0;
  capture::Frame f;
  const tracking::FrameReader reader = [&](int64_t& frame, cv::Mat& bgr) {
    if (!src->Read(f)) return false;
    if (f.format != capture::PixelFormat::kBgr24) {
      throw InputError(a.video + ": frame " + std::to_string(index) + " is not BGR");
    }
    frame = index++;
    bgr = f.image;
    return true;
  };
  const auto records = tracking::TrackTake(
      reader, cameras, {RegionRect(rig.rig.front), RegionRect(rig.rig.profile)}, layout, options,
      [&](int64_t done) {
        if (!a.quiet && (done % 50 == 0 || done == total))
          std::fprintf(stderr, "\rtracked %lld / %lld frames", static_cast<long long>(done),
                       static_cast<long long>(total));
      });
  if (!a.quiet) std::fprintf(stderr, "\n");
  WriteFileAtomically(a.out, tracking::FrameRecordsToCsv(layout, records));
  int head = 0, jaw = 0;
  for (const auto& r : records) {
    head += r.quality.head_valid;
    jaw += r.quality.jaw_valid;
  }
  std::printf("%zu frames tracked: %d with a head frame, %d with the jaw; wrote %s\n",
              records.size(), head, jaw, a.out.c_str());
}

}  // namespace

void RegisterTrackCommand(CLI::App& app) {
  auto a = std::make_shared<TrackArgs>();
  CLI::App* c = app.add_subcommand(
      "track",
      "Track the beads, head references and splint markers of one take: 3D of every marker in "
      "the head frame, the lower incisor, JawHei and JawAdv, flags and residuals per frame, as "
      "CSV (columns in docs/formats.md)");
  c->add_option("--rig", a->rig, "rig file (JSON): sensor and view regions")->required();
  c->add_option("--calib", a->calib,
                "calibration file (JSON); without it, the rig's nominal geometry (or a "
                "synthetic session's true rig) is used");
  c->add_option("--layout", a->layout, "bead-layout file (artiface-bead-layout)")->required();
  c->add_option("--video", a->video, "the take: a station recording (.afv) or a video file")
      ->required();
  c->add_option("--labels", a->labels,
                "initial labelling of the first frame: CSV lines marker,view,u_px,v_px "
                "(view: front or profile), e.g. from clicks")
      ->required();
  c->add_option("--out", a->out, "CSV file to write (one row per frame)")->required();
  c->add_flag("--quiet", a->quiet, "no progress on standard error");
  c->callback([a] { RunTrack(*a); });
}

}  // namespace artiface::cli
