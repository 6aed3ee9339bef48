#include "calib/rig_io.h"

#include <cmath>

#include "calib/json_fields.h"
#include "util/atomic_file.h"

namespace artiface::calib {
namespace {

using internal::Fields;
using nlohmann::json;

ViewRegion ReadRegion(const Fields& f, const json& views, const std::string& key,
                      const Intrinsics& cam) {
  const std::string path = "views." + key;
  const json& r = f.Object(views, key, path);
  ViewRegion region;
  region.x = f.Integer(r, "x", path + ".x");
  region.y = f.Integer(r, "y", path + ".y");
  region.width = f.Integer(r, "width", path + ".width");
  region.height = f.Integer(r, "height", path + ".height");
  if (region.width <= 0 || region.height <= 0) f.Fail(path, "width and height must be positive");
  if (region.x < 0 || region.y < 0 || region.x + region.width > cam.width_px ||
      region.y + region.height > cam.height_px) {
    f.Fail(path, "region lies outside the " + std::to_string(cam.width_px) + "x" +
                     std::to_string(cam.height_px) + " sensor image");
  }
  return region;
}

json RegionToJson(const ViewRegion& r) {
  return json{{"x", r.x}, {"y", r.y}, {"width", r.width}, {"height", r.height}};
}

}  // namespace

RigFile ParseRig(const std::string& text, const std::filesystem::path& source) {
  const json j = internal::ParseJson(text, source);
  const Fields f(source);
  if (!j.is_object()) f.Fail("(top level)", "expected an object");
  if (f.String(j, "format", "format") != "artiface-rig") {
    f.Fail("format", "expected \"artiface-rig\"");
  }
  if (f.Integer(j, "version", "version") != 1) f.Fail("version", "only version 1 is known");
  RigFile out;
  if (j.contains("name")) out.name = f.String(j, "name", "name");

  const json& c = f.Object(j, "camera", "camera");
  Intrinsics& k = out.rig.camera;
  k.width_px = f.Integer(c, "width_px", "camera.width_px");
  k.height_px = f.Integer(c, "height_px", "camera.height_px");
  if (k.width_px <= 0 || k.height_px <= 0) f.Fail("camera", "sensor size must be positive");
  k.fx_px = f.Number(c, "fx_px", "camera.fx_px");
  k.fy_px = f.Number(c, "fy_px", "camera.fy_px");
  if (k.fx_px <= 0 || k.fy_px <= 0) f.Fail("camera.fx_px/fy_px", "focal lengths must be > 0");
  k.cx_px = f.Number(c, "cx_px", "camera.cx_px");
  k.cy_px = f.Number(c, "cy_px", "camera.cy_px");
  if (c.contains("distortion")) {
    const std::vector<double> d = f.Numbers(c, "distortion", "camera.distortion", 5);
    k.k1 = d[0];
    k.k2 = d[1];
    k.p1 = d[2];
    k.p2 = d[3];
    k.k3 = d[4];
  }

  const json& views = f.Object(j, "views", "views");
  out.rig.front = ReadRegion(f, views, "front", k);
  out.rig.profile = ReadRegion(f, views, "profile", k);
  const ViewRegion& a = out.rig.front;
  const ViewRegion& b = out.rig.profile;
  if (a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height) {
    f.Fail("views", "the front and profile regions overlap");
  }

  if (j.contains("nominal")) {
    const json& n = f.Object(j, "nominal", "nominal");
    const json& pose = f.Object(n, "cam_from_world", "nominal.cam_from_world");
    const std::vector<double> r = f.Numbers(pose, "rotation", "nominal.cam_from_world.rotation", 9);
    const std::vector<double> t =
        f.Numbers(pose, "translation_mm", "nominal.cam_from_world.translation_mm", 3);
    Eigen::Matrix3d rot;
    rot << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
    if ((rot * rot.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
        rot.determinant() < 0) {
      f.Fail("nominal.cam_from_world.rotation", "not a rotation matrix (row-major, det +1)");
    }
    out.rig.cam_from_world.rotation = rot;
    out.rig.cam_from_world.translation = Eigen::Vector3d(t[0], t[1], t[2]);
    const json& m = f.Object(n, "mirror_in_world", "nominal.mirror_in_world");
    const std::vector<double> nv = f.Numbers(m, "normal", "nominal.mirror_in_world.normal", 3);
    const Eigen::Vector3d normal(nv[0], nv[1], nv[2]);
    if (normal.norm() < 1e-9) f.Fail("nominal.mirror_in_world.normal", "zero vector");
    out.rig.mirror_in_world.normal = normal.normalized();
    out.rig.mirror_in_world.offset_mm =
        f.Number(m, "offset_mm", "nominal.mirror_in_world.offset_mm") / normal.norm();
    out.has_nominal_geometry = true;
  }
  return out;
}

RigFile LoadRig(const std::filesystem::path& path) { return ParseRig(ReadFile(path), path); }

std::string RigToJson(const RigFile& rig) {
  const MirrorRig& r = rig.rig;
  const Intrinsics& k = r.camera;
  json j;
  j["format"] = "artiface-rig";
  j["version"] = 1;
  if (!rig.name.empty()) j["name"] = rig.name;
  j["camera"] = {{"width_px", k.width_px},
                 {"height_px", k.height_px},
                 {"fx_px", k.fx_px},
                 {"fy_px", k.fy_px},
                 {"cx_px", k.cx_px},
                 {"cy_px", k.cy_px},
                 {"distortion", {k.k1, k.k2, k.p1, k.p2, k.k3}}};
  j["views"] = {{"front", RegionToJson(r.front)}, {"profile", RegionToJson(r.profile)}};
  const Eigen::Matrix3d& R = r.cam_from_world.rotation;
  j["nominal"] = {
      {"cam_from_world",
       {{"rotation",
         {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)}},
        {"translation_mm",
         {r.cam_from_world.translation.x(), r.cam_from_world.translation.y(),
          r.cam_from_world.translation.z()}}}},
      {"mirror_in_world",
       {{"normal",
         {r.mirror_in_world.normal.x(), r.mirror_in_world.normal.y(),
          r.mirror_in_world.normal.z()}},
        {"offset_mm", r.mirror_in_world.offset_mm}}}};
  return j.dump(2) + "\n";
}

void SaveRig(const std::filesystem::path& path, const RigFile& rig) {
  WriteFileAtomically(path, RigToJson(rig));
}

}  // namespace artiface::calib
