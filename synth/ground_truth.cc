#include "synth/ground_truth.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "util/error.h"

namespace artiface::synth {
namespace {

nlohmann::json Mat3Json(const Eigen::Matrix3d& m) {
  nlohmann::json j = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) j.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return j;
}

nlohmann::json RegionJson(const calib::ViewRegion& r) {
  return {{"x", r.x}, {"y", r.y}, {"width", r.width}, {"height", r.height}};
}

std::FILE* OpenForAppend(const std::filesystem::path& path, const char* header) {
  const bool exists = std::filesystem::exists(path) && std::filesystem::file_size(path) > 0;
  std::FILE* f = std::fopen(path.c_str(), "a");
  if (f == nullptr) {
    throw InputError(path.string() + ": cannot open for writing: " + std::strerror(errno));
  }
  if (!exists) std::fputs(header, f);
  return f;
}

}  // namespace

std::string RigToJson(const calib::MirrorRig& rig) {
  const calib::Intrinsics& k = rig.camera;
  nlohmann::json j;
  j["format"] = "artiface-rig";
  j["version"] = 1;
  j["units"] = {{"3d", "mm"}, {"2d", "px"}};
  j["camera"] = {{"width_px", k.width_px},
                 {"height_px", k.height_px},
                 {"fx_px", k.fx_px},
                 {"fy_px", k.fy_px},
                 {"cx_px", k.cx_px},
                 {"cy_px", k.cy_px},
                 {"distortion_k1_k2_p1_p2_k3", {k.k1, k.k2, k.p1, k.p2, k.k3}}};
  j["cam_from_world"] = {{"rotation", Mat3Json(rig.cam_from_world.rotation)},
                         {"translation_mm",
                          {rig.cam_from_world.translation.x(), rig.cam_from_world.translation.y(),
                           rig.cam_from_world.translation.z()}}};
  const auto& m = rig.mirror_in_world;
  j["mirror_in_world"] = {{"normal", {m.normal.x(), m.normal.y(), m.normal.z()}},
                          {"offset_mm", m.offset_mm}};
  j["views"] = {{"front", RegionJson(rig.front)}, {"profile", RegionJson(rig.profile)}};
  return j.dump(2) + "\n";
}

calib::MirrorRig RigFromJson(const std::string& text, const std::string& file) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(file + ": not valid JSON: " + e.what());
  }
  if (j.value("format", "") != "artiface-rig") {
    throw InputError(file + ": field 'format' must be \"artiface-rig\"");
  }
  calib::MirrorRig rig;
  try {
    const auto& c = j.at("camera");
    rig.camera.width_px = c.at("width_px").get<int>();
    rig.camera.height_px = c.at("height_px").get<int>();
    rig.camera.fx_px = c.at("fx_px").get<double>();
    rig.camera.fy_px = c.at("fy_px").get<double>();
    rig.camera.cx_px = c.at("cx_px").get<double>();
    rig.camera.cy_px = c.at("cy_px").get<double>();
    const auto d = c.at("distortion_k1_k2_p1_p2_k3").get<std::vector<double>>();
    if (d.size() != 5)
      throw InputError(file + ": field 'camera.distortion_k1_k2_p1_p2_k3' needs 5 numbers");
    rig.camera.k1 = d[0];
    rig.camera.k2 = d[1];
    rig.camera.p1 = d[2];
    rig.camera.p2 = d[3];
    rig.camera.k3 = d[4];
    const auto rot = j.at("cam_from_world").at("rotation").get<std::vector<std::vector<double>>>();
    const auto tr = j.at("cam_from_world").at("translation_mm").get<std::vector<double>>();
    if (rot.size() != 3 || tr.size() != 3)
      throw InputError(file + ": field 'cam_from_world' is malformed");
    for (int r = 0; r < 3; ++r) {
      if (rot[r].size() != 3)
        throw InputError(file + ": field 'cam_from_world.rotation' is malformed");
      for (int k = 0; k < 3; ++k) rig.cam_from_world.rotation(r, k) = rot[r][k];
      rig.cam_from_world.translation(r) = tr[r];
    }
    const auto n = j.at("mirror_in_world").at("normal").get<std::vector<double>>();
    if (n.size() != 3) throw InputError(file + ": field 'mirror_in_world.normal' needs 3 numbers");
    rig.mirror_in_world.normal = Eigen::Vector3d(n[0], n[1], n[2]).normalized();
    rig.mirror_in_world.offset_mm = j.at("mirror_in_world").at("offset_mm").get<double>();
    auto region = [&](const char* key) {
      const auto& r = j.at("views").at(key);
      return calib::ViewRegion{r.at("x").get<int>(), r.at("y").get<int>(), r.at("width").get<int>(),
                               r.at("height").get<int>()};
    };
    rig.front = region("front");
    rig.profile = region("profile");
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file + ": " + e.what());
  }
  return rig;
}

TruthWriter::TruthWriter(const std::filesystem::path& dir)
    : points_path_(dir / "truth_points.csv"), frames_path_(dir / "truth_frames.csv") {
  points_ = OpenForAppend(points_path_,
                          "frame,name,x_world_mm,y_world_mm,z_world_mm,x_head_mm,y_head_mm,"
                          "z_head_mm,front_u_px,front_v_px,front_visible,profile_u_px,"
                          "profile_v_px,profile_visible,lost\n");
  std::string header = "frame,item,phase,frame_in_item";
  for (const char* m : Measures::Names()) header += std::string(",") + m;
  for (const char* p : ArticulationParams::Names()) header += std::string(",") + p;
  header += ",r00,r01,r02,r10,r11,r12,r20,r21,r22,tx_mm,ty_mm,tz_mm,lighting_gain\n";
  frames_ = OpenForAppend(frames_path_, header.c_str());
}

TruthWriter::~TruthWriter() {
  if (points_ != nullptr) std::fclose(points_);
  if (frames_ != nullptr) std::fclose(frames_);
}

void TruthWriter::Append(const FrameTruth& t) {
  const long long f = static_cast<long long>(t.frame);
  for (const PointTruth& p : t.points) {
    std::fprintf(points_, "%lld,%s,%.10f,%.10f,%.10f,%.10f,%.10f,%.10f", f, p.name.c_str(),
                 p.world_mm.x(), p.world_mm.y(), p.world_mm.z(), p.head_mm.x(), p.head_mm.y(),
                 p.head_mm.z());
    for (int v = 0; v < 2; ++v) {
      if (p.projects[v]) {
        std::fprintf(points_, ",%.10f,%.10f,%d", p.image_px[v].x(), p.image_px[v].y(),
                     p.visible[v] ? 1 : 0);
      } else {
        std::fprintf(points_, ",,,0");
      }
    }
    std::fprintf(points_, ",%d\n", p.lost ? 1 : 0);
  }
  std::fprintf(frames_, "%lld,%s,%s,%d", f, t.articulation.item.c_str(),
               t.articulation.phase.c_str(), t.articulation.frame_in_item);
  for (double m : t.measures.AsArray()) std::fprintf(frames_, ",%.10f", m);
  for (double p : t.articulation.params.AsArray()) std::fprintf(frames_, ",%.10f", p);
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) std::fprintf(frames_, ",%.12f", t.world_from_head.rotation(r, k));
  for (int r = 0; r < 3; ++r) std::fprintf(frames_, ",%.10f", t.world_from_head.translation(r));
  std::fprintf(frames_, ",%.8f\n", t.lighting_gain);
  if (std::fflush(points_) != 0 || std::fflush(frames_) != 0) {
    throw InputError(points_path_.string() + ": write failed at frame " + std::to_string(f) + ": " +
                     std::strerror(errno));
  }
}

std::vector<TruthPointRow> ReadTruthPoints(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open");
  std::string line;
  std::getline(in, line);  // header
  std::vector<TruthPointRow> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(cell);
    if (!line.empty() && line.back() == ',') f.emplace_back();
    if (f.size() != 15) {
      throw InputError(path.string() + ":" + std::to_string(line_no) +
                       ": expected 15 fields, got " + std::to_string(f.size()));
    }
    try {
      TruthPointRow r;
      r.frame = std::stoll(f[0]);
      r.name = f[1];
      r.world_mm = {std::stod(f[2]), std::stod(f[3]), std::stod(f[4])};
      r.head_mm = {std::stod(f[5]), std::stod(f[6]), std::stod(f[7])};
      for (int v = 0; v < 2; ++v) {
        const int b = 8 + 3 * v;
        r.projects[v] = !f[b].empty();
        if (r.projects[v]) r.image_px[v] = {std::stod(f[b]), std::stod(f[b + 1])};
        r.visible[v] = f[b + 2] == "1";
      }
      r.lost = f[14] == "1";
      rows.push_back(std::move(r));
    } catch (const std::exception&) {
      throw InputError(path.string() + ":" + std::to_string(line_no) + ": malformed number");
    }
  }
  return rows;
}

}  // namespace artiface::synth
