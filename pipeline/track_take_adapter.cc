#include "pipeline/track_take_adapter.h"

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include <nlohmann/json.hpp>

#include "calib/calib_io.h"
#include "calib/rig_io.h"
#include "capture/frame_prefetcher.h"
#include "capture/recording.h"
#include "formats/model_io.h"
#include "tracking/geometry.h"
#include "tracking/incisor_prediction.h"
#include "tracking/layout.h"
#include "tracking/lips.h"
#include "tracking/track_take.h"
#include "tracking/tracker.h"
#include "util/error.h"

namespace artiface::pipeline {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr int kLipPoints = 30, kSkinPoints = 32;
// Frames decoded ahead of the tracking: enough to ride out a slow frame of either side; each
// one is a 1280x720 BGR image (2.8 MB).
constexpr int kPrefetchFrames = 3;

std::string Two(int i) {
  char b[16];
  std::snprintf(b, sizeof b, "%02d", i);
  return b;
}

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// What every take's tracker starts from: the session's calibration, the view regions, the
// bead layout, the take's clicks and the head pose they give.
struct TakeSetup {
  calib::CalibrationFile cal;
  tracking::TrackingLayout layout;
  std::array<cv::Rect, 2> regions;
  std::vector<tracking::MarkerImages> clicks;
  calib::Rigid3 start;
  std::optional<tracking::IncisorPredictor> incisor_predictor;
};

TakeSetup PrepareTake(const TakeTrackingInput& in) {
  TakeSetup t;
  t.cal = calib::ParseCalibration(in.calibration_json, in.name + ": session calibration");
  const calib::RigFile rig = calib::ParseRig(in.rig_json, in.name + ": station file 'rig'");
  t.layout = tracking::TrackingLayoutFromJson(in.bead_layout_json,
                                              in.name + ": station file 'bead_layout'");
  if (!in.incisor_predictor_json.empty()) {
    const std::string source = in.name + ": station file 'incisor_predictor'";
    const formats::GroupPredictorFile file =
        formats::ParseGroupPredictorFile(in.incisor_predictor_json, source);
    t.incisor_predictor =
        tracking::BindIncisorPredictor(file.predictor, file.point_names, t.layout, source);
  }
  for (int v = 0; v < 2; ++v) {
    const calib::ViewRegion& r =
        rig.rig.Region(v == 0 ? calib::View::kFront : calib::View::kProfile);
    t.regions[static_cast<size_t>(v)] = cv::Rect(r.x, r.y, r.width, r.height);
  }

  // The initial labelling: clicks on the first frame. The head pose to start from is the
  // head frame these clicks give (the three references triangulated).
  t.clicks.assign(t.layout.markers.size(), {});
  for (const session::MarkerLabel& l : in.labels) {
    const int i = t.layout.IndexOf(l.marker);
    if (i < 0) throw InputError(in.name + ": labelling names an unknown marker '" + l.marker + "'");
    if (l.view != 0 && l.view != 1)
      throw InputError(in.name + ": labelling of " + l.marker + ": view must be 0 or 1");
    t.clicks[static_cast<size_t>(i)].image_px[static_cast<size_t>(l.view)] =
        Eigen::Vector2d(l.x, l.y);
  }
  const tracking::FrameGeometry start =
      tracking::ComputeFrameGeometry(t.cal.cameras, t.layout, t.clicks);
  if (!start.head_valid)
    throw InputError(in.name +
                     ": its labelling does not give a head frame (ref1, ref2 and ref3 must be "
                     "clicked in both views)");
  t.start = start.world_from_head;
  return t;
}

// The tracker of a take: each view's lamp estimated on the first frame (or the session's, if
// given) and every locked-on bead refined by its shading. On the 34-item session that halves
// the skin points' and JawAdv's errors and finds 17 % more marker points, with no bead taken
// for another (tests/pipeline/identity_test.cc, docs/tracking.md). The tracker's own default
// leaves the lamps off (see TrackerOptions).
tracking::Tracker MakeTakeTracker(const TakeSetup& t,
                                  const std::array<std::optional<Eigen::Vector3d>, 2>& lamps) {
  tracking::TrackerOptions topt;
  topt.estimate_light = true;
  topt.light_in_view = lamps;
  tracking::Tracker tracker(t.cal.cameras, t.regions, t.layout, t.start, topt);
  tracker.SetInitialImages(t.clicks);
  return tracker;
}

// The record of a frame without the splint's jaw pose with the incisor, JawHei and JawAdv the
// station's predictor gives, as `artiface track --incisor-predictor` fills them
// (tracking::FillPredictedIncisor); empty without a predictor or when an input bead is not
// measured.
std::optional<tracking::FrameRecord> PredictedIncisor(const TakeSetup& t,
                                                      const tracking::TrackedFrame& tf) {
  if (!t.incisor_predictor) return std::nullopt;
  tracking::FrameRecord rec = tracking::MakeFrameRecord(tf);
  if (!tracking::FillPredictedIncisor(*t.incisor_predictor, rec)) return std::nullopt;
  return rec;
}

}  // namespace

ResultLayout TrackedResultLayout() {
  ResultLayout l;
  l.points.push_back("incisor");
  for (int i = 1; i <= kLipPoints; ++i) l.points.push_back("lip" + Two(i));
  for (int i = 1; i <= kSkinPoints; ++i) l.points.push_back("skin" + Two(i));
  l.measures = {"JawHei", "JawAdv", "ProTop", "LipHei", "LipTop"};
  return l;
}

TakeTrackingSummary TrackTake(
    const TakeTrackingInput& in, int batch_frames,
    const std::function<void(std::vector<session::FrameResult>&&, bool)>& sink,
    const JobContext& job) {
  capture::RecordingReader reader(in.video);
  reader.Open();
  // One pass from the first frame to the last: the reader's cache of revisited frames would
  // only copy every frame once more.
  reader.set_cache_frames(0);
  const int64_t n = reader.FrameCount();
  // Declared after the reader: destroyed first (an exception, a cancellation), it stops and
  // joins its thread before the reader goes.
  capture::FramePrefetcher frames(reader, kPrefetchFrames);
  TakeTrackingSummary sum = TrackTakeFrames(
      in, n, [&](capture::Frame& f) { return frames.Read(f); }, batch_frames, sink, job);
  sum.seconds_decoding = frames.seconds_reading();
  return sum;
}

std::array<std::optional<Eigen::Vector3d>, 2> EstimateSessionLamps(const TakeTrackingInput& in,
                                                                   int max_frames) {
  capture::RecordingReader reader(in.video);
  reader.Open();
  reader.set_cache_frames(0);
  const TakeSetup setup = PrepareTake(in);
  tracking::Tracker tracker = MakeTakeTracker(setup, {});
  const int64_t n = std::min<int64_t>(reader.FrameCount(), max_frames);
  capture::Frame frame;
  for (int64_t f = 0; f < n; ++f) {
    if (!reader.Read(frame)) break;
    tracker.Track(f, frame.image);
    if (tracker.light_in_view()[0] && tracker.light_in_view()[1]) break;
  }
  return tracker.light_in_view();
}

TakeTrackingSummary TrackTakeFrames(
    const TakeTrackingInput& in, int64_t frame_count,
    const std::function<bool(capture::Frame&)>& next_frame, int batch_frames,
    const std::function<void(std::vector<session::FrameResult>&&, bool)>& sink,
    const JobContext& job) {
  ARTIFACE_CHECK(batch_frames > 0);
  const TakeSetup setup = PrepareTake(in);
  const tracking::TrackingLayout& layout = setup.layout;
  tracking::Tracker tracker = MakeTakeTracker(setup, in.lamps);

  // Where each output point comes from: the skin markers by name; lips are not tracked.
  const ResultLayout out_layout = TrackedResultLayout();
  std::vector<int> marker_of_point(out_layout.points.size(), -1);
  for (size_t p = 0; p < out_layout.points.size(); ++p)
    marker_of_point[p] = layout.IndexOf(out_layout.points[p]);

  const tracking::LipOptions lip_options;
  tracking::LipResult previous_lips;
  bool have_previous_lips = false;

  const int64_t n = frame_count;
  TakeTrackingSummary sum;
  std::vector<session::FrameResult> batch;
  capture::Frame frame;
  for (int64_t f = 0; f < n; ++f) {
    job.CheckCancelled();
    const auto t0 = std::chrono::steady_clock::now();
    if (!next_frame(frame)) {
      throw InputError(in.name + ": the video ends at frame " + std::to_string(f) + " of " +
                       std::to_string(n));
    }
    const auto t1 = std::chrono::steady_clock::now();
    const tracking::TrackedFrame tf = tracker.Track(f, frame.image);
    const auto t2 = std::chrono::steady_clock::now();
    sum.seconds_waiting += Seconds(t0, t1);
    sum.seconds_tracking += Seconds(t1, t2);
    ++sum.frames;

    session::FrameResult r;
    r.frame_index = static_cast<int>(f);
    r.points.assign(3 * out_layout.points.size(), kNan);
    r.measures.assign(out_layout.measures.size(), kNan);
    const tracking::FrameGeometry& g = tf.geometry;
    bool marker_missing = false;
    nlohmann::json missing = nlohmann::json::array();
    std::string incisor_source;  // "splint", "predicted" or "" (IncisorSourceName's names)
    if (g.head_valid) {
      ++sum.head_frames;
      for (size_t p = 0; p < out_layout.points.size(); ++p) {
        const int m = marker_of_point[p];
        if (m < 0) continue;
        const tracking::MarkerPoint& mp = g.markers[static_cast<size_t>(m)];
        if (!mp.valid) {
          marker_missing = true;
          missing.push_back(out_layout.points[p]);
          continue;
        }
        for (int k = 0; k < 3; ++k) r.points[3 * p + static_cast<size_t>(k)] = mp.head_mm[k];
      }
      if (g.jaw_valid && std::isfinite(g.jaw_hei_mm)) {
        ++sum.jaw_frames;
        incisor_source = "splint";
        for (int k = 0; k < 3; ++k) r.points[static_cast<size_t>(k)] = g.incisor_head_mm[k];
        r.measures[0] = g.jaw_hei_mm;
        r.measures[1] = g.jaw_adv_mm;
      } else if (const auto rec = PredictedIncisor(setup, tf)) {
        // No jaw pose (no splint, or the splint lost): the incisor from the skin beads.
        ++sum.predicted_incisor_frames;
        incisor_source = "predicted";
        for (int k = 0; k < 3; ++k) r.points[static_cast<size_t>(k)] = rec->incisor_head_mm[k];
        r.measures[0] = rec->jaw_hei_mm;
        r.measures[1] = rec->jaw_adv_mm;
      } else {
        marker_missing = true;
        missing.push_back("incisor");
      }
    }
    // The lips (tracking/lips.h) on frames with a head frame: the 30 points, ProTop and
    // LipHei; LipTop only when the inner contour is seen (closed lips show none).
    std::string lips_state = "no head frame";
    std::string lips_inner_depth = "none";  // measured, default, none (no lips)
    bool lips_ok = false;
    if (g.head_valid) {
      tracking::LipResult lr =
          tracking::MeasureLips(frame.image, setup.cal.cameras, setup.regions, g.world_from_head,
                                lip_options, have_previous_lips ? &previous_lips : nullptr);
      have_previous_lips = lr.status == tracking::LipStatus::kOk;
      if (lr.status == tracking::LipStatus::kOk) {
        lips_ok = true;
        ++sum.lip_frames;
        for (int i = 0; i < kLipPoints; ++i) {
          for (int k = 0; k < 3; ++k) {
            r.points[3 * static_cast<size_t>(1 + i) + static_cast<size_t>(k)] =
                lr.points_head[static_cast<size_t>(i)][k];
          }
        }
        lips_inner_depth = lr.inner_depth_measured ? "measured" : "default";
        r.measures[2] = lr.pro_top;
        r.measures[3] = lr.lip_hei;
        if (lr.inner_observed) {
          r.measures[4] = lr.lip_top;
          lips_state = "measured";
        } else {
          lips_state = "closed: inner contour not seen, LipTop not measured";
          missing.push_back("LipTop");
        }
        previous_lips = std::move(lr);
      } else {
        lips_state = std::string(tracking::LipStatusName(lr.status)) + ": " + lr.message;
      }
    }
    r.flags = lips_ok ? std::int64_t{0} : std::int64_t{kFlagLipsNotTracked};
    if (!g.head_valid) r.flags |= kFlagUnusable;
    if (marker_missing) r.flags |= kFlagMarkerMissing;
    const tracking::FrameQuality& q = tf.quality;
    auto num = [](double v) {
      return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
    };
    nlohmann::json qj = {{"markers", q.markers},
                         {"missing", q.missing},
                         {"ambiguous", q.ambiguous},
                         {"inconsistent", q.inconsistent},
                         {"rms_triangulation_residual_px", num(q.rms_triangulation_residual_px)},
                         {"max_triangulation_residual_px", num(q.max_triangulation_residual_px)},
                         {"head_fit_rms_mm", num(q.head_fit_rms_mm)},
                         {"head_references", q.head_references},
                         {"jaw_fit_rms_mm", num(q.jaw_fit_rms_mm)},
                         {"head_valid", q.head_valid},
                         {"jaw_valid", q.jaw_valid},
                         {"incisor_source", incisor_source},
                         {"cold", q.cold},
                         {"lips", lips_state},
                         {"lips_inner_depth", lips_inner_depth},
                         {"missing_points", missing}};
    if (g.head_valid) {
      const calib::Rigid3& h = g.world_from_head;
      nlohmann::json rot = nlohmann::json::array(), tr = nlohmann::json::array();
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) rot.push_back(h.rotation(i, j));
        tr.push_back(h.translation[i]);
      }
      qj["world_from_head"] = {{"rotation", rot}, {"translation_mm", tr}};
    }
    // Each marker without a 3D position and why, per view (front, profile).
    nlohmann::json lost = nlohmann::json::object();
    for (size_t m = 0; m < tf.flags.size(); ++m) {
      const tracking::MarkerFlags& mf = tf.flags[m];
      if (!mf.missing()) continue;
      nlohmann::json why = nlohmann::json::array();
      for (size_t v = 0; v < 2; ++v)
        why.push_back(mf.ambiguous[v]    ? "ambiguous"
                      : !mf.predicted[v] ? "no prediction"
                                         : tracking::BeadStatusName(mf.detection[v]));
      if (mf.inconsistent) why.push_back("inconsistent");
      lost[layout.markers[m].name] = why;
    }
    qj["missing_markers"] = lost;
    r.quality_json = qj.dump();
    batch.push_back(std::move(r));
    if (static_cast<int>(batch.size()) == batch_frames || f + 1 == n) {
      sink(std::move(batch), f + 1 == n);
      batch.clear();
    }
  }
  if (n == 0) sink({}, true);
  return sum;
}

}  // namespace artiface::pipeline
