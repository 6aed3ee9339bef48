// One take through the marker tracking: frames in, one FrameRecord per frame out (3D of
// every marker in the head frame, the lower incisor, JawHei and JawAdv, flags and
// residuals), the lip measures (LipRecord, from tracking/lips.h on frames with a head
// frame), and the record's CSV form (docs/formats.md).
//
// No video reading here (tracking/ depends on calib/ and model/ only): the caller hands a
// FrameReader that yields decoded BGR frames (the CLI wraps capture's readers).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calib/camera.h"
#include "calib/view_camera.h"
#include "tracking/geometry.h"
#include "tracking/layout.h"
#include "tracking/lips.h"
#include "tracking/tracker.h"

namespace artiface::tracking {

/// The lip measures of a frame (head frame, mm; docs/geometry.md), filled by the lip
/// tracking. NaN where not measured; `control_points_mm` empty or lip01..lip30.
struct LipRecord {
  double pro_top_mm = kNaN, lip_hei_mm = kNaN, lip_top_mm = kNaN, lip_wid_mm = kNaN;
  std::vector<Eigen::Vector3d> control_points_mm;
  std::string flag;  // why the lips are not measured ("" when they are)
};

/// One marker in one frame.
struct MarkerRecord {
  bool valid = false;  // triangulated, and the head frame exists
  Eigen::Vector3d head_mm = Eigen::Vector3d::Constant(kNaN);
  double residual_px = kNaN;  // triangulation (reprojection) RMS residual
  /// Per view, one letter: o measured, h not found (hidden or lost), c no contrast,
  /// b bad fit, x outside the view, a ambiguous (another marker took the bead), - not
  /// predicted there; then "i" if the two views' rays do not meet (epipolar check).
  std::string flag;
};

/// Where a frame's incisor (and so JawHei and JawAdv) comes from.
enum class IncisorSource {
  kNone = 0,   ///< not known in this frame
  kSplint,     ///< measured: the splint's pose (tracking/geometry.h)
  kPredicted,  ///< predicted from the skin beads (tracking/incisor_prediction.h)
};
/// "", "splint" or "predicted" (the CSV's `incisor_source`).
const char* IncisorSourceName(IncisorSource source);

struct FrameRecord {
  int64_t frame = 0;
  std::vector<MarkerRecord> markers;  // as the layout's markers
  Eigen::Vector3d incisor_head_mm = Eigen::Vector3d::Constant(kNaN);
  double jaw_hei_mm = kNaN, jaw_adv_mm = kNaN;
  IncisorSource incisor_source = IncisorSource::kNone;
  std::optional<LipRecord> lips;  // empty until the lip tracking fills it
  FrameQuality quality;
};

/// The record of a tracked frame.
FrameRecord MakeFrameRecord(const TrackedFrame& tracked);

/// Yields the next frame: its index and BGR image (CV_8UC3, the cameras' size); false at the
/// end of the take.
using FrameReader = std::function<bool(int64_t& frame, cv::Mat& bgr)>;

struct TrackTakeOptions {
  TrackerOptions tracker;
  /// The head pose used to project the layout at the cold start, when there is no labelling.
  calib::Rigid3 initial_world_from_head;
  /// The initial labelling (clicks on the first frame, or a labelled reference frame), as
  /// Tracker::SetInitialImages; empty: the cold start projects the layout.
  std::vector<MarkerImages> initial_images;
  /// The lips (tracking/lips.h), measured on every frame with a head frame; empty: not
  /// measured (the records' `lips` stay empty).
  std::optional<LipOptions> lips = LipOptions{};
};

/// Tracks a whole take. `progress(frames_done)` is called after every frame;
/// `check_cancelled()` before every frame, and stops the take by throwing (the pipeline's
/// Cancelled, for instance). Either may be empty. Throws InputError naming the frame for a
/// frame of the wrong size or type.
std::vector<FrameRecord> TrackTake(const FrameReader& next_frame,
                                   const std::array<calib::ViewCamera, 2>& cameras,
                                   const std::array<cv::Rect, 2>& regions,
                                   const TrackingLayout& layout, const TrackTakeOptions& options,
                                   const std::function<void(int64_t)>& progress = {},
                                   const std::function<void()>& check_cancelled = {});

/// The CSV text of a take's records (columns in docs/formats.md): one row per frame.
std::string FrameRecordsToCsv(const TrackingLayout& layout,
                              const std::vector<FrameRecord>& records);

/// Reads a labelling file: CSV lines `marker,view,u_px,v_px` (view: front or profile; '#'
/// comments and a header line starting with "marker" are skipped). Throws InputError naming
/// the file and line for an unknown marker or view, or a malformed number.
std::vector<MarkerImages> ParseMarkerLabels(const std::string& text, const TrackingLayout& layout,
                                            const std::string& file_name);

}  // namespace artiface::tracking
