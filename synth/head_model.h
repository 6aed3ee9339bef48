// The synthetic speaker's head: a smooth implicit surface (signed distance, head frame, mm)
// made of a cranium-face ellipsoid, a jaw-chin ellipsoid, a nose and a neck, blended with a
// smooth union. It carries the skin texture and is the surface the beads sit on. The lips are
// not part of it (they are a separate articulated surface, see articulation.h).
#pragma once

#include <optional>

#include <Eigen/Core>

namespace artiface::synth {

/// Approximate signed distance (mm) from a head-frame point to the skin; negative inside.
/// The approximation is a lower bound of the true distance within a factor of about 0.7, so
/// sphere tracing with a step factor of 0.7 is safe.
double HeadSdf(const Eigen::Vector3d& p_head);

/// Outward unit normal of the skin near `p_head` (central differences of HeadSdf).
Eigen::Vector3d HeadNormal(const Eigen::Vector3d& p_head);

/// First intersection of the ray origin + t * dir (|dir| = 1) with the skin, t in
/// (0, max_t_mm], to 0.01 mm. Head frame.
std::optional<double> RayCastHead(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                  double max_t_mm);

/// The skin point seen from straight ahead at front coordinates (y, z): the first hit of the
/// ray coming from x = +200 mm along -x. Nothing if the ray misses the head.
std::optional<Eigen::Vector3d> SkinPointAtFront(double y_mm, double z_mm);

/// Skin texture albedo in [0.6, 1.15] at a head-frame point: pores, freckles and slow blotches
/// (deterministic value noise; the same point always has the same albedo).
double SkinAlbedo(const Eigen::Vector3d& p_head);

}  // namespace artiface::synth
