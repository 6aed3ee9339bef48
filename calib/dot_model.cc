#include "calib/dot_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "calib/detect.h"

namespace artiface::calib {
namespace {

using Polygon = std::vector<Eigen::Vector2d>;

/// Clips a polygon to {p : sign * p(axis) <= sign * bound} (Sutherland-Hodgman, one edge).
Polygon Clip(const Polygon& in, int axis, double bound, double sign) {
  Polygon out;
  if (in.empty()) return out;
  out.reserve(in.size() + 2);
  auto inside = [&](const Eigen::Vector2d& p) { return sign * (p(axis) - bound) <= 0; };
  for (size_t i = 0; i < in.size(); ++i) {
    const Eigen::Vector2d& a = in[i];
    const Eigen::Vector2d& b = in[(i + 1) % in.size()];
    const bool ia = inside(a), ib = inside(b);
    if (ia) out.push_back(a);
    if (ia != ib) {
      const double t = (bound - a(axis)) / (b(axis) - a(axis));
      out.push_back(a + t * (b - a));
    }
  }
  return out;
}

double Area(const Polygon& p) {
  double s = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    const Eigen::Vector2d& a = p[i];
    const Eigen::Vector2d& b = p[(i + 1) % p.size()];
    s += a.x() * b.y() - a.y() * b.x();
  }
  return 0.5 * std::abs(s);
}

}  // namespace

void PolygonCoverage(const Polygon& polygon, int x0, int y0, int width, int height,
                     std::vector<double>* coverage) {
  coverage->assign(static_cast<size_t>(width) * height, 0.0);
  for (int y = 0; y < height; ++y) {
    const double lo = y0 + y - 0.5, hi = y0 + y + 0.5;
    const Polygon strip = Clip(Clip(polygon, 1, lo, -1), 1, hi, +1);
    if (strip.size() < 3) continue;
    double xmin = 1e300, xmax = -1e300;
    for (const auto& p : strip) {
      xmin = std::min(xmin, p.x());
      xmax = std::max(xmax, p.x());
    }
    const int first = std::max(0, static_cast<int>(std::floor(xmin + 0.5)) - x0);
    const int last = std::min(width - 1, static_cast<int>(std::ceil(xmax - 0.5)) - x0);
    for (int x = first; x <= last; ++x) {
      const double l = x0 + x - 0.5, r = x0 + x + 0.5;
      double a;
      if (xmin >= l && xmax <= r) {
        a = Area(strip);
      } else {
        a = Area(Clip(Clip(strip, 0, l, -1), 0, r, +1));
      }
      (*coverage)[static_cast<size_t>(y) * width + x] = a;
    }
  }
}

std::optional<Eigen::Vector2d> DotCentroidBias(const ViewCamera& camera,
                                               const Eigen::Vector3d& centre_world,
                                               const Eigen::Vector3d& normal_world,
                                               double radius_mm) {
  const auto c = camera.Project(centre_world);
  if (!c) return std::nullopt;
  Eigen::Vector3d n = normal_world;
  if (n.squaredNorm() == 0) n = camera.Centre() - centre_world;
  n.normalize();
  const Eigen::Vector3d to_camera = (camera.Centre() - centre_world).normalized();
  if (std::abs(n.dot(to_camera)) < 0.1) return std::nullopt;  // nearly edge-on
  const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  // The projected circle as a polygon of many vertices: its area differs from the ellipse's by
  // (1 - sin(2 pi / N) / (2 pi / N)), 1e-4 at N = 256, and uniformly around it (no bias).
  constexpr int kVertices = 256;
  Polygon poly;
  poly.reserve(kVertices);
  double reach = 0;
  for (int k = 0; k < kVertices; ++k) {
    const double t = 2 * std::numbers::pi * k / kVertices;
    const auto p = camera.Project(centre_world + radius_mm * (std::cos(t) * u + std::sin(t) * v));
    if (!p) return std::nullopt;
    poly.push_back(*p);
    reach = std::max(reach, (*p - *c).norm());
  }
  // The predicted image: a dark dot on a light surface, as the detector sees it (its centroid
  // is linear in the contrast, so the levels only need to be plausible).
  constexpr double kLight = 215, kDark = 25;
  const int half = static_cast<int>(std::ceil(reach)) + 6;
  const int cx = static_cast<int>(std::lround(c->x())), cy = static_cast<int>(std::lround(c->y()));
  const int x0 = cx - half, y0 = cy - half, size = 2 * half + 1;
  std::vector<double> cover;
  PolygonCoverage(poly, x0, y0, size, size, &cover);
  cv::Mat patch(size, size, CV_64F);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      patch.at<double>(y, x) = kLight - (kLight - kDark) * cover[static_cast<size_t>(y) * size + x];
    }
  }
  ViewRegion region;
  region.x = 0;
  region.y = 0;
  region.width = size;
  region.height = size;
  double area_px = 0;
  for (double a : cover) area_px += a;
  const auto centroid = DotCentroid(patch, *c - Eigen::Vector2d(x0, y0), half - 1,
                                    std::sqrt(area_px / std::numbers::pi), region);
  if (!centroid) return std::nullopt;
  return *centroid + Eigen::Vector2d(x0, y0) - *c;
}

std::map<int, Eigen::Vector3d> DotNormals(const CalibObject& object) {
  std::map<int, Eigen::Vector3d> out;
  for (const auto& [id, x] : object.points_mm) {
    auto given = object.normals.find(id);
    if (given != object.normals.end()) {
      out[id] = given->second.normalized();
      continue;
    }
    // The 8 nearest other points.
    std::vector<std::pair<double, Eigen::Vector3d>> near;
    for (const auto& [other, y] : object.points_mm) {
      if (other != id) near.emplace_back((y - x).norm(), y - x);
    }
    const size_t k = std::min<size_t>(8, near.size());
    std::partial_sort(near.begin(), near.begin() + k, near.end(),
                      [](const auto& a, const auto& b) { return a.first < b.first; });
    near.resize(k);
    // Of the planes through the dot and two of its neighbours, the one that holds the most of
    // the object's points (a face of the object, not a plane cutting across two faces).
    int best_support = 0;
    Eigen::Vector3d best_normal = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < k; ++i) {
      for (size_t j = i + 1; j < k; ++j) {
        const Eigen::Vector3d cand = near[i].second.cross(near[j].second);
        if (cand.norm() < 0.2 * near[i].first * near[j].first) continue;  // nearly collinear
        const Eigen::Vector3d nn = cand.normalized();
        int support = 0;
        for (const auto& [other, y] : object.points_mm) {
          if (other != id && std::abs(nn.dot(y - x)) <= 0.01 * (y - x).norm()) ++support;
        }
        if (support > best_support) {
          best_support = support;
          best_normal = nn;
        }
      }
    }
    if (best_support >= 3) out[id] = best_normal;
  }
  return out;
}

}  // namespace artiface::calib
