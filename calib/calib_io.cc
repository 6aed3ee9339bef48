#include "calib/calib_io.h"

#include <nlohmann/json.hpp>

#include "calib/json_fields.h"
#include "util/atomic_file.h"

namespace artiface::calib {
namespace {

using nlohmann::json;

json CameraToJson(const ViewCamera& c) {
  const Intrinsics& k = c.intrinsics;
  json m = json::array();
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 4; ++col) m.push_back(c.cam_from_world(r, col));
  }
  return {{"fx_px", k.fx_px},       {"fy_px", k.fy_px},
          {"cx_px", k.cx_px},       {"cy_px", k.cy_px},
          {"skew_px", c.skew_px},   {"distortion", {k.k1, k.k2, k.p1, k.p2, k.k3}},
          {"width_px", k.width_px}, {"height_px", k.height_px},
          {"cam_from_world", m}};
}

ViewCamera CameraFromJson(const internal::Fields& f, const json& j, const std::string& path) {
  ViewCamera c;
  Intrinsics& k = c.intrinsics;
  k.fx_px = f.Number(j, "fx_px", path + ".fx_px");
  k.fy_px = f.Number(j, "fy_px", path + ".fy_px");
  if (k.fx_px <= 0 || k.fy_px <= 0) f.Fail(path + ".fx_px", "focal lengths must be > 0");
  k.cx_px = f.Number(j, "cx_px", path + ".cx_px");
  k.cy_px = f.Number(j, "cy_px", path + ".cy_px");
  c.skew_px = f.Number(j, "skew_px", path + ".skew_px");
  const std::vector<double> d = f.Numbers(j, "distortion", path + ".distortion", 5);
  k.k1 = d[0];
  k.k2 = d[1];
  k.p1 = d[2];
  k.p2 = d[3];
  k.k3 = d[4];
  k.width_px = f.Integer(j, "width_px", path + ".width_px");
  k.height_px = f.Integer(j, "height_px", path + ".height_px");
  const std::vector<double> m = f.Numbers(j, "cam_from_world", path + ".cam_from_world", 12);
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 4; ++col) c.cam_from_world(r, col) = m[4 * r + col];
  }
  const double det = c.cam_from_world.leftCols<3>().determinant();
  if (std::abs(std::abs(det) - 1) > 1e-6) {
    f.Fail(path + ".cam_from_world",
           "its 3x3 part is not orthogonal (determinant " + std::to_string(det) + ")");
  }
  return c;
}

json FitToJson(const ModelFit& fit) {
  json j;
  j["cameras"] = {{"front", CameraToJson(fit.cameras[0])},
                  {"profile", CameraToJson(fit.cameras[1])}};
  j["rms_px"] = {{"front", fit.rms_px[0]}, {"profile", fit.rms_px[1]}};
  j["points"] = {{"front", fit.num_points[0]}, {"profile", fit.num_points[1]}};
  j["dof_used"] = {{"front", fit.dof_used[0]}, {"profile", fit.dof_used[1]}};
  j["sigma_px"] = fit.sigma_px;
  j["parameters"] = fit.num_parameters;
  j["residuals"] = fit.num_residuals;
  j["iterations"] = fit.iterations;
  j["converged"] = fit.converged;
  json outliers = json::array();
  for (const auto& r : fit.residuals) {
    if (!r.outlier) continue;
    outliers.push_back({{"frame", r.frame_index},
                        {"view", ViewName(r.view)},
                        {"point", r.point_id},
                        {"residual_px", {r.residual_px.x(), r.residual_px.y()}}});
  }
  j["outliers"] = outliers;
  return j;
}

}  // namespace

std::string CalibrationToJson(const CalibrationResult& r) {
  json j;
  j["format"] = "artiface-calibration";
  j["version"] = 1;
  j["used"] = r.used;
  j["choice"] = r.choice_reason;
  j["cameras"] = {{"front", CameraToJson(r.Used().cameras[0])},
                  {"profile", CameraToJson(r.Used().cameras[1])}};
  j["sigma_px"] = r.Used().sigma_px;
  j["rms_px"] = {{"front", r.Used().rms_px[0]}, {"profile", r.Used().rms_px[1]}};
  j["mirror"] = FitToJson(r.mirror);
  j["mirror"]["plane_in_camera"] = {
      {"normal",
       {r.mirror_in_cam.normal.x(), r.mirror_in_cam.normal.y(), r.mirror_in_cam.normal.z()}},
      {"offset_mm", r.mirror_in_cam.offset_mm}};
  j["mirror"]["angle_to_optical_axis_deg"] = r.mirror_to_axis_deg;
  j["mirror"]["normal_sigma_deg"] = r.mirror_normal_sigma_deg;
  j["two_dlt"] = FitToJson(r.two_dlt);
  j["reference_frame"] = r.reference_frame_index;
  j["warnings"] = r.warnings;
  return j.dump(2) + "\n";
}

void SaveCalibration(const std::filesystem::path& path, const CalibrationResult& result) {
  WriteFileAtomically(path, CalibrationToJson(result));
}

CalibrationFile LoadCalibration(const std::filesystem::path& path) {
  return ParseCalibration(ReadFile(path), path);
}

CalibrationFile ParseCalibration(const std::string& text, const std::filesystem::path& path) {
  const json j = internal::ParseJson(text, path);
  const internal::Fields f(path);
  if (!j.is_object() || f.String(j, "format", "format") != "artiface-calibration") {
    f.Fail("format", "expected \"artiface-calibration\"");
  }
  if (f.Integer(j, "version", "version") != 1) f.Fail("version", "only version 1 is known");
  CalibrationFile out;
  out.used = f.String(j, "used", "used");
  const json& cams = f.Object(j, "cameras", "cameras");
  out.cameras[0] = CameraFromJson(f, f.Object(cams, "front", "cameras.front"), "cameras.front");
  out.cameras[1] =
      CameraFromJson(f, f.Object(cams, "profile", "cameras.profile"), "cameras.profile");
  out.sigma_px = f.Number(j, "sigma_px", "sigma_px");
  const json& rms = f.Object(j, "rms_px", "rms_px");
  out.rms_px[0] = f.Number(rms, "front", "rms_px.front");
  out.rms_px[1] = f.Number(rms, "profile", "rms_px.profile");
  return out;
}

}  // namespace artiface::calib
