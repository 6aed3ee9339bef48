// The one place where the pipeline calls the tracking. It turns one take's video, the
// session's calibration, rig, bead layout and the take's initial labelling into per-frame
// results in the session's result layout. Everything the tracking does not deliver yet is
// stored as missing (NaN) and flagged, never filled in. Markers come from tracking::Tracker,
// the lips from tracking::MeasureLips on every frame with a head frame. The one value that is
// not measured: with the station's incisor predictor, the incisor (JawHei, JawAdv) of a frame
// without the splint's pose is predicted from the skin beads, and its quality record's
// `incisor_source` says so.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "capture/frame_source.h"
#include "pipeline/assemble.h"
#include "pipeline/job.h"
#include "session/store.h"

namespace artiface::pipeline {

/// More bits of FrameResult::flags (docs/session.md), beside kFlagMarkerMissing/kFlagUnusable.
enum TrackingFlags : std::int64_t {
  kFlagLipsNotTracked = 4,  ///< the lips not measured: lip points, ProTop, LipHei, LipTop NaN
};

/// The layout of every result this adapter writes: incisor, lip01..lip30, skin01..skin32
/// (the model core's point names, head frame, mm), then JawHei JawAdv ProTop LipHei LipTop.
ResultLayout TrackedResultLayout();

struct TakeTrackingInput {
  std::filesystem::path video;   ///< the take's recording (.afv)
  std::string calibration_json;  ///< the session's current calibration (artiface-calibration)
  std::string rig_json;          ///< station file "rig": the two view regions
  std::string bead_layout_json;  ///< station file "bead_layout"
  std::vector<session::MarkerLabel> labels;  ///< clicks on the first frame's markers
  std::string name;                          ///< for messages, e.g. "take 3 (apa)"
  /// Each view's lamp direction (its camera frame), if known for the session
  /// (EstimateSessionLamps): the take's tracker uses it instead of estimating its own.
  std::array<std::optional<Eigen::Vector3d>, 2> lamps;
  /// Station file "incisor_predictor" (a group predictor, skin beads -> incisor); empty: the
  /// incisor only where the splint gives it. Frames with a head frame but no jaw pose and
  /// every input bead measured get the predicted incisor, JawHei and JawAdv
  /// (tracking::FillPredictedIncisor, as `artiface track --incisor-predictor`).
  std::string incisor_predictor_json;
};

/// What the tracking of a take gave, over all its frames.
struct TakeTrackingSummary {
  int frames = 0;
  int head_frames = 0;  ///< frames with a head frame (points and jaw measured)
  int jaw_frames = 0;   ///< frames with JawHei and JawAdv from the splint
  int predicted_incisor_frames = 0;  ///< frames with them predicted from the skin instead
  int lip_frames = 0;   ///< frames with the lips measured
  /// Wall-clock seconds, summed over the frames. The decoding runs on a thread of its own,
  /// a few frames ahead of the tracking (capture/frame_prefetcher.h), so the two overlap:
  /// `seconds_decoding` is that thread's time reading the frames, `seconds_tracking` the
  /// calling thread's time in Tracker::Track, and `seconds_waiting` the calling thread's
  /// time waiting for its next frame: the part of the decoding the tracking did not hide.
  double seconds_decoding = 0, seconds_tracking = 0, seconds_waiting = 0;
};

/// Tracks the take's frames [0, frame count) in order and hands over every
/// `batch_frames` consecutive results (and the last, shorter batch) to `sink`, from the
/// calling thread. The frames are decoded ahead on a thread of their own while the calling
/// thread tracks. Throws InputError naming the file or the frame on bad input (a video
/// that cannot be decoded, a labelling that names an unknown marker, a calibration, rig or
/// incisor predictor that does not parse or does not bind to the bead layout), Cancelled at a
/// check point between frames.
TakeTrackingSummary TrackTake(
    const TakeTrackingInput& input, int batch_frames,
    const std::function<void(std::vector<session::FrameResult>&&, bool last)>& sink,
    const JobContext& job);

/// TrackTake on frames decoded by the caller (the benchmark compares the ways of decoding):
/// `next_frame` yields the take's `frame_count` frames in order (`input.video` is not
/// read). The time spent in it is the summary's seconds_waiting; seconds_decoding stays 0.
TakeTrackingSummary TrackTakeFrames(
    const TakeTrackingInput& input, std::int64_t frame_count,
    const std::function<bool(capture::Frame&)>& next_frame, int batch_frames,
    const std::function<void(std::vector<session::FrameResult>&&, bool last)>& sink,
    const JobContext& job);

/// The station's lamps, once for a session: each view's lamp direction as the tracker
/// estimates it on the first frames of `input`'s take (up to `max_frames`), nothing for a view
/// where it was not found. The lamps do not move between takes; estimating them in every
/// take cost about two thirds of a 16-frame take's tracking (docs/tracking.md). Throws
/// InputError as TrackTake does.
std::array<std::optional<Eigen::Vector3d>, 2> EstimateSessionLamps(const TakeTrackingInput& input,
                                                                   int max_frames = 8);

}  // namespace artiface::pipeline
