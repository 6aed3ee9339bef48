// The predicted image of a plain dot, for the dots' second detection pass.
//
// The intensity-weighted centroid of a dot's image is not the image of the dot's centre, for
// two reasons: the pixels integrate the image over their area, so the pixels on the dot's edge
// pull the centroid towards the pixel grid (about 0.003 px for a disc of 4 px radius), and a
// circle seen obliquely projects to an ellipse whose centre is not the projection of the
// circle's centre (a few thousandths of a pixel in a face-sized volume). Both are
// deterministic functions of the calibrated camera and the object's pose. With a first
// calibration, DotCentroidBias predicts the dot's image (the exact pixel-area coverage of the
// projected circle, distortion and mirror included), measures it with the same centroid as the
// detector (DotCentroid) and returns how far that lands from the projected centre; the second
// pass subtracts it from every observed centroid and calibrates again.
#pragma once

#include <map>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "calib/calib_object.h"
#include "calib/view_camera.h"

namespace artiface::calib {

/// The fraction of each pixel of a window covered by a convex polygon (pixel (x, y) spans
/// [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5]), by exact clipping. `coverage` is row-major,
/// width x height, the window's top-left pixel at (x0, y0).
void PolygonCoverage(const std::vector<Eigen::Vector2d>& polygon, int x0, int y0, int width,
                     int height, std::vector<double>* coverage);

/// centroid of the predicted image of the dot - projection of its centre, px; nothing if the
/// dot is behind the camera, seen edge-on, or its predicted image is not a clean blob.
/// `normal_world`: the dot's surface normal (either sign).
std::optional<Eigen::Vector2d> DotCentroidBias(const ViewCamera& camera,
                                               const Eigen::Vector3d& centre_world,
                                               const Eigen::Vector3d& normal_world,
                                               double radius_mm);

/// The surface normal at each dot of the object (object frame, unit): the object file's
/// 'normal' line where given, otherwise, of the planes through the dot and two of its 8
/// nearest neighbours, the one that holds the most of the object's points (at least 3 others,
/// each within 1 % of its distance from the dot). Dots with neither are missing from the map
/// (their image is then predicted as a disc facing the camera).
std::map<int, Eigen::Vector3d> DotNormals(const CalibObject& object);

}  // namespace artiface::calib
