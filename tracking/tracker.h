// The per-frame tracking pipeline for the markers (skin beads, references, splint): a
// prediction per marker and view (constant velocity in the image once locked on; the 3D
// position through the last head pose at a cold start or after a loss), the sub-pixel
// bead measure in a small window around it, the removal of duplicate claims on one bead,
// the epipolar check through the triangulation residual, then the 3D geometry (head frame,
// jaw, incisor, JawHei and JawAdv) and a quality record. A marker that is not measured is
// flagged, never guessed; it is searched for again at its 3D prediction in the next frames.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calib/camera.h"
#include "calib/view_camera.h"
#include "tracking/beads.h"
#include "tracking/geometry.h"
#include "tracking/layout.h"

namespace artiface::tracking {

struct TrackerOptions {
  BeadDetectorOptions bead;
  GeometryOptions geometry;
  /// Search radius (px) when the marker is predicted from its 3D position (cold start,
  /// after a loss) rather than from its own image track.
  double reacquire_radius_px = 6.0;
  /// No search radius exceeds this fraction of the distance to another marker's prediction
  /// in the view (nor falls below min_search_radius_px).
  double neighbour_fraction = 0.4;
  double min_search_radius_px = 1.5;
  /// A skin marker not labelled (never seen nor placed) is searched for at its rest position
  /// moved as the references and the skin beads found around it in this frame have moved,
  /// nearest to them first (Tracker::Reacquire), rather than at its rest position with the
  /// others: a few clicks (the references, the splint) then label a frame whose jaw is open.
  bool grow_unlabelled = true;
  /// A skin marker measured in one view only is placed on that view's ray where it passes
  /// nearest to the line from its rest position along the jaw's displacement of it (from the
  /// rest pose to this frame's jaw pose), when that displacement is at least
  /// `jaw_line_min_mm`, the ray crosses the line well (the sine of their angle at least 0.3)
  /// and the point lies between `jaw_line_min_fraction` and 1.5 times the displacement from
  /// the rest position; else at the depth of its last placement. (Held at that depth, a chin
  /// marker seen in the front view only stays at its first depth as the chin recedes. A marker
  /// the jaw does not move, whose ray passes through its rest position, keeps its placement
  /// as before.)
  bool placement_along_jaw = true;
  double jaw_line_min_mm = 1.0;
  double jaw_line_min_fraction = 0.1;
  /// A skin marker not measured in a view and last placed in a frame with a jaw pose is
  /// searched for in re-acquisition where this frame's jaw pose moves it: its last placement
  /// plus its fraction of the jaw's displacement of its rest position since then. Its
  /// fraction is that displacement's share in its placement's offset from rest (from a frame
  /// where the displacement is at least `jaw_line_min_mm`); only a marker the jaw moves by at
  /// least `jaw_line_min_fraction` of it. (Else, or without a jaw pose, as its neighbours
  /// placed then and now have moved: those of the chin move more with the jaw than a marker
  /// above them, and in a fast opening that prediction overshot by 9 px.)
  bool predict_along_jaw = true;
  /// The bead detector's bound on a fit's radius against the one its depth gives
  /// (BeadDetectorOptions::min_expected_radius_ratio) is taken relative to the view's median
  /// ratio of the two over the last frame's triangulated beads measured by their outline, when
  /// that median is more than this away from 1: a blur wider than the detector's
  /// `edge_sigma_px` makes every outline smaller (at 1.0 px against 0.7, the profile view's
  /// median was 0.72-0.85, and the fixed bound refused a quarter of the marker points).
  double radius_scale_tolerance = 0.1;
  /// In a frame where a view's noise is not known yet (the first), the references' fits its
  /// bound would have taken are made again with it, the noise taken from the ring noise of
  /// the beads just fitted there (Tracker::Track, step 1b): the first frame's head pose.
  bool noise_from_first_fits = true;
  /// Without a head pose in a frame (its references not found), no marker is grown out
  /// (nothing is placed to grow from; at their rest positions the chin's markers would take
  /// their neighbours' beads): they wait for a frame with one.
  bool grow_only_with_head = true;
  /// Two markers predicted closer than the sum of their beads' radii (plus this margin, px)
  /// in a view overlap there (seen edge-on, two beads at different depths): neither is
  /// measured in that view (the merged blob is neither bead's), both are flagged ambiguous.
  double overlap_margin_px = 1.0;
  /// The most a marker moves in the head frame per frame (mm): a larger step means it took
  /// another bead (flagged inconsistent, not used).
  double max_step_mm = 4.0;
  /// ...except the splint's markers when all of them are triangulated and the jaw's rigid fit
  /// to them is within this RMS distance (mm): they then have the splint's shape, so each has
  /// its own bead, and the jaw may move them farther in a frame.
  double splint_rigid_mm = 0.3;
  /// Without a jaw pose, the splint markers' pattern is searched for this far (px) around
  /// their last prediction, by their colour (a fast jaw movement takes them out of reach),
  /// and matched to it under a 2D rigid motion.
  double splint_search_px = 40.0;
  /// Two markers whose measured centres lie closer than this fraction of the bead radius
  /// claim the same bead; the beads are then assigned to the markers by minimum total
  /// squared distance to their predictions (optimal assignment), and a marker left without
  /// a bead is flagged ambiguous.
  double duplicate_fraction = 1.0;
  /// Per view (front, profile): the lamps light the beads from the camera's side, so that
  /// the shaded-sphere fit may be used (BeadPrior::shaded_fit).
  std::array<bool, 2> shaded_fit{true, false};
  /// Per view: the direction toward its lamp in the view's camera frame, if known. Beads are
  /// then refined by the shaded-sphere fit with that light (BeadPrior::light_in_view), in
  /// either view, with the radius from the bead's diameter and its predicted depth.
  std::array<std::optional<Eigen::Vector3d>, 2> light_in_view;
  /// A bead found by its outline while its track is not locked on (the labelled frame, or
  /// after a gap) is refined by the shaded fit from the centre found, if the view's lamp is
  /// known; the refined centre stands if it lies within this distance (px) of that centre
  /// (0: no such refinement). Where the lamp is known when the bead is searched for, this
  /// happens within the search, under the residual bound its outline was taken by
  /// (BeadPrior::refine_light; the tracker sets BeadDetectorOptions::refine_px to this); a
  /// bead still measured by its outline alone (found before its view's lamp was estimated on
  /// this frame, or not refined there) is measured again from the centre found, on the lamp's
  /// path (RefineUnlocked).
  double refine_step_px = 0.5;
  /// Estimate each view's lamp direction (EstimateViewLight) on the first frame in which
  /// at least `light_min_beads` beads of the view are triangulated, and use it from then on.
  /// Off by default: it makes each bead's centre more accurate (docs/tracking.md); on the
  /// tracker's hidden-bead test takes it flags the same hidden and clear images, and one more of
  /// a partly covered bead's (skin17 in the profile view: the lamps change which of its fits
  /// pass the residual bound). The session pipeline turns it on (no wrong identity over the
  /// 34-item session, tests/pipeline/identity_test.cc), as does `artiface track --lamps`.
  bool estimate_light = false;
  int light_min_beads = 8;
  /// One lamp lights the scene: the profile view's lamp direction is the front view's carried
  /// through the cameras (not estimated from the profile's own beads).
  bool one_lamp = true;
};

/// Why a marker has no 3D position in a frame, or a doubt about it.
struct MarkerFlags {
  std::array<BeadStatus, 2> detection{BeadStatus::kNotFound, BeadStatus::kNotFound};
  std::array<bool, 2> predicted{false, false};  // a prediction existed (projects in the view)
  std::array<bool, 2> ambiguous{false, false};  // dropped: another marker claimed the bead
  /// (and ambiguous): predicted over another marker's bead in that view, not measured there
  std::array<bool, 2> overlapping{false, false};
  bool inconsistent = false;  // found in both views but the rays do not meet (epipolar)
  bool missing() const;       // no 3D position this frame
  /// Not measured in `view` (hidden, lost, outside, ambiguous, inconsistent).
  bool MissingIn(int view) const;
};

struct FrameQuality {
  int markers = 0;
  int missing = 0;       // markers without a 3D position
  int ambiguous = 0;     // markers with a dropped duplicate claim
  int inconsistent = 0;  // markers rejected by the epipolar check
  double rms_triangulation_residual_px = kNaN;
  double max_triangulation_residual_px = kNaN;
  double head_fit_rms_mm = kNaN;
  double jaw_fit_rms_mm = kNaN;
  /// References triangulated for the head frame: 3, or 2 and the third's ray (0: no head frame)
  int head_references = 0;
  bool head_valid = false;  // false: no face / references lost (the frame is not measured)
  bool jaw_valid = false;
  bool cold = false;  // predicted from 3D (cold start or after a loss) for some marker
};

struct TrackedFrame {
  int64_t frame = 0;
  std::vector<std::array<BeadMeasurement, 2>> beads;  // as the layout's markers
  std::vector<MarkerFlags> flags;
  FrameGeometry geometry;
  FrameQuality quality;
};

class Tracker {
 public:
  /// `regions`: the front and profile view rectangles of the image. `initial_world_from_head`:
  /// the head pose used to project the layout at the cold start (the rest pose, or a pose
  /// from a few clicks).
  Tracker(std::array<calib::ViewCamera, 2> cameras, std::array<cv::Rect, 2> regions,
          TrackingLayout layout, const calib::Rigid3& initial_world_from_head,
          TrackerOptions options = {});

  /// The initial labelling from clicks (or a labelled reference frame): each marker's
  /// approximate image per view (within the reacquire radius). The head pose (and the jaw
  /// pose) is fitted to the labelled references (splint markers) when they are labelled in
  /// both views, replacing the initial head pose. Without it, the cold start projects the
  /// layout at the initial head pose. The three references in both views suffice: the skin
  /// markers not labelled are grown out from them (TrackerOptions::grow_unlabelled), the
  /// splint is found by its colour's pattern around its rest pose.
  void SetInitialImages(const std::vector<MarkerImages>& images);

  /// Tracks one BGR frame (CV_8UC3, the cameras' size). Throws InputError naming the frame
  /// if the image has the wrong type or size.
  TrackedFrame Track(int64_t frame, const cv::Mat& bgr);

  const TrackingLayout& layout() const { return layout_; }
  /// Each view's lamp direction (given, or estimated once enough beads were seen), if any.
  const std::array<std::optional<Eigen::Vector3d>, 2>& light_in_view() const { return light_; }

 private:
  struct ViewTrack {
    std::optional<Eigen::Vector2d> last_px, previous_px;    // the last two measures, if consecutive
    std::optional<Eigen::Vector2d> seen_px;                 // the last measure, however old
    int frames_missed = 0;                                  // since seen_px
    Eigen::Vector2d velocity_px = Eigen::Vector2d::Zero();  // at seen_px (px per frame)
    double radius_px = 0;
    std::optional<ShadedSphereParams> shaded;  // the last measure's shaded fit, if any
  };
  struct MarkerTrack {
    std::array<ViewTrack, 2> views;
    std::optional<Eigen::Vector3d> head_mm;  // last measured position in the head frame
    int64_t head_frame = 0;                  // the frame of head_mm
    /// Its neighbours' head-frame positions in that frame (marker, position): a marker lost
    /// for a while is predicted to have moved as they have since (the skin moves smoothly).
    std::vector<std::pair<size_t, Eigen::Vector3d>> anchors;
    /// Its last placement in the head frame (skin markers): its triangulated position, or,
    /// measured in one view only, the point on that view's ray at its predicted depth. A bead
    /// never triangulated (skin02, seen in the front view only) is then predicted from where it
    /// was last seen, not from its rest position, moved as its neighbours placed in that frame
    /// (marker, position; one-view ones included) have moved since.
    std::optional<Eigen::Vector3d> placed_mm;
    std::vector<std::pair<size_t, Eigen::Vector3d>> placed_anchors;
    /// The jaw's displacement of the marker's rest position in the frame of placed_mm (if that
    /// frame had a jaw pose), and the marker's fraction of the displacement
    /// (TrackerOptions::predict_along_jaw), from the last placement in a frame where the
    /// displacement was at least jaw_line_min_mm: it may be older than placed_mm.
    std::optional<Eigen::Vector3d> placed_jaw_mm;
    std::optional<double> jaw_fraction;
  };

  std::optional<Eigen::Vector3d> PredictWorld(size_t marker) const;
  /// A skin marker never seen nor placed (not labelled): grown out from the markers found
  /// around it (Reacquire), if TrackerOptions::grow_unlabelled.
  bool Unplaced(size_t marker) const;
  /// Each skin marker's placement in the head frame of `g` (a valid head pose): triangulated
  /// if it is, else from its one measured view in `images` at its predicted depth.
  std::vector<std::optional<Eigen::Vector3d>> Placements(
      const FrameGeometry& g, const std::vector<MarkerImages>& images) const;
  /// A bead's silhouette radius (px) in view v from its diameter and the depth of `world`;
  /// 0 if it is behind the camera.
  double ExpectedRadiusPx(size_t v, const Eigen::Vector3d& world) const;
  /// How far the jaw pose `head_from_splint` moves marker i's rest position (head frame, mm)
  /// from where the rest pose puts it.
  Eigen::Vector3d JawDisplacementOfRest(size_t i, const calib::Rigid3& head_from_splint) const;
  void AssignBeads(int view, const std::vector<Eigen::Vector2d>& predicted,
                   const std::vector<double>& gates, TrackedFrame& out) const;
  /// The splint markers found by their colour in view v: the blobs of their colour within
  /// splint_search_px of their predicted pattern that match it one to one under a 2D rigid
  /// motion (unambiguously; within 2 px or 0.15 of the pattern's size), in its order.
  std::optional<std::vector<Eigen::Vector2d>> SplintPattern(
      const cv::Mat& bgr, size_t v, const std::vector<Eigen::Vector2d>& pattern) const;
  /// Measures the markers not measured in a view again at their prediction through this
  /// frame's poses (the unplaced ones grown out from the others); a bead found sets its
  /// marker's entries of `predicted`, `gates`, `priors` and `bead_opts`.
  void Reacquire(const cv::Mat& bgr, std::array<std::vector<Eigen::Vector2d>, 2>& predicted,
                 std::array<std::vector<double>, 2>& gates,
                 std::array<std::vector<BeadPrior>, 2>& priors,
                 std::array<std::vector<BeadDetectorOptions>, 2>& bead_opts,
                 TrackedFrame& out) const;
  /// Each view's lamp not yet known, estimated from this frame's triangulated white beads;
  /// per view, whether it was found now.
  std::array<bool, 2> EstimateLamps(const cv::Mat& bgr, const std::vector<MarkerImages>& images,
                                    const TrackedFrame& out);
  /// In the views flagged, each bead found by its outline while its track is not locked on,
  /// refined by the shaded fit from the centre found (TrackerOptions::refine_step_px).
  void RefineUnlocked(const cv::Mat& bgr, const std::array<std::vector<BeadPrior>, 2>& priors,
                      const std::array<std::vector<BeadDetectorOptions>, 2>& bead_opts,
                      const std::array<bool, 2>& views, TrackedFrame& out) const;

  std::array<calib::ViewCamera, 2> cameras_;
  std::array<cv::Rect, 2> regions_;
  std::array<std::optional<Eigen::Vector3d>, 2> light_;
  TrackingLayout layout_;
  TrackerOptions options_;
  std::vector<MarkerTrack> tracks_;
  std::vector<std::vector<size_t>> neighbours_;  // per skin marker, the nearest at rest
  std::array<double, 2> noise_grey_{0, 0};  // per view, the beads' median ring noise (0: none yet)
  /// Per view, the median ratio of the triangulated beads' outline radii to the radii their
  /// depth gives, where it is off 1 by more than TrackerOptions::radius_scale_tolerance, else
  /// 1 (BeadDetectorOptions::expected_radius_scale; 1 until measured).
  std::array<double, 2> radius_scale_{1, 1};
  std::array<std::vector<char>, 2> overlap_at_rest_;  // per view and marker
  calib::Rigid3 world_from_head_;                     // last valid (or initial)
  std::optional<calib::Rigid3> head_from_splint_;
};

}  // namespace artiface::tracking
