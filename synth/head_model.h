// The synthetic speaker's head: a smooth implicit surface (signed distance, head frame, mm)
// made of a cranium-face ellipsoid, a jaw-chin ellipsoid, a nose and a neck, blended with a
// smooth union. It carries the skin texture and is the surface the beads sit on. The lips are
// not part of it (they are a separate articulated surface, see articulation.h).
#pragma once

#include <optional>

#include <Eigen/Core>

namespace artiface::synth {

/// The jaw's rigid motion from its rest (occlusion) position, head frame:
/// x_now = rotation * x_rest + translation. The jaw-chin part of the skin moves with it.
struct JawMotion {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

/// Approximate signed distance (mm) from a head-frame point to the skin; negative inside.
/// The approximation is a lower bound of the true distance within a factor of about 0.7, so
/// sphere tracing with a step factor of 0.7 is safe. With `jaw`, the jaw-chin part is moved.
double HeadSdf(const Eigen::Vector3d& p_head, const JawMotion* jaw = nullptr);

/// Outward unit normal of the skin near `p_head` (central differences of HeadSdf).
Eigen::Vector3d HeadNormal(const Eigen::Vector3d& p_head, const JawMotion* jaw = nullptr);

/// First intersection of the ray origin + t * dir (|dir| = 1) with the skin, t in
/// (0, max_t_mm], to 0.01 mm. Head frame.
std::optional<double> RayCastHead(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                  double max_t_mm, const JawMotion* jaw = nullptr);

/// The skin point seen from straight ahead at front coordinates (y, z): the first hit of the
/// ray coming from x = +200 mm along -x. Nothing if the ray misses the head.
std::optional<Eigen::Vector3d> SkinPointAtFront(double y_mm, double z_mm);

/// Skin texture albedo in [0.6, 1.15] at a head-frame point: pores, freckles and slow blotches
/// (deterministic value noise; the same point always has the same albedo).
/// With `jaw`, points of the jaw-chin part take the texture of their rest position (the
/// texture moves with the jaw).
double SkinAlbedo(const Eigen::Vector3d& p_head, const JawMotion* jaw = nullptr);

}  // namespace artiface::synth
