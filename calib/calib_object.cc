#include "calib/calib_object.h"

#include <cmath>
#include <iomanip>
#include <set>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <opencv2/aruco.hpp>

#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::calib {
namespace {

struct DictionaryEntry {
  const char* name;
  int id;
  int size;
};

constexpr DictionaryEntry kDictionaries[] = {
    {"DICT_4X4_50", cv::aruco::DICT_4X4_50, 50},
    {"DICT_4X4_100", cv::aruco::DICT_4X4_100, 100},
    {"DICT_4X4_250", cv::aruco::DICT_4X4_250, 250},
    {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000, 1000},
    {"DICT_5X5_50", cv::aruco::DICT_5X5_50, 50},
    {"DICT_5X5_100", cv::aruco::DICT_5X5_100, 100},
    {"DICT_5X5_250", cv::aruco::DICT_5X5_250, 250},
    {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000, 1000},
    {"DICT_6X6_50", cv::aruco::DICT_6X6_50, 50},
    {"DICT_6X6_100", cv::aruco::DICT_6X6_100, 100},
    {"DICT_6X6_250", cv::aruco::DICT_6X6_250, 250},
    {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000, 1000},
    {"DICT_7X7_50", cv::aruco::DICT_7X7_50, 50},
    {"DICT_7X7_100", cv::aruco::DICT_7X7_100, 100},
    {"DICT_7X7_250", cv::aruco::DICT_7X7_250, 250},
    {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000, 1000},
    {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL, 1024},
};

[[noreturn]] void FailAt(const std::filesystem::path& source, int line, const std::string& what) {
  throw InputError(source.string() + ":" + std::to_string(line) + ": " + what);
}

}  // namespace

int ArucoDictionaryByName(const std::string& name) {
  for (const auto& d : kDictionaries) {
    if (name == d.name) return d.id;
  }
  return -1;
}

int ArucoDictionarySize(int dictionary_id) {
  for (const auto& d : kDictionaries) {
    if (dictionary_id == d.id) return d.size;
  }
  return 0;
}

const Eigen::Vector3d& CalibObject::Point(int id) const {
  auto it = points_mm.find(id);
  if (it == points_mm.end()) {
    throw InputError("calibration object '" + name + "': no point with id " + std::to_string(id));
  }
  return it->second;
}

CalibObject ParseCalibObject(const std::string& text, const std::filesystem::path& source) {
  CalibObject obj;
  std::istringstream in(text);
  std::string raw;
  int line_no = 0;
  bool have_header = false, have_detection = false;
  std::set<int> marker_ids;
  std::map<int, int> point_line;
  while (std::getline(in, raw)) {
    ++line_no;
    const size_t hash = raw.find('#');
    const std::string line = hash == std::string::npos ? raw : raw.substr(0, hash);
    std::istringstream ls(line);
    std::string key;
    if (!(ls >> key)) continue;  // blank or comment
    auto rest_must_be_empty = [&] {
      std::string extra;
      if (ls >> extra) FailAt(source, line_no, "unexpected '" + extra + "' after " + key);
    };
    if (!have_header) {
      int version = 0;
      if (key != "artiface-calibration-object" || !(ls >> version)) {
        FailAt(source, line_no,
               "expected the header line 'artiface-calibration-object 1', found '" + raw + "'");
      }
      if (version != 1) FailAt(source, line_no, "unknown version " + std::to_string(version));
      rest_must_be_empty();
      have_header = true;
      continue;
    }
    if (key == "name") {
      if (!(ls >> obj.name)) FailAt(source, line_no, "'name' needs a value");
      rest_must_be_empty();
    } else if (key == "detection") {
      std::string kind;
      if (!(ls >> kind)) FailAt(source, line_no, "'detection' needs 'aruco <DICT>' or 'dots'");
      if (kind == "aruco") {
        obj.detection = DetectionKind::kAruco;
        if (!(ls >> obj.dictionary_name)) {
          FailAt(source, line_no, "'detection aruco' needs a dictionary such as DICT_4X4_50");
        }
        obj.dictionary_id = ArucoDictionaryByName(obj.dictionary_name);
        if (obj.dictionary_id < 0) {
          FailAt(source, line_no, "unknown ArUco dictionary '" + obj.dictionary_name + "'");
        }
      } else if (kind == "dots") {
        obj.detection = DetectionKind::kDots;
      } else {
        FailAt(source, line_no, "unknown detection '" + kind + "' (expected aruco or dots)");
      }
      rest_must_be_empty();
      have_detection = true;
    } else if (key == "dot_diameter_mm") {
      if (!(ls >> obj.dot_diameter_mm) || !(obj.dot_diameter_mm > 0)) {
        FailAt(source, line_no, "'dot_diameter_mm' needs a positive number");
      }
      rest_must_be_empty();
    } else if (key == "point") {
      int id = 0;
      double x = 0, y = 0, z = 0;
      if (!(ls >> id >> x >> y >> z)) {
        FailAt(source, line_no, "expected 'point <id> <x_mm> <y_mm> <z_mm>'");
      }
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
        FailAt(source, line_no, "point " + std::to_string(id) + ": coordinates not finite");
      }
      rest_must_be_empty();
      if (point_line.count(id)) {
        FailAt(source, line_no,
               "duplicate point id " + std::to_string(id) + " (first on line " +
                   std::to_string(point_line[id]) + ")");
      }
      point_line[id] = line_no;
      obj.points_mm[id] = Eigen::Vector3d(x, y, z);
    } else if (key == "normal") {
      int id = 0;
      Eigen::Vector3d n;
      if (!(ls >> id >> n.x() >> n.y() >> n.z())) {
        FailAt(source, line_no, "expected 'normal <point_id> <nx> <ny> <nz>'");
      }
      rest_must_be_empty();
      if (!point_line.count(id)) {
        FailAt(source, line_no,
               "normal of point " + std::to_string(id) + ", which is not defined above");
      }
      if (!n.allFinite() || n.norm() < 1e-9) {
        FailAt(source, line_no, "normal of point " + std::to_string(id) + ": not a direction");
      }
      if (obj.normals.count(id)) {
        FailAt(source, line_no, "second normal for point " + std::to_string(id));
      }
      obj.normals[id] = n.normalized();
    } else if (key == "marker") {
      ObjectMarker m;
      if (!(ls >> m.marker_id >> m.corner_point_ids[0] >> m.corner_point_ids[1] >>
            m.corner_point_ids[2] >> m.corner_point_ids[3])) {
        FailAt(source, line_no, "expected 'marker <marker_id> <p0> <p1> <p2> <p3>'");
      }
      rest_must_be_empty();
      if (!marker_ids.insert(m.marker_id).second) {
        FailAt(source, line_no, "duplicate marker id " + std::to_string(m.marker_id));
      }
      for (int pid : m.corner_point_ids) {
        if (!point_line.count(pid)) {
          FailAt(source, line_no,
                 "marker " + std::to_string(m.marker_id) + " names point " + std::to_string(pid) +
                     ", which is not defined above");
        }
      }
      obj.markers.push_back(m);
    } else {
      FailAt(source, line_no, "unknown keyword '" + key + "'");
    }
  }
  const std::string file = source.string();
  if (!have_header) throw InputError(file + ": empty file (no 'artiface-calibration-object 1')");
  if (!have_detection) throw InputError(file + ": missing 'detection aruco <DICT>|dots' line");
  if (obj.points_mm.size() < 6) {
    throw InputError(file + ": only " + std::to_string(obj.points_mm.size()) +
                     " points; a calibration object needs at least 6");
  }
  if (obj.detection == DetectionKind::kAruco) {
    if (obj.markers.empty()) throw InputError(file + ": an aruco object needs 'marker' lines");
    const int size = ArucoDictionarySize(obj.dictionary_id);
    for (const auto& m : obj.markers) {
      if (m.marker_id < 0 || m.marker_id >= size) {
        throw InputError(file + ": marker " + std::to_string(m.marker_id) + " is not in " +
                         obj.dictionary_name + " (ids 0.." + std::to_string(size - 1) + ")");
      }
    }
  } else if (!obj.markers.empty()) {
    throw InputError(file + ": 'marker' lines need 'detection aruco <DICT>'");
  }
  if (obj.detection == DetectionKind::kAruco && !obj.normals.empty()) {
    throw InputError(file + ": 'normal' lines are for plain dots ('detection dots')");
  }
  if (obj.detection == DetectionKind::kDots && obj.dot_diameter_mm <= 0) {
    throw InputError(file + ": a dots object needs 'dot_diameter_mm <d>'");
  }
  return obj;
}

CalibObject LoadCalibObject(const std::filesystem::path& path) {
  return ParseCalibObject(ReadFile(path), path);
}

std::string CalibObjectToText(const CalibObject& object) {
  std::ostringstream out;
  out << std::setprecision(10);
  out << "artiface-calibration-object 1\n";
  if (!object.name.empty()) out << "name " << object.name << "\n";
  if (object.detection == DetectionKind::kAruco) {
    out << "detection aruco " << object.dictionary_name << "\n";
  } else {
    out << "detection dots\n";
    out << "dot_diameter_mm " << object.dot_diameter_mm << "\n";
  }
  out << "# point <id> <x_mm> <y_mm> <z_mm>\n";
  for (const auto& [id, p] : object.points_mm) {
    out << "point " << id << " " << p.x() << " " << p.y() << " " << p.z() << "\n";
  }
  if (!object.normals.empty()) out << "# normal <point_id> <nx> <ny> <nz>\n";
  for (const auto& [id, n] : object.normals) {
    out << "normal " << id << " " << n.x() << " " << n.y() << " " << n.z() << "\n";
  }
  if (!object.markers.empty()) {
    out << "# marker <marker_id> <corner point ids: top-left top-right bottom-right "
           "bottom-left>\n";
  }
  for (const auto& m : object.markers) {
    out << "marker " << m.marker_id;
    for (int id : m.corner_point_ids) out << " " << id;
    out << "\n";
  }
  return out.str();
}

void SaveCalibObject(const std::filesystem::path& path, const CalibObject& object) {
  WriteFileAtomically(path, CalibObjectToText(object));
}

double NonPlanarity(const std::vector<Eigen::Vector3d>& points_mm) {
  if (points_mm.size() < 4) return 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points_mm) mean += p;
  mean /= static_cast<double>(points_mm.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points_mm) cov += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0);  // ascending
  const double total = ev.sum();
  if (total <= 0) return 0;
  return std::sqrt(ev(0) / total);
}

}  // namespace artiface::calib
