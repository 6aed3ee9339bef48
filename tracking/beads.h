// Sub-pixel bead measurement in a small region of interest around a predicted position.
//
// A bead is a lit sphere: its shading moves the brightness centroid toward the light, while
// its silhouette (outline) is centred on the projection of the bead's centre. The measure
// therefore fits the silhouette, in a colour channel in which the bead vanishes whatever its
// shading: the component of each pixel orthogonal to the bead's colour direction in BGR space
// (`shade * colour` has no such component). In that channel a pixel is
// (1 - coverage) * background, so with a local background model (a plane per channel fitted
// on a ring around the bead) the background fraction is known per pixel, and a blurred-disc
// model of the coverage (centre, radius, background and foreground levels) is fitted by
// Gauss-Newton to the pixels of the edge band. The skin texture and the lighting scale the
// background but not the bead, which the per-pixel background fraction absorbs.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace artiface::tracking {

struct BeadDetectorOptions {
  /// How far (px) the bead may lie from the prediction.
  double search_radius_px = 4.0;
  /// Edge spread (px) of the blurred-disc model: optical blur and pixel footprint.
  double edge_sigma_px = 0.7;
  /// Background ring: from radius + ring_gap_px to radius + ring_gap_px + ring_width_px.
  double ring_gap_px = 1.6;
  double ring_width_px = 1.6;
  /// Minimum contrast (grey levels) of the background against the bead in the chroma
  /// channel; below it the bead cannot be seen against its surroundings.
  double min_contrast_grey = 6.0;
  /// Below this chroma contrast the bead is fitted in brightness as a shaded sphere.
  double min_chroma_contrast_grey = 15.0;
  /// The optics' blur (px) for the shaded-sphere model.
  double blur_sigma_px = 0.6;
  /// The beads' specular exponent (Blinn-Phong) for the shaded-sphere model: a property of
  /// the bead material (32 for the synthetic scene's plastic beads).
  double specular_exponent = 32;
  int sphere_iterations = 8;
  /// A shaded fit started from the previous frame's (BeadPrior::shaded_start) stands if its
  /// RMS residual is at most this multiple of the previous one's.
  double warm_rms_ratio = 1.25;
  /// The largest distance (px) between a re-acquired bead's outline fit and the shaded fit
  /// that refines it (BeadPrior::refine_light).
  double refine_px = 0.5;
  /// Without a known lamp the shaded fit tries two starts for the light's direction (it has
  /// local minima in it); the second only if the first's RMS residual exceeds this.
  double second_start_rms = 0.02;
  /// The shaded fit's background in brightness: a quadratic surface fitted on the ring around
  /// the bead (true), or the ring's plane. Next to a shading edge (beside the nose, under the
  /// lips) the skin's brightness curves across the bead, and a plane biases the centre. (The
  /// plane stays for the splint's markers, whose background includes its arms: BeadPrior::bars.)
  bool curved_background = true;
  /// Accepted fitted radius, as a fraction of the expected radius.
  double min_radius_ratio = 0.6, max_radius_ratio = 1.5;
  /// And, where the radius the bead's diameter and depth give is known
  /// (BeadPrior::expected_radius_px), as a fraction of that one. The prior's radius may be a
  /// track's last measure, which the ratios above follow down; this bound does not move. A
  /// disc fitted on an occluder's rim, or on a bead whose outline an occluder cuts, is small.
  /// (It applies to the fits whose radius is free: a fit with the radius held, such as the
  /// shaded fit with a known lamp, passes it.)
  double min_expected_radius_ratio = 0.75, max_expected_radius_ratio = 1.33;
  /// The typical ratio of a fitted radius to the expected one in this view: the bound above is
  /// taken relative to it (the tracker sets it where its median over a frame's beads is off 1:
  /// a blur wider than `edge_sigma_px` makes every outline fit smaller).
  double expected_radius_scale = 1.0;
  /// Maximum RMS residual of the fit, as a fraction of the background level; or, where the
  /// background is faint against the image noise (small beads, a view lit from behind) and
  /// the view's noise is known (`image_noise_grey`, chroma grey levels; 0: unknown), up to
  /// `max_rms_noise_ratio` times that noise.
  double max_rms_residual = 0.2;
  /// (That bound holds only where the ring around the bead is as smooth as the view's noise,
  /// within `max_ring_noise_ratio` of it.)
  double max_rms_noise_ratio = 1.5;
  double max_ring_noise_ratio = 1.4;
  double image_noise_grey = 0;
  int gauss_newton_iterations = 6;
  /// Coloured beads (not white): model the highlight, which has the light's colour and so
  /// shows in the chroma channel, as a blurred spot of this spread (px) inside the disc.
  bool model_highlight = true;
  double highlight_sigma_px = 0.7;
};

/// A straight band of the image: the points within `half_width_px` of the segment.
struct ImageStripe {
  Eigen::Vector2d from_px = Eigen::Vector2d::Zero(), to_px = Eigen::Vector2d::Zero();
  double half_width_px = 0;
  /// Adds to `cover` (the pixels of `box`, image coordinates, row-major) the share of each
  /// pixel the band covers, its edges (and ends) blurred by a Gaussian of `sigma_px`; each
  /// sum is held at 1 at most.
  void AddCoverage(const cv::Rect& box, double sigma_px, float* cover) const;
};

/// A shaded-sphere fit's parameters apart from its centre (its radius, ambient level, light
/// vector and highlight strength, in brightness grey levels) and its RMS residual: one frame's
/// fit of a bead, to start the next frame's fit of the same bead from.
struct ShadedSphereParams {
  double radius_px = 0, ambient = 0, highlight = 0;
  Eigen::Vector3d light = Eigen::Vector3d::Zero();  // with a known lamp: (strength, 0, 0)
  double rms = 0;
  bool known_lamp = false;  // fitted with the lamp's direction known (BeadPrior::light_in_view)
};

/// What is known of a bead before measuring it.
struct BeadPrior {
  Eigen::Vector2d predicted_px = Eigen::Vector2d::Zero();
  double radius_px = 3.0;               // expected silhouette radius
  cv::Vec3d colour_bgr{235, 235, 240};  // the bead's colour (its direction matters)
  cv::Rect region;                      // the view's region; the ROI stays inside it
  /// The view's lamps are on the camera's side of the beads, so that the shaded-sphere fit
  /// (brightness) may stand in where the chroma contrast is low. A view lit from behind (the
  /// station's mirror view) biases that fit toward the light: false there.
  bool shaded_fit = true;
  /// The direction toward the view's lamp in its camera frame (z forward), if known (fitted
  /// over many beads, see EstimateViewLight). The outline found in chroma is then refined by
  /// the shaded-sphere fit in brightness with this light held fixed, and the radius held at
  /// shaded_radius_px or radius_px (which must come from the bead's diameter and depth), whichever
  /// side the lamp is on: white beads have far more contrast in brightness than in chroma.
  std::optional<Eigen::Vector3d> light_in_view;
  /// The radius the shaded fit holds when light_in_view is given, if it differs from
  /// radius_px (0: radius_px), e.g. from the bead's diameter and its depth.
  double shaded_radius_px = 0;
  /// The radius the bead's diameter and depth give, if known (0: not known). A bead whose
  /// outline shows on one side only (the painted lips against the other) is fitted with its
  /// radius held at it: from one side, the radius and the centre across the edge are one.
  double expected_radius_px = 0;
  /// Straight bars of another object over the background next to the bead, whose place is
  /// known: the splint's arms leaving a splint marker. The local background takes them in as
  /// a blurred band of a level of its own (fitted on the ring with the plane), so that the
  /// outline's fit sees bead against bar where the bar meets the bead. Each bar runs from the
  /// bead's centre to `to_px`: the measure puts its `from_px` at the bead's sub-pixel start.
  std::vector<ImageStripe> bars;
  /// The previous frame's shaded-sphere fit of this bead (BeadMeasurement::shaded), if any:
  /// the shaded fit then starts from it (from this frame's outline or coarse centre), once,
  /// and falls back to its usual starts if that fit's residual is more than
  /// `BeadDetectorOptions::warm_rms_ratio` times the previous one's.
  std::optional<ShadedSphereParams> shaded_start;
  /// The view's lamp for a bead searched for again (its track not locked on: light_in_view
  /// is not given, and the outline alone finds the bead, under its own residual bounds): an
  /// outline fit that stands is refined by the shaded fit with this lamp, started from it, if
  /// that fit passes and lies within BeadDetectorOptions::refine_px of it (the measure keeps
  /// the outline's ring noise); otherwise the outline's measure stands.
  std::optional<Eigen::Vector3d> refine_light;
};

enum class BeadStatus {
  kFound = 0,
  kOutside,     // the search window leaves the view region
  kNoContrast,  // the surroundings have the bead's colour (occluder, dark background)
  kNotFound,    // no bead-like blob near the prediction
  kBadFit,      // the fit diverged, or its radius or residual is implausible
};
const char* BeadStatusName(BeadStatus status);

struct BeadMeasurement {
  BeadStatus status = BeadStatus::kNotFound;
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  double radius_px = 0;
  double contrast_grey = 0;      // background chroma magnitude around the bead
  double rms_residual = 0;       // of the fit, as a fraction of the contrast
  double ring_noise_grey = 0;    // the chroma's spread about the background model on the ring
  bool used_brightness = false;  // fitted as a shaded sphere (too little chroma around it)
  /// A searched-for bead's outline radius where the shaded fit refined it
  /// (BeadPrior::refine_light; 0 otherwise): radius_px is then the radius the fit held.
  double outline_radius_px = 0;
  /// The shaded fit's parameters (if used_brightness), for the next frame's start.
  std::optional<ShadedSphereParams> shaded;
  bool found() const { return status == BeadStatus::kFound; }
};

/// Measures one bead in `bgr` (CV_8UC3) near `prior.predicted_px`.
BeadMeasurement MeasureBead(const cv::Mat& bgr, const BeadPrior& prior,
                            const BeadDetectorOptions& options = {});

/// The direction toward a view's lamp (its camera frame, unit) that best explains the shading
/// of beads already found in that view: each prior's predicted_px is a bead's measured centre
/// (from MeasureBead without a light) and radius_px its expected radius. The sum over the
/// beads of the shaded fits' squared residuals is minimised over the sphere of directions
/// (60 directions, then four rounds of a finer grid around the best). A station's lamps do
/// not move during a take, so this is done once per view. Nothing if fewer than `min_beads`
/// beads fit in brightness.
std::optional<Eigen::Vector3d> EstimateViewLight(const cv::Mat& bgr, std::vector<BeadPrior> beads,
                                                 const BeadDetectorOptions& options = {},
                                                 int min_beads = 5);

/// Baselines for comparison (benchmarks and tests), in the same ROI as MeasureBead:
/// thresholding at mid-level above the ROI border's median grey, then intensity-weighted
/// moments of the connected component nearest the prediction.
std::optional<Eigen::Vector2d> ThresholdMomentsCentroid(const cv::Mat& bgr, const BeadPrior& prior,
                                                        const BeadDetectorOptions& options = {});
/// cv::SimpleBlobDetector (bright blobs, a narrow threshold band) on the ROI's grey image;
/// the keypoint nearest the prediction.
std::optional<Eigen::Vector2d> SimpleBlobCentroid(const cv::Mat& bgr, const BeadPrior& prior,
                                                  const BeadDetectorOptions& options = {});

}  // namespace artiface::tracking
