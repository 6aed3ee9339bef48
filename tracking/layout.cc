#include "tracking/layout.h"

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "util/error.h"

namespace artiface::tracking {
namespace {

Eigen::Vector3d ReadVec(const nlohmann::json& j, const std::string& where, const char* key) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3 || !j[key][0].is_number() ||
      !j[key][1].is_number() || !j[key][2].is_number()) {
    throw InputError(where + ": field '" + key + "' must be an array of 3 numbers");
  }
  return {j[key][0].get<double>(), j[key][1].get<double>(), j[key][2].get<double>()};
}

cv::Vec3d ReadColour(const nlohmann::json& j, const std::string& where, const char* key) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3) {
    throw InputError(where + ": field '" + key + "' must be an array of 3 grey levels (B, G, R)");
  }
  cv::Vec3d c;
  for (int k = 0; k < 3; ++k) {
    if (!j[key][k].is_number()) throw InputError(where + ": field '" + key + "' must hold numbers");
    c[k] = j[key][k].get<double>();
  }
  if (cv::norm(c) < 1) throw InputError(where + ": field '" + key + "' must not be black");
  return c;
}

}  // namespace

std::vector<int> TrackingLayout::IndicesOf(MarkerKind kind) const {
  std::vector<int> out;
  for (size_t i = 0; i < markers.size(); ++i)
    if (markers[i].kind == kind) out.push_back(static_cast<int>(i));
  return out;
}

int TrackingLayout::IndexOf(const std::string& name) const {
  for (size_t i = 0; i < markers.size(); ++i)
    if (markers[i].name == name) return static_cast<int>(i);
  return -1;
}

TrackingLayout TrackingLayoutFromJson(const std::string& text, const std::string& file) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(file + ": not valid JSON: " + e.what());
  }
  if (!j.is_object() || j.value("format", "") != "artiface-bead-layout") {
    throw InputError(file + ": field 'format' must be \"artiface-bead-layout\"");
  }
  TrackingLayout layout;
  try {
    if (!j.contains("bead_diameter_mm") || !j["bead_diameter_mm"].is_number())
      throw InputError(file + ": field 'bead_diameter_mm' must be a number");
    layout.bead_diameter_mm = j["bead_diameter_mm"].get<double>();
    const cv::Vec3d bead = ReadColour(j, file, "bead_bgr");
    const cv::Vec3d splint = ReadColour(j, file, "splint_bead_bgr");
    layout.incisor_rest_head_mm = ReadVec(j, file, "incisor_rest_head_mm");
    layout.incisor_in_splint_mm = ReadVec(j, file, "incisor_in_splint_mm");
    auto group = [&](const char* key, MarkerKind kind, const cv::Vec3d& colour) {
      if (!j.contains(key) || !j[key].is_array())
        throw InputError(file + ": field '" + key + "' must be an array");
      int count = 0;
      for (const auto& e : j[key]) {
        MarkerSpec m;
        if (!e.is_object() || !e.contains("name") || !e["name"].is_string())
          throw InputError(file + ": " + key + "[" + std::to_string(count) + "] needs a 'name'");
        m.name = e["name"].get<std::string>();
        const std::string where = file + " (marker " + m.name + ")";
        if (layout.IndexOf(m.name) >= 0) throw InputError(where + ": duplicate marker name");
        m.kind = kind;
        m.rest_mm = ReadVec(e, where, "rest_mm");
        m.normal = ReadVec(e, where, "normal");
        if (m.normal.norm() < 1e-9) throw InputError(where + ": field 'normal' must not be zero");
        m.normal.normalize();
        m.colour_bgr = colour;
        layout.markers.push_back(m);
        ++count;
      }
      return count;
    };
    group("skin", MarkerKind::kSkin, bead);
    if (group("references", MarkerKind::kReference, bead) != 3)
      throw InputError(file + ": field 'references' must hold exactly 3 markers");
    if (group("splint", MarkerKind::kSplint, splint) < 3)
      throw InputError(file + ": field 'splint' must hold at least 3 markers");
    if (j.contains("splint_arm_width_mm")) {
      if (!j["splint_arm_width_mm"].is_number() || !(j["splint_arm_width_mm"].get<double>() >= 0))
        throw InputError(file + ": field 'splint_arm_width_mm' must be a number >= 0");
      layout.splint_arm_width_mm = j["splint_arm_width_mm"].get<double>();
    }
    if (j.contains("splint_arms")) {
      if (!j["splint_arms"].is_array())
        throw InputError(file + ": field 'splint_arms' must be an array of marker-name pairs");
      int count = 0;
      for (const auto& arm : j["splint_arms"]) {
        const std::string where = file + ": splint_arms[" + std::to_string(count++) + "]";
        if (!arm.is_array() || arm.size() != 2 || !arm[0].is_string() || !arm[1].is_string())
          throw InputError(where + " must be a pair of splint-marker names");
        std::array<int, 2> ends{};
        for (size_t e = 0; e < 2; ++e) {
          ends[e] = layout.IndexOf(arm[e].get<std::string>());
          if (ends[e] < 0 ||
              layout.markers[static_cast<size_t>(ends[e])].kind != MarkerKind::kSplint)
            throw InputError(where + ": '" + arm[e].get<std::string>() +
                             "' is not a splint marker");
        }
        if (ends[0] == ends[1]) throw InputError(where + " joins a marker to itself");
        layout.splint_arms.push_back(ends);
      }
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file + ": " + e.what());
  }
  if (!(layout.bead_diameter_mm > 0))
    throw InputError(file + ": field 'bead_diameter_mm' must be positive");
  return layout;
}

TrackingLayout ReadTrackingLayout(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the bead-layout file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return TrackingLayoutFromJson(ss.str(), path);
}

}  // namespace artiface::tracking
