#include "gui/frame_overlay.h"

#include <cmath>
#include <exception>
#include <limits>

#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QTemporaryDir>

#include "calib/calib_io.h"
#include "calib/rig_io.h"
#include "calib/triangulate.h"
#include "pipeline/assemble.h"
#include "util/atomic_file.h"

namespace artiface::gui {

SessionGeometry LoadSessionGeometry(session::SessionStore& store) {
  SessionGeometry g;
  try {
    g.point_names = pipeline::GetResultLayout(store).points;
  } catch (const std::exception&) {
    // Nothing tracked yet: no points to draw.
  }
  std::optional<calib::RigFile> rig;
  if (const auto text = store.StationFile("rig")) {
    try {
      rig = calib::ParseRig(*text, "session rig");
      g.regions = {rig->rig.front, rig->rig.profile};
    } catch (const std::exception& e) {
      g.problem = e.what();
    }
  }
  if (const auto calib_json = store.CurrentCalibration()) {
    // LoadCalibration reads files only: hand it the stored text through a private folder.
    try {
      QTemporaryDir tmp;
      const std::filesystem::path p =
          std::filesystem::path(tmp.path().toStdString()) / "calib.json";
      WriteFileAtomically(p, *calib_json);
      const calib::CalibrationFile cf = calib::LoadCalibration(p);
      g.cameras = cf.cameras;
      g.sigma_px = cf.sigma_px > 0 ? cf.sigma_px : g.sigma_px;
      g.cameras_from = "calibration";
      return g;
    } catch (const std::exception& e) {
      g.problem = std::string("session calibration: ") + e.what();
    }
  }
  if (rig && rig->has_nominal_geometry) {
    g.cameras = calib::ViewCamerasOf(rig->rig);
    g.cameras_from = "rig nominal geometry";
  } else if (g.problem.empty()) {
    g.problem = "the session has no calibration (and its rig no nominal geometry)";
  }
  return g;
}

std::optional<calib::Rigid3> PoseFromQuality(const std::string& quality_json) {
  const QJsonDocument doc = QJsonDocument::fromJson(QByteArray::fromStdString(quality_json));
  if (!doc.isObject()) return std::nullopt;
  const QJsonObject pose = doc.object().value("world_from_head").toObject();
  const QJsonArray r = pose.value("rotation").toArray(), t = pose.value("translation_mm").toArray();
  if (r.size() != 9 || t.size() != 3) return std::nullopt;
  calib::Rigid3 out;
  for (int i = 0; i < 9; ++i) out.rotation(i / 3, i % 3) = r[i].toDouble();
  for (int i = 0; i < 3; ++i) out.translation(i) = t[i].toDouble();
  return out;
}

std::string QualityWithPose(const calib::Rigid3& world_from_head) {
  QJsonArray r, t;
  for (int i = 0; i < 9; ++i) r.append(world_from_head.rotation(i / 3, i % 3));
  for (int i = 0; i < 3; ++i) t.append(world_from_head.translation(i));
  QJsonObject pose{{"rotation", r}, {"translation_mm", t}};
  return QJsonDocument(QJsonObject{{"world_from_head", pose}})
      .toJson(QJsonDocument::Compact)
      .toStdString();
}

std::vector<OverlayPoint> ProjectResult(const SessionGeometry& geometry,
                                        const session::FrameResult& result,
                                        const calib::Rigid3& world_from_head) {
  std::vector<OverlayPoint> out;
  const size_t n = result.points.size() / 3;
  out.reserve(n);
  for (size_t k = 0; k < n; ++k) {
    OverlayPoint p;
    p.name =
        k < geometry.point_names.size() ? geometry.point_names[k] : "p" + std::to_string(k + 1);
    p.lip = p.name.rfind("lip", 0) == 0;
    p.head_mm =
        Eigen::Vector3d(result.points[3 * k], result.points[3 * k + 1], result.points[3 * k + 2]);
    if (geometry.cameras && p.head_mm.allFinite()) {
      const Eigen::Vector3d world = world_from_head * p.head_mm;
      for (int v = 0; v < 2; ++v) {
        const auto px = (*geometry.cameras)[static_cast<size_t>(v)].Project(world);
        if (!px) continue;
        if (geometry.regions.size() == 2 && !geometry.regions[static_cast<size_t>(v)].Contains(*px))
          continue;
        p.px[static_cast<size_t>(v)] = px;
      }
    }
    out.push_back(std::move(p));
  }
  return out;
}

std::optional<Eigen::Vector3d> MovedPoint(const SessionGeometry& geometry,
                                          const calib::Rigid3& world_from_head,
                                          const OverlayPoint& point, calib::View view,
                                          const Eigen::Vector2d& px) {
  if (!geometry.cameras) return std::nullopt;
  const auto& cams = *geometry.cameras;
  const size_t v = static_cast<size_t>(view), other = 1 - v;
  Eigen::Vector3d world;
  if (point.px[other]) {
    const Eigen::Vector2d front = v == 0 ? px : *point.px[other];
    const Eigen::Vector2d profile = v == 0 ? *point.px[other] : px;
    const calib::Triangulation t = calib::TriangulatePoint(cams, front, profile, geometry.sigma_px);
    if (!t.valid) return std::nullopt;
    world = t.point_mm;
  } else {
    // Seen in one view only: keep the point's depth in that view's camera.
    const calib::ViewCamera& cam = cams[v];
    const Eigen::Matrix3d a = cam.cam_from_world.leftCols<3>();
    const Eigen::Vector3d b = cam.cam_from_world.col(3);
    double depth = 500;
    if (point.head_mm.allFinite()) depth = (a * (world_from_head * point.head_mm) + b).z();
    if (!(depth > 0)) return std::nullopt;
    const Eigen::Vector2d n = calib::NormalisedFromPixel(cam, px);
    const Eigen::Vector3d cam_pt(n.x() * depth, n.y() * depth, depth);
    world = a.inverse() * (cam_pt - b);
  }
  return world_from_head.Inverse() * world;
}

}  // namespace artiface::gui
