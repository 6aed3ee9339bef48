#include "tracking/tracker.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "calib/triangulate.h"
#include "tracking/assignment.h"
#include "util/error.h"

namespace artiface::tracking {
namespace {

// The splint's arms leaving marker `i` (BeadPrior::bars): a band to each arm's other end
// where `other_end` knows it, as wide as the arm at the bead's image scale.
template <class OtherEnd>
void ArmsOf(const TrackingLayout& layout, size_t i, OtherEnd other_end, BeadPrior& prior) {
  if (!(layout.splint_arm_width_mm > 0)) return;
  const double half = prior.radius_px * layout.splint_arm_width_mm / layout.bead_diameter_mm;
  for (const std::array<int, 2>& arm : layout.splint_arms) {
    const size_t a = static_cast<size_t>(arm[0]), b = static_cast<size_t>(arm[1]);
    if (a != i && b != i) continue;
    const std::optional<Eigen::Vector2d> end = other_end(a == i ? b : a);
    if (end) prior.bars.push_back({prior.predicted_px, *end, half});
  }
}

// The point of view `camera`'s ray through `px` at the depth (camera z) of `guess_world`.
std::optional<Eigen::Vector3d> AtDepthOnRay(const calib::ViewCamera& camera,
                                            const Eigen::Vector2d& px,
                                            const Eigen::Vector3d& guess_world) {
  const Eigen::Matrix3d r = camera.cam_from_world.leftCols<3>();
  const Eigen::Vector3d t = camera.cam_from_world.col(3);
  const double z = (r * guess_world + t).z();
  if (!(z > 0)) return std::nullopt;
  const Eigen::Vector2d n = calib::NormalisedFromPixel(camera, px);
  // The linear part is orthogonal (a rotation, or a reflection for the mirror's view).
  return Eigen::Vector3d(r.transpose() * (Eigen::Vector3d(n.x() * z, n.y() * z, z) - t));
}

// The median (the upper one of an even count) of `v`, which it reorders; `v` not empty.
double UpperMedian(std::vector<double>& v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// The point of view `camera`'s ray through `px` nearest to the line through `from_world`
// along `along_world`, if the two are well apart in direction (sine of their angle at least
// `min_sine`) and the point on the line lies within `s_range` times `along_world` of
// `from_world`.
std::optional<Eigen::Vector3d> OnRayNearestToLine(const calib::ViewCamera& camera,
                                                  const Eigen::Vector2d& px,
                                                  const Eigen::Vector3d& from_world,
                                                  const Eigen::Vector3d& along_world,
                                                  double min_sine, std::array<double, 2> s_range) {
  const Eigen::Matrix3d r = camera.cam_from_world.leftCols<3>();
  const Eigen::Vector3d t = camera.cam_from_world.col(3);
  const Eigen::Vector2d n = calib::NormalisedFromPixel(camera, px);
  const Eigen::Vector3d o = -r.transpose() * t;  // the centre
  const Eigen::Vector3d u = (r.transpose() * Eigen::Vector3d(n.x(), n.y(), 1.0)).normalized();
  const double len = along_world.norm();
  if (!(len > 0)) return std::nullopt;
  const Eigen::Vector3d d = along_world / len;
  const double c = u.dot(d);
  const double sine2 = 1 - c * c;
  if (sine2 < min_sine * min_sine) return std::nullopt;
  // Closest points o + a u and from + b d: a - c b = u.(from - o), c a - b = d.(from - o).
  const Eigen::Vector3d w = from_world - o;
  const double p = u.dot(w), q = d.dot(w);
  const double a = (p - c * q) / sine2;
  const double b = (c * p - q) / sine2;
  if (!(a > 0) || b < s_range[0] * len || b > s_range[1] * len) return std::nullopt;
  return Eigen::Vector3d(o + a * u);
}

}  // namespace

bool MarkerFlags::MissingIn(int view) const {
  return detection[static_cast<size_t>(view)] != BeadStatus::kFound ||
         ambiguous[static_cast<size_t>(view)] || inconsistent;
}

bool MarkerFlags::missing() const { return MissingIn(0) || MissingIn(1); }

Tracker::Tracker(std::array<calib::ViewCamera, 2> cameras, std::array<cv::Rect, 2> regions,
                 TrackingLayout layout, const calib::Rigid3& initial_world_from_head,
                 TrackerOptions options)
    : cameras_(std::move(cameras)),
      regions_(regions),
      layout_(std::move(layout)),
      options_(std::move(options)),
      tracks_(layout_.markers.size()),
      world_from_head_(initial_world_from_head) {
  light_ = options_.light_in_view;
  // A searched-for bead's refinement by the lamp within its search keeps the same bound as
  // RefineUnlocked's.
  options_.bead.refine_px = options_.refine_step_px;
  // The markers whose images overlap at rest, per view.
  for (size_t v = 0; v < 2; ++v) {
    overlap_at_rest_[v].assign(layout_.markers.size(), 0);
    std::vector<std::optional<Eigen::Vector2d>> px(layout_.markers.size());
    std::vector<double> radius(layout_.markers.size(), 0);
    for (size_t i = 0; i < layout_.markers.size(); ++i) {
      const MarkerSpec& m = layout_.markers[i];
      const Eigen::Vector3d head = m.kind == MarkerKind::kSplint
                                       ? Eigen::Vector3d(m.rest_mm + layout_.incisor_rest_head_mm)
                                       : m.rest_mm;
      const Eigen::Vector3d world = world_from_head_ * head;
      px[i] = cameras_[v].Project(world);
      radius[i] = ExpectedRadiusPx(v, world);
    }
    for (size_t i = 0; i < px.size(); ++i)
      for (size_t j = i + 1; j < px.size(); ++j) {
        if (!px[i] || !px[j]) continue;
        const double reach = radius[i] + radius[j] + options_.overlap_margin_px;
        if ((*px[i] - *px[j]).squaredNorm() < reach * reach)
          overlap_at_rest_[v][i] = overlap_at_rest_[v][j] = 1;
      }
  }
  // Each skin marker's nearest skin markers at rest (references and splint markers move
  // otherwise): its anchors while it is lost.
  constexpr size_t kNeighbours = 4;
  neighbours_.resize(layout_.markers.size());
  for (size_t i = 0; i < layout_.markers.size(); ++i) {
    if (layout_.markers[i].kind != MarkerKind::kSkin) continue;
    std::vector<std::pair<double, size_t>> by_distance;
    for (size_t j = 0; j < layout_.markers.size(); ++j)
      if (j != i && layout_.markers[j].kind == MarkerKind::kSkin)
        by_distance.emplace_back((layout_.markers[j].rest_mm - layout_.markers[i].rest_mm).norm(),
                                 j);
    std::sort(by_distance.begin(), by_distance.end());
    for (size_t k = 0; k < std::min(kNeighbours, by_distance.size()); ++k)
      neighbours_[i].push_back(by_distance[k].second);
  }
}

void Tracker::SetInitialImages(const std::vector<MarkerImages>& images) {
  if (images.size() != layout_.markers.size()) {
    throw InputError("initial labelling: " + std::to_string(images.size()) +
                     " markers given, the layout has " + std::to_string(layout_.markers.size()));
  }
  // The head (and jaw) pose of the labelled frame, from the labelled references (and splint
  // markers): it gives the beads' expected sizes and the 3D predictions of the markers not
  // labelled. Clicks are a pixel or so off: a looser residual bound.
  GeometryOptions loose = options_.geometry;
  loose.max_residual_px = std::max(loose.max_residual_px, 3.0);
  const FrameGeometry g = ComputeFrameGeometry(cameras_, layout_, images, loose);
  if (g.head_valid) world_from_head_ = g.world_from_head;
  if (g.jaw_valid) head_from_splint_ = g.head_from_splint;
  for (size_t i = 0; i < images.size(); ++i)
    for (size_t v = 0; v < 2; ++v) {
      ViewTrack& vt = tracks_[i].views[v];
      vt = ViewTrack{};
      if (!images[i].image_px[v]) continue;
      vt.seen_px = images[i].image_px[v];
      vt.frames_missed = 1;
    }
}

double Tracker::ExpectedRadiusPx(size_t v, const Eigen::Vector3d& world) const {
  const double z = (cameras_[v].cam_from_world * world.homogeneous()).z();
  return z > 0 ? cameras_[v].intrinsics.fx_px * 0.5 * layout_.bead_diameter_mm / z : 0.0;
}

Eigen::Vector3d Tracker::JawDisplacementOfRest(size_t i,
                                               const calib::Rigid3& head_from_splint) const {
  // The splint frame at rest: the head's axes, its origin at the rest incisor.
  const Eigen::Vector3d& rest = layout_.markers[i].rest_mm;
  return head_from_splint * Eigen::Vector3d(rest - layout_.incisor_rest_head_mm) - rest;
}

std::vector<std::optional<Eigen::Vector3d>> Tracker::Placements(
    const FrameGeometry& g, const std::vector<MarkerImages>& images) const {
  const size_t n = layout_.markers.size();
  std::vector<std::optional<Eigen::Vector3d>> placed(n);
  const calib::Rigid3 head_from_world = g.world_from_head.Inverse();
  for (size_t i = 0; i < n; ++i) {
    if (layout_.markers[i].kind != MarkerKind::kSkin) continue;
    if (g.markers[i].valid) {
      placed[i] = g.markers[i].head_mm;
      continue;
    }
    const bool in0 = images[i].image_px[0].has_value(), in1 = images[i].image_px[1].has_value();
    if (in0 == in1) continue;  // in neither view, or in both and not triangulated
    const size_t v = in0 ? 0 : 1;
    const MarkerTrack& t = tracks_[i];
    const Eigen::Vector3d guess = t.placed_mm ? *t.placed_mm : layout_.markers[i].rest_mm;
    std::optional<Eigen::Vector3d> world;
    if (options_.placement_along_jaw && g.jaw_valid) {
      // The jaw's displacement of the marker's rest position since the rest pose: a skin
      // marker of the lower face moves along it, by a fraction of it.
      const Eigen::Vector3d& rest = layout_.markers[i].rest_mm;
      const Eigen::Vector3d displacement = JawDisplacementOfRest(i, g.head_from_splint);
      if (displacement.norm() >= options_.jaw_line_min_mm) {
        const Eigen::Vector3d from = g.world_from_head * rest;
        const Eigen::Vector3d along = g.world_from_head.rotation * displacement;
        world = OnRayNearestToLine(cameras_[v], *images[i].image_px[v], from, along, 0.3,
                                   {options_.jaw_line_min_fraction, 1.5});
      }
    }
    if (!world)
      world = AtDepthOnRay(cameras_[v], *images[i].image_px[v], g.world_from_head * guess);
    if (world) placed[i] = head_from_world * *world;
  }
  return placed;
}

bool Tracker::Unplaced(size_t i) const {
  if (!options_.grow_unlabelled || layout_.markers[i].kind != MarkerKind::kSkin) return false;
  const MarkerTrack& t = tracks_[i];
  if (t.head_mm || t.placed_mm) return false;
  for (const ViewTrack& vt : t.views)
    if (vt.seen_px || vt.last_px) return false;
  return true;
}

std::optional<Eigen::Vector3d> Tracker::PredictWorld(size_t i) const {
  const MarkerSpec& m = layout_.markers[i];
  Eigen::Vector3d head;
  if (tracks_[i].head_mm) {
    head = *tracks_[i].head_mm;
  } else if (m.kind == MarkerKind::kSplint) {
    // The splint frame's origin is the incisor at rest: without a jaw pose, the rest pose
    // puts it at the layout's rest incisor.
    head = head_from_splint_ ? (*head_from_splint_ * m.rest_mm)
                             : Eigen::Vector3d(m.rest_mm + layout_.incisor_rest_head_mm);
  } else if (tracks_[i].placed_mm) {
    head = *tracks_[i].placed_mm;  // seen in one view only: on its ray at its predicted depth
  } else {
    head = m.rest_mm;
  }
  return world_from_head_ * head;
}

std::array<bool, 2> Tracker::EstimateLamps(const cv::Mat& bgr,
                                           const std::vector<MarkerImages>& images,
                                           const TrackedFrame& out) {
  // From this frame's triangulated beads (their centres as measured, their radii from their
  // depth), at most 16 of them spread over the layout.
  std::array<bool, 2> fresh{false, false};
  const size_t n = layout_.markers.size();
  for (size_t v = 0; v < 2; ++v) {
    if (light_[v]) continue;
    // One lamp lights both views: the profile view's direction follows from the front's
    // through the two cameras' rotations (the profile's is the mirror's reflected one). Its
    // own estimate is not trusted: lit from behind, its beads show a rim whose fit has
    // minima about 17 and 170 deg off (17 deg in 14 of the 34 corpus takes in a scratch run;
    // docs/tracking.md).
    if (v == 1 && options_.one_lamp) {
      if (!light_[0]) continue;
      const Eigen::Matrix3d front = cameras_[0].cam_from_world.leftCols<3>();
      const Eigen::Matrix3d profile = cameras_[1].cam_from_world.leftCols<3>();
      light_[1] = (profile * front.inverse() * *light_[0]).normalized();
      fresh[1] = true;
      continue;
    }
    std::vector<BeadPrior> beads;
    for (size_t i = 0; i < n; ++i) {
      const MarkerPoint& p = out.geometry.markers[i];
      if (!p.valid || !images[i].image_px[v]) continue;  // (a marker that jumped has none)
      // White beads only: the splint's coloured markers are small, touch the splint's bars in
      // the profile view, and their shading is modelled in chroma with a highlight term (with
      // them among the 16, the profile's own estimate flipped by 170 deg in a scratch run).
      if (layout_.markers[i].kind == MarkerKind::kSplint) continue;
      BeadPrior prior;
      prior.radius_px = ExpectedRadiusPx(v, p.world_mm);
      if (prior.radius_px <= 0) continue;
      prior.predicted_px = *images[i].image_px[v];
      prior.colour_bgr = layout_.markers[i].colour_bgr;
      prior.region = regions_[v];
      beads.push_back(prior);
    }
    if (static_cast<int>(beads.size()) < options_.light_min_beads) continue;
    constexpr size_t kMaxBeads = 16;
    if (beads.size() > kMaxBeads) {
      std::vector<BeadPrior> spread;
      for (size_t s = 0; s < kMaxBeads; ++s) spread.push_back(beads[s * beads.size() / kMaxBeads]);
      beads = std::move(spread);
    }
    light_[v] = EstimateViewLight(bgr, beads, options_.bead, options_.light_min_beads / 2);
    fresh[v] = light_[v].has_value();
  }
  return fresh;
}

void Tracker::RefineUnlocked(const cv::Mat& bgr,
                             const std::array<std::vector<BeadPrior>, 2>& priors,
                             const std::array<std::vector<BeadDetectorOptions>, 2>& bead_opts,
                             const std::array<bool, 2>& views, TrackedFrame& out) const {
  if (options_.refine_step_px <= 0) return;
  for (size_t v = 0; v < 2; ++v) {
    if (!views[v] || !light_[v]) continue;
    for (size_t i = 0; i < out.beads.size(); ++i) {
      BeadMeasurement& b = out.beads[i][v];
      // Its prior from step 1 or re-acquisition.
      if (!b.found() || b.used_brightness || out.flags[i].ambiguous[v] ||
          !out.flags[i].predicted[v] || tracks_[i].views[v].last_px ||
          priors[v][i].expected_radius_px <= 0)
        continue;
      BeadPrior prior = priors[v][i];
      prior.predicted_px = b.centre_px;
      prior.light_in_view = light_[v];
      prior.shaded_radius_px = prior.expected_radius_px;
      BeadDetectorOptions bo = bead_opts[v][i];
      bo.search_radius_px = options_.min_search_radius_px;
      const BeadMeasurement r = MeasureBead(bgr, prior, bo);
      // The outline identified the bead; the shaded fit only refines it.
      // (Its ring's noise is the outline fit's: the view's noise is estimated from it.)
      if (r.found() && (r.centre_px - b.centre_px).norm() <= options_.refine_step_px) {
        const double noise = b.ring_noise_grey;
        b = r;
        b.ring_noise_grey = noise;
      }
    }
  }
}

TrackedFrame Tracker::Track(int64_t frame, const cv::Mat& bgr) {
  const calib::Intrinsics& k = cameras_[0].intrinsics;
  if (bgr.type() != CV_8UC3 || bgr.cols != k.width_px || bgr.rows != k.height_px) {
    throw InputError(
        "frame " + std::to_string(frame) + ": expected a " + std::to_string(k.width_px) + "x" +
        std::to_string(k.height_px) + " BGR image, got " + std::to_string(bgr.cols) + "x" +
        std::to_string(bgr.rows) + " with " + std::to_string(bgr.channels()) + " channel(s)");
  }
  const size_t n = layout_.markers.size();
  TrackedFrame out;
  out.frame = frame;
  out.beads.resize(n);
  out.flags.resize(n);

  // 1. Predict and measure every marker in both views.
  std::array<std::vector<Eigen::Vector2d>, 2> predicted;
  std::array<std::vector<double>, 2> gates;  // search radius used per marker and view
  std::array<std::vector<BeadPrior>, 2> priors;
  std::array<std::vector<BeadDetectorOptions>, 2> bead_opts;
  for (size_t v = 0; v < 2; ++v) {
    predicted[v].resize(n);
    gates[v].assign(n, 0.0);
    priors[v].resize(n);
    bead_opts[v].resize(n);
  }
  for (size_t i = 0; i < n; ++i) {
    MarkerTrack& t = tracks_[i];
    std::optional<Eigen::Vector3d> world;
    for (int v = 0; v < 2; ++v) {
      ViewTrack& vt = t.views[static_cast<size_t>(v)];
      BeadPrior prior;
      BeadDetectorOptions bead_options = options_.bead;
      bead_options.image_noise_grey = noise_grey_[static_cast<size_t>(v)];
      bead_options.expected_radius_scale = radius_scale_[static_cast<size_t>(v)];
      // The last measured radius, held within 0.8-1.25 of the one expected from the bead's
      // diameter and predicted depth: each measure may be a little small (accepted down to
      // min_radius_ratio of its prior), and taken as the next prior it would ratchet down.
      auto tracked_radius = [&]() {
        if (!world) world = PredictWorld(i);
        const double expected = ExpectedRadiusPx(static_cast<size_t>(v), *world);
        if (expected <= 0) return vt.radius_px;
        return std::clamp(vt.radius_px, 0.8 * expected, 1.25 * expected);
      };
      if (vt.last_px) {
        prior.predicted_px =
            vt.previous_px ? Eigen::Vector2d(2 * *vt.last_px - *vt.previous_px) : *vt.last_px;
        prior.radius_px = tracked_radius();
      } else if (vt.seen_px) {
        // Missed recently (hidden, or a labelling click): search around the last sighting,
        // wider with every missed frame.
        // The last image velocity carries on through the gap (a jaw bead keeps moving).
        // (for a few frames only: over a longer gap the motion has changed and the search
        // drifts away; re-acquisition through the head pose takes over, Reacquire).
        prior.predicted_px =
            *vt.seen_px + static_cast<double>(std::min(vt.frames_missed, 3)) * vt.velocity_px;
        if (vt.radius_px > 0) {
          prior.radius_px = tracked_radius();
        } else {
          if (!world) world = PredictWorld(i);
          prior.radius_px = ExpectedRadiusPx(static_cast<size_t>(v), *world);
          if (prior.radius_px <= 0) continue;
        }
        bead_options.search_radius_px = std::min(options_.reacquire_radius_px,
                                                 options_.bead.search_radius_px + vt.frames_missed);
        if (options_.refine_step_px > 0) prior.refine_light = light_[static_cast<size_t>(v)];
      } else {
        // A skin marker never seen nor placed (not labelled): searched for in re-acquisition,
        // predicted from the markers around it as they are found in this frame (Reacquire).
        if (Unplaced(i)) continue;
        if (!world) world = PredictWorld(i);
        const auto px = cameras_[static_cast<size_t>(v)].Project(*world);
        prior.radius_px = ExpectedRadiusPx(static_cast<size_t>(v), *world);
        if (!px || prior.radius_px <= 0) continue;
        prior.predicted_px = *px;
        bead_options.search_radius_px = options_.reacquire_radius_px;
        out.quality.cold = true;
      }
      if (!regions_[static_cast<size_t>(v)].contains(cv::Point(
              static_cast<int>(prior.predicted_px.x()), static_cast<int>(prior.predicted_px.y()))))
        continue;
      prior.colour_bgr = layout_.markers[i].colour_bgr;
      prior.region = regions_[static_cast<size_t>(v)];
      prior.shaded_fit = options_.shaded_fit[static_cast<size_t>(v)];
      // The shaded fit refines beads of a locked-on track only (their identity is known;
      // after a gap or a loss the outline alone must find the bead again).
      if (vt.last_px) prior.light_in_view = light_[static_cast<size_t>(v)];
      // A locked-on track's shaded fit starts from its last frame's.
      if (vt.last_px) prior.shaded_start = vt.shaded;
      if (!world) world = PredictWorld(i);
      prior.expected_radius_px = ExpectedRadiusPx(static_cast<size_t>(v), *world);
      // The shaded fit holds the radius: from the depth.
      if (prior.light_in_view || prior.refine_light)
        prior.shaded_radius_px = prior.expected_radius_px;
      out.flags[i].predicted[static_cast<size_t>(v)] = true;
      predicted[static_cast<size_t>(v)][i] = prior.predicted_px;
      gates[static_cast<size_t>(v)][i] = bead_options.search_radius_px;
      priors[static_cast<size_t>(v)][i] = prior;
      bead_opts[static_cast<size_t>(v)][i] = bead_options;
    }
  }
  // The splint's arms beside its markers (their background model takes them in).
  for (size_t v = 0; v < 2; ++v)
    for (size_t i = 0; i < n; ++i) {
      if (!out.flags[i].predicted[v] || layout_.markers[i].kind != MarkerKind::kSplint) continue;
      ArmsOf(
          layout_, i,
          [&](size_t j) -> std::optional<Eigen::Vector2d> {
            if (!out.flags[j].predicted[v]) return std::nullopt;
            return predicted[v][j];
          },
          priors[v][i]);
    }
  // Overlapping beads: not measured in that view. Those whose images overlap at rest (seen
  // edge-on, one behind the other), and those of two locked-on tracks predicted closer than
  // their radii's sum. (Not through older predictions: a marker's last sighting or rest
  // position may be millimetres off, and would bar a neighbour that is clear of it.)
  for (size_t v = 0; v < 2; ++v)
    for (size_t i = 0; i < n; ++i) {
      if (!out.flags[i].predicted[v]) continue;
      if (overlap_at_rest_[v][i]) out.flags[i].ambiguous[v] = out.flags[i].overlapping[v] = true;
      if (!tracks_[i].views[v].last_px) continue;
      for (size_t j = i + 1; j < n; ++j) {
        if (!out.flags[j].predicted[v] || !tracks_[j].views[v].last_px) continue;
        const double reach =
            priors[v][i].radius_px + priors[v][j].radius_px + options_.overlap_margin_px;
        if ((predicted[v][i] - predicted[v][j]).squaredNorm() < reach * reach) {
          out.flags[i].ambiguous[v] = out.flags[j].ambiguous[v] = out.flags[i].overlapping[v] =
              out.flags[j].overlapping[v] = true;
        }
      }
    }
  // No search reaches halfway to another marker's prediction: a marker whose bead is hidden
  // must not find its neighbour's instead.
  for (size_t v = 0; v < 2; ++v) {
    for (size_t i = 0; i < n; ++i) {
      if (!out.flags[i].predicted[v] || out.flags[i].ambiguous[v]) continue;
      double& gate = gates[v][i];
      for (size_t j = 0; j < n; ++j) {
        if (j == i || !out.flags[j].predicted[v]) continue;
        gate = std::min(gate,
                        options_.neighbour_fraction * (predicted[v][j] - predicted[v][i]).norm());
      }
      gate = std::max(gate, options_.min_search_radius_px);
      bead_opts[v][i].search_radius_px = gate;
      out.beads[i][v] = MeasureBead(bgr, priors[v][i], bead_opts[v][i]);
      out.flags[i].detection[v] = out.beads[i][v].status;
    }
  }

  // 1b. A view whose noise is not known yet (the first frame): its bead fits' residuals were
  // held to a fraction of the background's chroma, which on the profile view's faint skin is
  // the noise itself, and a clicked reference's fit on its bead can fail it; without two
  // references in both views the frame has no head pose. The references' refused fits are
  // made again with the noise bound, the noise taken as the median ring noise of the beads
  // just fitted in that view (found or not: a refused fit measured its ring as well). (Only
  // the references': the view's other beads are measured as before, and so are the lamps.)
  if (options_.noise_from_first_fits) {
    for (size_t v = 0; v < 2; ++v) {
      if (noise_grey_[v] > 0) continue;
      std::vector<double> noise;
      for (size_t i = 0; i < n; ++i)
        if (out.flags[i].predicted[v] && !out.flags[i].ambiguous[v] &&
            (out.beads[i][v].found() || out.beads[i][v].status == BeadStatus::kBadFit) &&
            out.beads[i][v].ring_noise_grey > 0)
          noise.push_back(out.beads[i][v].ring_noise_grey);
      if (noise.size() < 3) continue;
      const double view_noise = UpperMedian(noise);
      for (size_t i = 0; i < n; ++i) {
        if (layout_.markers[i].kind != MarkerKind::kReference || !out.flags[i].predicted[v] ||
            out.flags[i].ambiguous[v] || out.beads[i][v].status != BeadStatus::kBadFit)
          continue;
        BeadDetectorOptions with_noise = bead_opts[v][i];
        with_noise.image_noise_grey = view_noise;
        out.beads[i][v] = MeasureBead(bgr, priors[v][i], with_noise);
        out.flags[i].detection[v] = out.beads[i][v].status;
      }
    }
  }

  // 2. One bead, one marker, per view: the beads found (measures of one bead by several
  // markers merged) are assigned to the markers by minimum total squared distance to the
  // predictions (MinCostAssignment), each marker within its search gate. A marker left
  // without a bead is flagged ambiguous. Only markers that see another marker's bead within
  // their gate take part (usually none, and then nothing changes).
  for (size_t v = 0; v < 2; ++v) AssignBeads(static_cast<int>(v), predicted[v], gates[v], out);

  // 2b. Re-acquisition with this frame's head pose: a marker not measured in a view is
  // searched for again at its 3D prediction through the head pose fitted to this frame's
  // references (and the jaw pose to its splint markers), not at its stale last sighting.
  Reacquire(bgr, predicted, gates, priors, bead_opts, out);

  // 2c. A bead found by its outline alone (its track not locked on: the labelled frame, or
  // after a gap) is refined by its shading as a locked-on one is, once its view's lamp is
  // known (RefineUnlocked).
  RefineUnlocked(bgr, priors, bead_opts, {true, true}, out);  // (the views whose lamp is known)

  // 3. Triangulation (the epipolar check), head frame, jaw.
  std::vector<MarkerImages> images(n);
  std::vector<char> jumped(n, 0);
  auto geometry = [&]() {
    for (size_t i = 0; i < n; ++i)
      for (size_t v = 0; v < 2; ++v)
        images[i].image_px[v] = out.beads[i][v].found() && !out.flags[i].ambiguous[v]
                                    ? std::optional<Eigen::Vector2d>(out.beads[i][v].centre_px)
                                    : std::nullopt;
    out.geometry =
        ComputeFrameGeometry(cameras_, layout_, images, options_.geometry, &world_from_head_);
    // Identity check in 3D: a marker whose head-frame position jumped farther than any
    // articulator moves since it was last placed has taken another bead; it is dropped and
    // flagged inconsistent (the geometry is then computed without it).
    std::fill(jumped.begin(), jumped.end(), 0);
    if (!out.geometry.head_valid) return;
    // The splint's markers, all triangulated and fitting the splint's shape (the jaw's rigid
    // fit within splint_rigid_mm), have each its own bead: the jaw may move them farther
    // than max_step_mm in a frame.
    int splint_valid = 0, splint_total = 0;
    for (int i : layout_.IndicesOf(MarkerKind::kSplint)) {
      ++splint_total;
      splint_valid += out.geometry.markers[static_cast<size_t>(i)].valid;
    }
    const bool splint_rigid = out.geometry.jaw_valid && splint_valid >= 3 &&
                              splint_valid == splint_total &&
                              out.geometry.jaw_fit_rms_mm <= options_.splint_rigid_mm;
    bool any = false;
    for (size_t i = 0; i < n; ++i) {
      const MarkerPoint& p = out.geometry.markers[i];
      const MarkerTrack& t = tracks_[i];
      if (!p.valid || !t.head_mm || frame <= t.head_frame) continue;
      if (splint_rigid && layout_.markers[i].kind == MarkerKind::kSplint) continue;
      const double frames = static_cast<double>(std::min<int64_t>(frame - t.head_frame, 10));
      if ((p.head_mm - *t.head_mm).norm() > options_.max_step_mm * frames) {
        jumped[i] = 1;
        any = true;
        images[i] = MarkerImages{};
      }
    }
    if (any)
      out.geometry =
          ComputeFrameGeometry(cameras_, layout_, images, options_.geometry, &world_from_head_);
  };
  geometry();

  // 3b. The lamps: once per view, from the first frame with enough triangulated beads; that
  // frame's beads are then refined by them too (2c), and its geometry computed again.
  if (options_.estimate_light) {
    const std::array<bool, 2> fresh = EstimateLamps(bgr, images, out);
    if (fresh[0] || fresh[1]) {
      RefineUnlocked(bgr, priors, bead_opts, fresh, out);
      geometry();
    }
  }

  // 4. Flags, quality and the track update.
  FrameQuality& q = out.quality;
  q.markers = static_cast<int>(n);
  double ss = 0;
  int n_res = 0;
  for (size_t i = 0; i < n; ++i) {
    MarkerFlags& f = out.flags[i];
    const MarkerPoint& p = out.geometry.markers[i];
    if ((images[i].image_px[0] && images[i].image_px[1] && !p.valid) || jumped[i])
      f.inconsistent = true;
    if (f.missing()) ++q.missing;
    if (f.ambiguous[0] || f.ambiguous[1]) ++q.ambiguous;
    if (f.inconsistent) ++q.inconsistent;
    if (p.valid) {
      ss += p.residual_px * p.residual_px;
      ++n_res;
      q.max_triangulation_residual_px =
          std::isnan(q.max_triangulation_residual_px)
              ? p.residual_px
              : std::max(q.max_triangulation_residual_px, p.residual_px);
    }
    MarkerTrack& t = tracks_[i];
    for (size_t v = 0; v < 2; ++v) {
      ViewTrack& vt = t.views[v];
      // A measure in one view only is kept for the image track (the other view may be
      // hidden); an inconsistent pair is not trusted in either view.
      if (images[i].image_px[v] && !f.inconsistent) {
        vt.previous_px = vt.last_px;
        vt.last_px = images[i].image_px[v];
        vt.velocity_px = vt.previous_px ? Eigen::Vector2d(*vt.last_px - *vt.previous_px)
                                        : Eigen::Vector2d::Zero();
        vt.seen_px = vt.last_px;
        vt.frames_missed = 0;
        vt.radius_px = out.beads[i][v].radius_px;
        vt.shaded = out.beads[i][v].shaded;
      } else {
        vt.shaded.reset();
        vt.last_px.reset();
        vt.previous_px.reset();
        ++vt.frames_missed;
      }
    }
    if (p.valid && out.geometry.head_valid) {
      t.head_mm = p.head_mm;
      t.head_frame = frame;
      t.anchors.clear();
      for (size_t j : neighbours_[i])
        if (out.geometry.markers[j].valid)
          t.anchors.emplace_back(j, out.geometry.markers[j].head_mm);
    }
  }
  // Each skin marker's placement (one-view measures too) and its neighbours' then.
  if (out.geometry.head_valid) {
    std::vector<MarkerImages> trusted = images;
    for (size_t i = 0; i < n; ++i)
      if (out.flags[i].inconsistent) trusted[i] = MarkerImages{};
    const std::vector<std::optional<Eigen::Vector3d>> placed = Placements(out.geometry, trusted);
    for (size_t i = 0; i < n; ++i) {
      if (!placed[i]) continue;
      MarkerTrack& t = tracks_[i];
      t.placed_mm = placed[i];
      t.placed_anchors.clear();
      for (size_t j : neighbours_[i])
        if (placed[j]) t.placed_anchors.emplace_back(j, *placed[j]);
      t.placed_jaw_mm.reset();
      if (out.geometry.jaw_valid) {
        const Eigen::Vector3d d = JawDisplacementOfRest(i, out.geometry.head_from_splint);
        t.placed_jaw_mm = d;
        if (d.norm() >= options_.jaw_line_min_mm) {
          t.jaw_fraction = std::clamp(
              (*placed[i] - layout_.markers[i].rest_mm).dot(d) / d.squaredNorm(), 0.0, 1.5);
        }
      }
    }
  }
  if (n_res > 0) q.rms_triangulation_residual_px = std::sqrt(ss / n_res);
  q.head_valid = out.geometry.head_valid;
  q.jaw_valid = out.geometry.jaw_valid;
  q.head_fit_rms_mm = out.geometry.head_fit_rms_mm;
  q.head_references = out.geometry.head_references;
  q.jaw_fit_rms_mm = out.geometry.jaw_fit_rms_mm;
  if (out.geometry.head_valid) world_from_head_ = out.geometry.world_from_head;
  if (out.geometry.jaw_valid) head_from_splint_ = out.geometry.head_from_splint;

  // The view's noise for the next frame's residual bounds: the median of the ring noise
  // around the beads measured in this frame by their chroma (most of them on skin, not on
  // the outline; a shaded fit's measure has none).
  for (size_t v = 0; v < 2; ++v) {
    std::vector<double> noise;
    for (size_t i = 0; i < n; ++i)
      if (images[i].image_px[v] && !out.flags[i].inconsistent &&
          out.beads[i][v].ring_noise_grey > 0)
        noise.push_back(out.beads[i][v].ring_noise_grey);
    if (noise.size() >= 5) noise_grey_[v] = UpperMedian(noise);
  }
  // The view's typical outline radius against the one the depth gives, for the next frame's
  // radius bound: the median over its triangulated beads measured by their outline (at least
  // 8; a searched-for bead's outline before the shading refined it too), used where it is off
  // 1 by more than radius_scale_tolerance.
  for (size_t v = 0; v < 2; ++v) {
    std::vector<double> ratio;
    for (size_t i = 0; i < n; ++i) {
      const BeadMeasurement& b = out.beads[i][v];
      const MarkerPoint& m = out.geometry.markers[i];
      const double outline_radius = b.used_brightness ? b.outline_radius_px : b.radius_px;
      if (!m.valid || !b.found() || outline_radius <= 0 || out.flags[i].inconsistent) continue;
      const double expected = ExpectedRadiusPx(v, m.world_mm);
      if (expected > 0) ratio.push_back(outline_radius / expected);
    }
    if (ratio.size() >= 8) {
      const double median = UpperMedian(ratio);
      radius_scale_[v] = std::abs(median - 1) > options_.radius_scale_tolerance
                             ? std::clamp(median, 0.6, 1.4)
                             : 1.0;
    }
  }

  return out;
}

void Tracker::AssignBeads(int view, const std::vector<Eigen::Vector2d>& predicted,
                          const std::vector<double>& gates, TrackedFrame& out) const {
  const auto v = static_cast<size_t>(view);
  const size_t n = out.beads.size();
  // The distinct beads found: measures closer than the duplicate limit are one bead (the
  // first measure stands for it).
  std::vector<int> bead_of(n, -1);
  std::vector<size_t> beads;  // the marker whose measure represents each bead
  for (size_t i = 0; i < n; ++i) {
    if (!out.beads[i][v].found()) continue;
    for (size_t b = 0; b < beads.size() && bead_of[i] < 0; ++b) {
      const BeadMeasurement& m = out.beads[beads[b]][v];
      const double limit =
          options_.duplicate_fraction * std::max(m.radius_px, out.beads[i][v].radius_px);
      if ((m.centre_px - out.beads[i][v].centre_px).norm() <= limit)
        bead_of[i] = static_cast<int>(b);
    }
    if (bead_of[i] < 0) {
      bead_of[i] = static_cast<int>(beads.size());
      beads.push_back(i);
    }
  }
  // Markers in conflict: a bead of another marker lies within the gate (or the bead is shared).
  std::vector<size_t> rows;
  std::vector<char> in_conflict(n, 0);
  for (size_t i = 0; i < n; ++i) {
    if (!out.flags[i].predicted[v]) continue;
    for (size_t b = 0; b < beads.size(); ++b) {
      if (static_cast<int>(b) == bead_of[i]) {
        if (std::count(bead_of.begin(), bead_of.end(), static_cast<int>(b)) < 2) continue;
      } else if ((out.beads[beads[b]][v].centre_px - predicted[i]).norm() > gates[i]) {
        continue;
      }
      in_conflict[i] = 1;
      break;
    }
    if (in_conflict[i]) rows.push_back(i);
  }
  if (rows.empty()) return;
  std::vector<size_t> cols;
  std::vector<int> col_of_bead(beads.size(), -1);
  for (size_t i : rows) {
    for (size_t b = 0; b < beads.size(); ++b) {
      if (col_of_bead[b] >= 0) continue;
      if ((out.beads[beads[b]][v].centre_px - predicted[i]).norm() > gates[i] &&
          bead_of[i] != static_cast<int>(b))
        continue;
      col_of_bead[b] = static_cast<int>(cols.size());
      cols.push_back(b);
    }
  }
  double max_gate = 0;
  for (size_t i : rows) max_gate = std::max(max_gate, gates[i]);
  const double unassigned = 4 * max_gate * max_gate + 1;
  Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(rows.size()),
                                                   static_cast<Eigen::Index>(cols.size()),
                                                   std::numeric_limits<double>::infinity());
  for (size_t r = 0; r < rows.size(); ++r)
    for (size_t c = 0; c < cols.size(); ++c) {
      const double d = (out.beads[beads[cols[c]]][v].centre_px - predicted[rows[r]]).norm();
      if (d <= gates[rows[r]])
        cost(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = d * d;
    }
  const std::vector<int> assigned = MinCostAssignment(cost, unassigned);
  std::vector<BeadMeasurement> taken(rows.size());
  for (size_t r = 0; r < rows.size(); ++r)
    if (assigned[r] >= 0) taken[r] = out.beads[beads[cols[static_cast<size_t>(assigned[r])]]][v];
  for (size_t r = 0; r < rows.size(); ++r) {
    const size_t i = rows[r];
    if (assigned[r] >= 0) {
      out.beads[i][v] = taken[r];
      out.flags[i].detection[v] = BeadStatus::kFound;
    } else if (out.beads[i][v].found()) {
      out.flags[i].ambiguous[v] = true;  // its bead went to a marker predicted nearer
    }
  }
}

std::optional<std::vector<Eigen::Vector2d>> Tracker::SplintPattern(
    const cv::Mat& bgr, size_t v, const std::vector<Eigen::Vector2d>& pattern) const {
  if (pattern.size() < 2) return std::nullopt;
  // The window: the pattern's box grown by the reach, inside the view region.
  cv::Rect2d box(pattern[0].x(), pattern[0].y(), 0, 0);
  for (const auto& p : pattern) box |= cv::Rect2d(p.x(), p.y(), 1, 1);
  const double reach = options_.splint_search_px;
  const cv::Rect window =
      cv::Rect(static_cast<int>(box.x - reach), static_cast<int>(box.y - reach),
               static_cast<int>(box.width + 2 * reach), static_cast<int>(box.height + 2 * reach)) &
      regions_[v];
  if (window.area() == 0) return std::nullopt;
  // Pixels of the splint markers' colour: direction within 0.2 rad of it, brightness at
  // least 0.2 of it (a view lit from behind shows them dark).
  const cv::Vec3d c =
      layout_.markers[static_cast<size_t>(layout_.IndicesOf(MarkerKind::kSplint)[0])].colour_bgr;
  const double c_norm = std::sqrt(c.dot(c));
  cv::Mat mask(window.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < window.height; ++y) {
    const uchar* row = bgr.ptr<uchar>(window.y + y) + 3 * window.x;
    uchar* mr = mask.ptr<uchar>(y);
    for (int x = 0; x < window.width; ++x, row += 3) {
      const cv::Vec3d q(row[0], row[1], row[2]);
      const double q_norm = std::sqrt(q.dot(q));
      if (q_norm < 0.2 * c_norm) continue;
      mr[x] = q.dot(c) / (q_norm * c_norm) > std::cos(0.2) ? 255 : 0;
    }
  }
  cv::Mat labels, stats, centroids;
  const int nc = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  std::vector<Eigen::Vector2d> blobs;
  for (int l = 1; l < nc; ++l)
    if (stats.at<int>(l, cv::CC_STAT_AREA) >= 3)
      blobs.emplace_back(centroids.at<double>(l, 0) + window.x,
                         centroids.at<double>(l, 1) + window.y);
  // The blobs that, one to one, best match the pattern under a 2D rigid motion (the jaw turns
  // as it opens): every assignment of distinct blobs to the pattern's points (at most 8
  // blobs, 4 points), the rigid fit's RMS residual; the best below 2 px or 0.15 of the
  // pattern's RMS size, and no other assignment within three times its residual (+0.5 px).
  const size_t m = pattern.size();
  if (m > 4 || blobs.size() < m || blobs.size() > 8) return std::nullopt;
  double best = std::numeric_limits<double>::infinity(), second = best;
  std::vector<size_t> pick(m), best_pick;
  std::vector<char> used(blobs.size(), 0);
  auto rigid_rms = [&](const std::vector<size_t>& a) {
    Eigen::Vector2d mp = Eigen::Vector2d::Zero(), mb = Eigen::Vector2d::Zero();
    for (size_t k = 0; k < m; ++k) {
      mp += pattern[k];
      mb += blobs[a[k]];
    }
    mp /= static_cast<double>(m);
    mb /= static_cast<double>(m);
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (size_t k = 0; k < m; ++k) cov += (blobs[a[k]] - mb) * (pattern[k] - mp).transpose();
    const double angle = std::atan2(cov(1, 0) - cov(0, 1), cov(0, 0) + cov(1, 1));
    const Eigen::Matrix2d r = Eigen::Rotation2Dd(angle).toRotationMatrix();
    double ss = 0;
    for (size_t k = 0; k < m; ++k) ss += (r * (pattern[k] - mp) + mb - blobs[a[k]]).squaredNorm();
    return std::sqrt(ss / static_cast<double>(m));
  };
  std::function<void(size_t)> assign = [&](size_t k) {
    if (k == m) {
      const double e = rigid_rms(pick);
      if (e < best) {
        second = best;
        best = e;
        best_pick = pick;
      } else if (e < second) {
        second = e;
      }
      return;
    }
    for (size_t b = 0; b < blobs.size(); ++b) {
      if (used[b]) continue;
      used[b] = 1;
      pick[k] = b;
      assign(k + 1);
      used[b] = 0;
    }
  };
  assign(0);
  // The jaw turns about a horizontal axis: seen from the front the pattern is foreshortened,
  // not only moved, so the rigid fit is only a plausibility bound, relative to its size.
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& p : pattern) centre += p;
  centre /= static_cast<double>(m);
  double spread = 0;
  for (const auto& p : pattern) spread += (p - centre).squaredNorm();
  spread = std::sqrt(spread / static_cast<double>(m));
  if (!(best < std::max(2.0, 0.15 * spread)) || second < 3 * best + 0.5) return std::nullopt;
  std::vector<Eigen::Vector2d> out;
  for (size_t k = 0; k < m; ++k) out.push_back(blobs[best_pick[k]]);
  return out;
}

void Tracker::Reacquire(const cv::Mat& bgr, std::array<std::vector<Eigen::Vector2d>, 2>& predicted,
                        std::array<std::vector<double>, 2>& gates,
                        std::array<std::vector<BeadPrior>, 2>& priors,
                        std::array<std::vector<BeadDetectorOptions>, 2>& bead_opts,
                        TrackedFrame& out) const {
  const size_t n = out.beads.size();
  auto measured = [&](size_t i, size_t v) {
    return out.beads[i][v].found() && !out.flags[i].ambiguous[v];
  };
  bool any_missing = false;
  for (size_t i = 0; i < n && !any_missing; ++i)
    for (size_t v = 0; v < 2; ++v)
      if (!measured(i, v)) any_missing = true;
  if (!any_missing) return;
  std::vector<MarkerImages> images(n);
  for (size_t i = 0; i < n; ++i)
    for (size_t v = 0; v < 2; ++v)
      if (measured(i, v)) images[i].image_px[v] = out.beads[i][v].centre_px;
  FrameGeometry g =
      ComputeFrameGeometry(cameras_, layout_, images, options_.geometry, &world_from_head_);
  // Without this frame's head pose (fewer than two references triangulated, or the pose from
  // two and the third's ray refused), the last one predicts where to search: the head moves
  // little from frame to frame, and the lost references themselves are found again this way.
  if (!g.head_valid) {
    g.world_from_head = world_from_head_;
    g.jaw_valid = false;
  }
  // Without this frame's jaw pose the splint markers are predicted where they were last seen;
  // a fast jaw movement takes them out of reach. They are the only beads of their colour:
  // their pattern is searched for around that prediction, per view (SplintPattern). Before
  // any jaw pose (the splint not labelled), around the rest pose.
  std::array<std::vector<std::optional<Eigen::Vector2d>>, 2> splint_at;  // by marker
  std::array<bool, 2> by_colour{false, false};
  calib::Rigid3 jaw_then;  // the last jaw pose, or the rest pose (origin at the rest incisor)
  jaw_then.translation = layout_.incisor_rest_head_mm;
  if (head_from_splint_) jaw_then = *head_from_splint_;
  if (!g.jaw_valid && !layout_.IndicesOf(MarkerKind::kSplint).empty()) {
    const std::vector<int> splint = layout_.IndicesOf(MarkerKind::kSplint);
    for (size_t v = 0; v < 2; ++v) {
      std::vector<Eigen::Vector2d> pattern;
      for (int i : splint) {
        const auto px = cameras_[v].Project(
            g.world_from_head * (jaw_then * layout_.markers[static_cast<size_t>(i)].rest_mm));
        if (!px) break;
        pattern.push_back(*px);
      }
      if (pattern.size() != splint.size()) continue;
      const auto found = SplintPattern(bgr, v, pattern);
      if (!found) continue;
      by_colour[v] = true;
      splint_at[v].assign(n, std::nullopt);
      for (size_t k = 0; k < splint.size(); ++k)
        splint_at[v][static_cast<size_t>(splint[k])] = (*found)[k];
    }
  }
  // The skin markers measured so far in this frame, placed in its head frame (one-view ones
  // at their predicted depth): the anchors that move a lost neighbour.
  const std::vector<std::optional<Eigen::Vector3d>> placed_now =
      g.head_valid ? Placements(g, images) : std::vector<std::optional<Eigen::Vector3d>>(n);
  // Each marker's 3D prediction through this frame's poses, and its image per view.
  std::vector<std::optional<Eigen::Vector3d>> world_of(n);
  std::array<std::vector<std::optional<Eigen::Vector2d>>, 2> px_of;
  for (size_t v = 0; v < 2; ++v) px_of[v].assign(n, std::nullopt);
  for (size_t i = 0; i < n; ++i) {
    const MarkerSpec& m = layout_.markers[i];
    Eigen::Vector3d head;
    if (m.kind == MarkerKind::kSplint) {
      if (g.jaw_valid) {
        head = g.head_from_splint * m.rest_mm;
      } else if (by_colour[0] || by_colour[1]) {
        head = jaw_then * m.rest_mm;  // the last jaw pose, or rest (placed by colour below)
      } else if (tracks_[i].head_mm) {
        head = *tracks_[i].head_mm;
      } else {
        continue;
      }
    } else if (tracks_[i].head_mm || tracks_[i].placed_mm) {
      // Moved as its neighbours measured in this frame have since it was last placed: from
      // its last triangulated position by its triangulated neighbours, if any of them is
      // triangulated now; else from its last placement (one view at its predicted depth, or
      // triangulated) by its neighbours placed then and now (one-view ones too: skin01..08
      // are seen in the front view only, and a fast jaw movement can fail every triangulated
      // chin bead's 3D check).
      auto shifted = [&](const Eigen::Vector3d& from,
                         const std::vector<std::pair<size_t, Eigen::Vector3d>>& anchors,
                         auto now) -> std::optional<Eigen::Vector3d> {
        Eigen::Vector3d shift = Eigen::Vector3d::Zero();
        int count = 0;
        for (const auto& [j, then] : anchors) {
          const std::optional<Eigen::Vector3d> at = now(j);
          if (!at) continue;
          shift += *at - then;
          ++count;
        }
        if (count == 0) return std::nullopt;
        return Eigen::Vector3d(from + shift / count);
      };
      const MarkerTrack& t = tracks_[i];
      std::optional<Eigen::Vector3d> moved;
      if (g.head_valid && t.head_mm)
        moved = shifted(*t.head_mm, t.anchors, [&](size_t j) -> std::optional<Eigen::Vector3d> {
          if (!g.markers[j].valid) return std::nullopt;
          return g.markers[j].head_mm;
        });
      // (A jaw pose implies a head pose.)
      if (!moved && g.jaw_valid && options_.predict_along_jaw && m.kind == MarkerKind::kSkin &&
          t.placed_mm && t.placed_jaw_mm && t.jaw_fraction &&
          *t.jaw_fraction >= options_.jaw_line_min_fraction) {
        moved = Eigen::Vector3d(
            *t.placed_mm +
            *t.jaw_fraction * (JawDisplacementOfRest(i, g.head_from_splint) - *t.placed_jaw_mm));
      }
      if (!moved && g.head_valid && t.placed_mm)
        moved = shifted(*t.placed_mm, t.placed_anchors, [&](size_t j) { return placed_now[j]; });
      head = moved ? *moved : t.head_mm ? *t.head_mm : *t.placed_mm;
    } else if (Unplaced(i)) {
      continue;  // grown out from the markers found around it, below
    } else {
      head = m.rest_mm;
    }
    world_of[i] = g.world_from_head * head;
    for (size_t v = 0; v < 2; ++v) {
      if (m.kind == MarkerKind::kSplint && by_colour[v]) {
        px_of[v][i] = splint_at[v][i];
      } else {
        px_of[v][i] = cameras_[v].Project(*world_of[i]);
      }
    }
  }
  // Markers not measured yet in this pass that bound a search (besides those predicted
  // before re-acquisition): the unplaced ones still to come, at their provisional prediction.
  std::array<std::vector<char>, 2> bounding;
  for (size_t v = 0; v < 2; ++v) bounding[v].assign(n, 0);
  // Searches marker i in the views it is not measured in, at `world`; whether it was found.
  auto search = [&](size_t i, const Eigen::Vector3d& world) {
    const MarkerSpec& m = layout_.markers[i];
    bool found_any = false;
    for (size_t v = 0; v < 2; ++v) {
      if (measured(i, v) || out.flags[i].overlapping[v]) continue;
      const std::optional<Eigen::Vector2d>& px = px_of[v][i];
      const bool by_pattern = m.kind == MarkerKind::kSplint && by_colour[v];
      const double radius = ExpectedRadiusPx(v, world);
      if (!px || radius <= 0) continue;
      if (!regions_[v].contains(cv::Point(static_cast<int>(px->x()), static_cast<int>(px->y()))))
        continue;
      BeadPrior prior;
      prior.predicted_px = *px;
      prior.radius_px = radius;
      prior.expected_radius_px = radius;
      prior.colour_bgr = m.colour_bgr;
      prior.region = regions_[v];
      prior.shaded_fit = options_.shaded_fit[v];
      BeadDetectorOptions bead_options = options_.bead;
      bead_options.image_noise_grey = noise_grey_[v];
      bead_options.expected_radius_scale = radius_scale_[v];
      bead_options.search_radius_px = options_.reacquire_radius_px;
      if (options_.refine_step_px > 0) {
        prior.refine_light = light_[v];
        prior.shaded_radius_px = radius;
      }
      // A splint marker placed by its colour's pattern: within 3 px of it, and only the other
      // splint markers' predictions bound the search (the skin beads' are stale here).
      if (by_pattern) bead_options.search_radius_px = 3.0;
      if (m.kind == MarkerKind::kSplint) {
        ArmsOf(
            layout_, i,
            [&](size_t j) -> std::optional<Eigen::Vector2d> {
              if (measured(j, v)) return out.beads[j][v].centre_px;
              return px_of[v][j];
            },
            prior);
      }
      for (size_t j = 0; j < n; ++j) {
        if (j == i || !(out.flags[j].predicted[v] || bounding[v][j])) continue;
        if (by_pattern && layout_.markers[j].kind != MarkerKind::kSplint) continue;
        // Another marker not measured either is bounded by its prediction through this
        // frame's poses too (its stale one would keep two lost neighbours from each other).
        const Eigen::Vector2d other = measured(j, v) ? out.beads[j][v].centre_px
                                      : px_of[v][j]  ? *px_of[v][j]
                                                     : predicted[v][j];
        bead_options.search_radius_px = std::min(
            bead_options.search_radius_px, options_.neighbour_fraction * (other - *px).norm());
      }
      if (bead_options.search_radius_px < options_.min_search_radius_px) continue;
      const BeadMeasurement b = MeasureBead(bgr, prior, bead_options);
      out.flags[i].predicted[v] = true;
      if (!b.found()) {
        if (!out.flags[i].ambiguous[v]) {
          out.beads[i][v] = b;
          out.flags[i].detection[v] = b.status;
        }
        continue;
      }
      // Not a bead another marker holds.
      bool free = true;
      for (size_t j = 0; j < n && free; ++j) {
        if (j == i || !measured(j, v)) continue;
        const double limit =
            options_.duplicate_fraction * std::max(b.radius_px, out.beads[j][v].radius_px);
        if ((out.beads[j][v].centre_px - b.centre_px).norm() <= limit) free = false;
      }
      if (!free) continue;
      out.beads[i][v] = b;
      out.flags[i].detection[v] = BeadStatus::kFound;
      out.flags[i].ambiguous[v] = false;
      predicted[v][i] = *px;
      gates[v][i] = bead_options.search_radius_px;
      priors[v][i] = prior;  // for its refinement by the lamps (RefineUnlocked)
      bead_opts[v][i] = bead_options;
      found_any = true;
    }
    return found_any;
  };
  std::vector<size_t> unplaced;
  for (size_t i = 0; i < n; ++i) {
    if (!world_of[i]) {
      if (Unplaced(i)) unplaced.push_back(i);
      continue;
    }
    search(i, *world_of[i]);
  }
  // Without this frame's head pose nothing is placed to grow from: at their rest positions
  // the chin's markers would take their neighbours' beads (a jaw open at the first frame).
  // They wait for a frame with a head pose.
  if (unplaced.empty() || (!g.head_valid && options_.grow_only_with_head)) return;

  // The skin markers never placed (not labelled): grown out from what this frame has placed.
  // The references do not move in the head frame and the skin placed in this frame has moved
  // from its rest position by what it measures; an unplaced marker is predicted at its rest
  // position moved as its nearest such anchors (at rest) have, weighted by the inverse square
  // of their distance, and the marker nearest to an anchor is searched for first, so that the
  // prediction follows the skin out from the references and the labelled beads to the chin
  // (a jaw opened at the first frame moves a chin bead by more than the distance to its
  // neighbour: at its rest position, the search would find the neighbour's bead).
  std::vector<std::optional<Eigen::Vector3d>> anchor_mm(n);  // head frame, placed now
  if (g.head_valid) {
    for (size_t i = 0; i < n; ++i) {
      const MarkerSpec& m = layout_.markers[i];
      if (m.kind == MarkerKind::kReference) anchor_mm[i] = m.rest_mm;
      if (m.kind == MarkerKind::kSkin && placed_now[i]) anchor_mm[i] = placed_now[i];
    }
  }
  // The prediction of marker i in the head frame, and the distance (mm, at rest) to its
  // nearest anchor (infinite without one: at rest).
  auto grown = [&](size_t i, double& nearest) {
    constexpr size_t kAnchors = 4;
    const Eigen::Vector3d& rest = layout_.markers[i].rest_mm;
    std::vector<std::pair<double, size_t>> by_distance;
    for (size_t j = 0; j < n; ++j)
      if (anchor_mm[j]) by_distance.emplace_back((layout_.markers[j].rest_mm - rest).norm(), j);
    nearest = std::numeric_limits<double>::infinity();
    if (by_distance.empty()) return rest;
    const size_t k = std::min(kAnchors, by_distance.size());
    std::partial_sort(by_distance.begin(), by_distance.begin() + static_cast<long>(k),
                      by_distance.end());
    nearest = by_distance[0].first;
    Eigen::Vector3d shift = Eigen::Vector3d::Zero();
    double weights = 0;
    for (size_t a = 0; a < k; ++a) {
      const auto [d, j] = by_distance[a];
      const double w = 1.0 / std::max(d * d, 1e-6);
      shift += w * (*anchor_mm[j] - layout_.markers[j].rest_mm);
      weights += w;
    }
    return Eigen::Vector3d(rest + shift / weights);
  };
  while (!unplaced.empty()) {
    // Every unplaced marker's provisional prediction (they bound each other's searches), and
    // the one nearest to an anchor.
    size_t best = 0;
    double best_nearest = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < unplaced.size(); ++k) {
      const size_t i = unplaced[k];
      double nearest = 0;
      world_of[i] = g.world_from_head * grown(i, nearest);
      for (size_t v = 0; v < 2; ++v) {
        px_of[v][i] = cameras_[v].Project(*world_of[i]);
        bounding[v][i] = px_of[v][i].has_value();
      }
      if (k == 0 || nearest < best_nearest) {
        best = k;
        best_nearest = nearest;
      }
    }
    const size_t i = unplaced[best];
    unplaced.erase(unplaced.begin() + static_cast<long>(best));
    for (size_t v = 0; v < 2; ++v) bounding[v][i] = 0;
    if (!search(i, *world_of[i]) || !g.head_valid) continue;
    // Placed: triangulated if found in both views, else on its view's ray at the depth of
    // its prediction.
    const calib::Rigid3 head_from_world = g.world_from_head.Inverse();
    if (measured(i, 0) && measured(i, 1)) {
      const calib::Triangulation t =
          calib::TriangulatePoint(cameras_, out.beads[i][0].centre_px, out.beads[i][1].centre_px,
                                  options_.geometry.view_sigma_px);
      if (t.valid) anchor_mm[i] = head_from_world * t.point_mm;
    } else {
      const size_t v = measured(i, 0) ? 0 : 1;
      const std::optional<Eigen::Vector3d> w =
          AtDepthOnRay(cameras_[v], out.beads[i][v].centre_px, *world_of[i]);
      if (w) anchor_mm[i] = head_from_world * *w;
    }
  }
}

}  // namespace artiface::tracking
