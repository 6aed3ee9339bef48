#include "tracking/tracker.h"

#include <cmath>

#include "util/error.h"

namespace artiface::tracking {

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
      world_from_head_(initial_world_from_head) {}

void Tracker::SetInitialImages(const std::vector<MarkerImages>& images) {
  if (images.size() != layout_.markers.size()) {
    throw InputError("initial labelling: " + std::to_string(images.size()) + " markers given, the layout has " +
                     std::to_string(layout_.markers.size()));
  }
  for (size_t i = 0; i < images.size(); ++i)
    for (size_t v = 0; v < 2; ++v) {
      ViewTrack& vt = tracks_[i].views[v];
      vt = ViewTrack{};
      if (!images[i].image_px[v]) continue;
      vt.seen_px = images[i].image_px[v];
      vt.frames_missed = 1;
    }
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
  } else {
    head = m.rest_mm;
  }
  return world_from_head_ * head;
}

TrackedFrame Tracker::Track(int64_t frame, const cv::Mat& bgr) {
  const calib::Intrinsics& k = cameras_[0].intrinsics;
  if (bgr.type() != CV_8UC3 || bgr.cols != k.width_px || bgr.rows != k.height_px) {
    throw InputError("frame " + std::to_string(frame) + ": expected a " +
                     std::to_string(k.width_px) + "x" + std::to_string(k.height_px) +
                     " BGR image, got " + std::to_string(bgr.cols) + "x" +
                     std::to_string(bgr.rows) + " with " + std::to_string(bgr.channels()) +
                     " channel(s)");
  }
  const size_t n = layout_.markers.size();
  TrackedFrame out;
  out.frame = frame;
  out.beads.resize(n);
  out.flags.resize(n);

  // 1. Predict and measure every marker in both views.
  std::array<std::vector<Eigen::Vector2d>, 2> predicted;
  predicted[0].resize(n);
  predicted[1].resize(n);
  for (size_t i = 0; i < n; ++i) {
    MarkerTrack& t = tracks_[i];
    std::optional<Eigen::Vector3d> world;
    for (int v = 0; v < 2; ++v) {
      ViewTrack& vt = t.views[static_cast<size_t>(v)];
      BeadPrior prior;
      BeadDetectorOptions bead_options = options_.bead;
      if (vt.last_px) {
        prior.predicted_px = vt.previous_px ? Eigen::Vector2d(2 * *vt.last_px - *vt.previous_px)
                                            : *vt.last_px;
        prior.radius_px = vt.radius_px;
      } else if (vt.seen_px) {
        // Missed recently (hidden, or a labelling click): search around the last sighting,
        // wider with every missed frame.
        prior.predicted_px = *vt.seen_px;
        if (vt.radius_px > 0) {
          prior.radius_px = vt.radius_px;
        } else {
          if (!world) world = PredictWorld(i);
          const Eigen::Vector3d cam =
              cameras_[static_cast<size_t>(v)].cam_from_world * world->homogeneous();
          if (cam.z() <= 0) continue;
          prior.radius_px = cameras_[static_cast<size_t>(v)].intrinsics.fx_px * 0.5 *
                            layout_.bead_diameter_mm / cam.z();
        }
        bead_options.search_radius_px =
            std::min(options_.reacquire_radius_px, options_.bead.search_radius_px + vt.frames_missed);
      } else {
        if (!world) world = PredictWorld(i);
        const auto px = cameras_[static_cast<size_t>(v)].Project(*world);
        const Eigen::Vector3d cam =
            cameras_[static_cast<size_t>(v)].cam_from_world * world->homogeneous();
        if (!px || cam.z() <= 0) continue;
        prior.predicted_px = *px;
        prior.radius_px = cameras_[static_cast<size_t>(v)].intrinsics.fx_px * 0.5 *
                          layout_.bead_diameter_mm / cam.z();
        bead_options.search_radius_px = options_.reacquire_radius_px;
        out.quality.cold = true;
      }
      if (!regions_[static_cast<size_t>(v)].contains(
              cv::Point(static_cast<int>(prior.predicted_px.x()),
                        static_cast<int>(prior.predicted_px.y()))))
        continue;
      prior.colour_bgr = layout_.markers[i].colour_bgr;
      prior.region = regions_[static_cast<size_t>(v)];
      prior.shaded_fit = options_.shaded_fit[static_cast<size_t>(v)];
      out.flags[i].predicted[static_cast<size_t>(v)] = true;
      predicted[static_cast<size_t>(v)][i] = prior.predicted_px;
      out.beads[i][static_cast<size_t>(v)] = MeasureBead(bgr, prior, bead_options);
      out.flags[i].detection[static_cast<size_t>(v)] = out.beads[i][static_cast<size_t>(v)].status;
    }
  }

  // 2. One bead, one marker: of two markers measuring the same bead, the one nearer its
  // prediction keeps it.
  for (size_t v = 0; v < 2; ++v) {
    for (size_t i = 0; i < n; ++i) {
      if (!out.beads[i][v].found()) continue;
      for (size_t j = i + 1; j < n; ++j) {
        if (!out.beads[j][v].found()) continue;
        const double limit = options_.duplicate_fraction *
                             std::max(out.beads[i][v].radius_px, out.beads[j][v].radius_px);
        if ((out.beads[i][v].centre_px - out.beads[j][v].centre_px).norm() > limit) continue;
        const double di = (out.beads[i][v].centre_px - predicted[v][i]).norm();
        const double dj = (out.beads[j][v].centre_px - predicted[v][j]).norm();
        out.flags[di <= dj ? j : i].ambiguous[v] = true;
      }
    }
  }

  // 3. Triangulation (the epipolar check), head frame, jaw.
  std::vector<MarkerImages> images(n);
  for (size_t i = 0; i < n; ++i)
    for (size_t v = 0; v < 2; ++v)
      if (out.beads[i][v].found() && !out.flags[i].ambiguous[v])
        images[i].image_px[v] = out.beads[i][v].centre_px;
  out.geometry = ComputeFrameGeometry(cameras_, layout_, images, options_.geometry);

  // 4. Flags, quality and the track update.
  FrameQuality& q = out.quality;
  q.markers = static_cast<int>(n);
  double ss = 0;
  int n_res = 0;
  for (size_t i = 0; i < n; ++i) {
    MarkerFlags& f = out.flags[i];
    const MarkerPoint& p = out.geometry.markers[i];
    if (images[i].image_px[0] && images[i].image_px[1] && !p.valid) f.inconsistent = true;
    if (f.missing()) ++q.missing;
    if (f.ambiguous[0] || f.ambiguous[1]) ++q.ambiguous;
    if (f.inconsistent) ++q.inconsistent;
    if (p.valid) {
      ss += p.residual_px * p.residual_px;
      ++n_res;
      q.max_triangulation_residual_px = std::isnan(q.max_triangulation_residual_px)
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
        vt.seen_px = vt.last_px;
        vt.frames_missed = 0;
        vt.radius_px = out.beads[i][v].radius_px;
      } else {
        vt.last_px.reset();
        vt.previous_px.reset();
        ++vt.frames_missed;
      }
    }
    if (p.valid && out.geometry.head_valid) t.head_mm = p.head_mm;
  }
  if (n_res > 0) q.rms_triangulation_residual_px = std::sqrt(ss / n_res);
  q.head_valid = out.geometry.head_valid;
  q.jaw_valid = out.geometry.jaw_valid;
  q.head_fit_rms_mm = out.geometry.head_fit_rms_mm;
  q.jaw_fit_rms_mm = out.geometry.jaw_fit_rms_mm;
  if (out.geometry.head_valid) world_from_head_ = out.geometry.world_from_head;
  if (out.geometry.jaw_valid) head_from_splint_ = out.geometry.head_from_splint;
  return out;
}

}  // namespace artiface::tracking
