// `artiface track`: the marker tracking of one take (tracking/track_take.h) from the station
// files (rig, calibration, bead layout), a video and the initial labelling of the first
// frame; writes one CSV row per frame (docs/formats.md). Nothing is written unless the whole
// take was tracked.
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "calib/calib_io.h"
#include "calib/rig_io.h"
#include "calib/view_camera.h"
#include "capture/frame_prefetcher.h"
#include "capture/recording.h"
#include "capture/video_file_source.h"
#include "cli/commands.h"
#include "formats/model_io.h"
#include "synth/ground_truth.h"
#include "tracking/incisor_prediction.h"
#include "tracking/layout.h"
#include "tracking/track_take.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::cli {
namespace {

struct TrackArgs {
  std::string rig, calib, layout, video, labels, out;
  std::string incisor_predictor;  // empty: the incisor only where the splint gives it
  bool lamps = false;
  bool quiet = false;
};

std::unique_ptr<capture::SeekableFrameSource> OpenVideo(const std::string& path) {
  std::unique_ptr<capture::SeekableFrameSource> src;
  if (path.ends_with(".afv")) {
    auto recording = std::make_unique<capture::RecordingReader>(path);
    // One pass from the first frame to the last: caching revisited frames would only copy
    // every frame once more.
    recording->set_cache_frames(0);
    src = std::move(recording);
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
  options.tracker.estimate_light = a.lamps;
  options.initial_images = tracking::ParseMarkerLabels(ReadFile(a.labels), layout, a.labels);
  // Read and checked against the layout before the take is tracked, so that a wrong file is
  // refused at once.
  std::optional<tracking::IncisorPredictor> incisor_predictor;
  if (!a.incisor_predictor.empty()) {
    const formats::GroupPredictorFile file = formats::LoadGroupPredictor(a.incisor_predictor);
    incisor_predictor = tracking::BindIncisorPredictor(file.predictor, file.point_names, layout,
                                                       a.incisor_predictor);
  }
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
  // The next frames are decoded on a thread of their own while this one tracks; an error of
  // the video comes out at its frame. Declared after `src`, so destroyed (its thread joined)
  // before it.
  capture::FramePrefetcher frames(*src);
  const tracking::FrameReader reader = [&](int64_t& frame, cv::Mat& bgr) {
    if (!frames.Read(f)) return false;
    if (f.format != capture::PixelFormat::kBgr24) {
      throw InputError(a.video + ": frame " + std::to_string(index) + " is not BGR");
    }
    frame = index++;
    bgr = f.image;
    return true;
  };
  auto records = tracking::TrackTake(
      reader, cameras, {RegionRect(rig.rig.front), RegionRect(rig.rig.profile)}, layout, options,
      [&](int64_t done) {
        if (!a.quiet && (done % 50 == 0 || done == total))
          std::fprintf(stderr, "\rtracked %lld / %lld frames", static_cast<long long>(done),
                       static_cast<long long>(total));
      });
  if (!a.quiet) std::fprintf(stderr, "\n");
  int predicted = 0;
  if (incisor_predictor) {
    for (auto& r : records) predicted += tracking::FillPredictedIncisor(*incisor_predictor, r);
  }
  WriteFileAtomically(a.out, tracking::FrameRecordsToCsv(layout, records));
  int head = 0, jaw = 0;
  for (const auto& r : records) {
    head += r.quality.head_valid;
    jaw += r.quality.jaw_valid;
  }
  std::printf("%zu frames tracked: %d with a head frame, %d with the jaw", records.size(), head,
              jaw);
  if (incisor_predictor) std::printf(", %d with the incisor predicted from the skin", predicted);
  std::printf("; wrote %s\n", a.out.c_str());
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
                "(view: front or profile), e.g. from clicks; the three references in both views "
                "suffice (the tracker finds the other markers from them)")
      ->required();
  c->add_option("--out", a->out, "CSV file to write (one row per frame)")->required();
  c->add_option("--incisor-predictor", a->incisor_predictor,
                "group predictor file (JSON, `artiface model predict-group --from skin --to "
                "incisor --out P.json` on a session recorded with the splint): on frames with a "
                "head frame but no jaw pose and every input bead measured, the incisor, JawHei "
                "and JawAdv are predicted from the skin beads (incisor_source: predicted)")
      ->check(CLI::ExistingFile);
  c->add_flag("--lamps", a->lamps,
              "estimate the lamp's direction from the first frame's beads and refine every "
              "bead by its shading from that frame on, as `session process` does (more accurate "
              "centres; docs/tracking.md)");
  c->add_flag("--quiet", a->quiet, "no progress on standard error");
  c->callback([a] { RunTrack(*a); });
}

}  // namespace artiface::cli
