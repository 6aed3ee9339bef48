// The 11-parameter direct linear transform (DLT) of one view: the 3x4 projection matrix
// from 3D-2D correspondences by Hartley-normalised linear least squares, and its
// decomposition into intrinsics (with skew) and a rotation or reflection.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "calib/view_camera.h"

namespace artiface::calib {

/// A DLT estimate: P ~ K [A | t] with pixels = P x (homogeneous), and its fit. P is scaled
/// so that its third row's first three entries have unit norm and the points have positive
/// depth (third coordinate of P x).
struct DltEstimate {
  Eigen::Matrix<double, 3, 4> projection;
  /// RMS of the 2D reprojection distance of the linear solution, px.
  double rms_px = 0;
  /// The smallest over the second smallest singular value of the normalised system: near
  /// 1 for a degenerate configuration, small when the solution is well determined.
  double degeneracy = 0;
};

/// Solves the DLT from at least 6 non-coplanar correspondences.
/// @param points_mm  object points; @param pixels their images (same order).
/// @param what  names the data in error messages, e.g. "front view, frame 12".
/// @throws InputError if there are fewer than 6 points, if they are coplanar (the DLT then
///   needs a non-planar object or known intrinsics), or if the configuration is degenerate
///   (all points on a line or a twisted cubic through the camera centre, or repeated).
DltEstimate SolveDlt(const std::vector<Eigen::Vector3d>& points_mm,
                     const std::vector<Eigen::Vector2d>& pixels, const std::string& what);

/// Decomposes P into a ViewCamera without distortion: K upper triangular with positive
/// diagonal (skew kept), cam_from_world = [A | t] with A orthogonal. The sign of P is
/// chosen so that `points_in_front` (the calibration points) have positive depth; A then
/// has determinant +1 for a direct view and -1 for a mirrored one.
ViewCamera DecomposeProjection(const Eigen::Matrix<double, 3, 4>& projection,
                               const std::vector<Eigen::Vector3d>& points_in_front, int width_px,
                               int height_px);

}  // namespace artiface::calib
