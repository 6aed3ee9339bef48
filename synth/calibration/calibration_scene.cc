#include "synth/calibration/calibration_scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>

#include "calib/rig_io.h"
#include "synth/image_effects.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::synth {
namespace {

using calib::DetectionKind;
using calib::MirrorRig;
using calib::Rigid3;
using calib::View;

constexpr double kWhite = 215, kBlack = 25, kPlainFace = 120, kBackground = 50;
constexpr int kMarkerCells = 6;  // 4x4 bits and a one-cell border

/// A marked face of the box [0, s]^3: p = origin + a u + b v, outward normal n, with
/// u x v = -n so that (a, b) are (x, y) of the face's image seen from the front.
struct Face {
  Eigen::Vector3d origin, u, v, normal;
};

std::array<Face, 3> MarkedFaces(double s) {
  return {Face{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, -1}},   // z = 0
          Face{{s, 0, 0}, {0, 0, 1}, {0, 1, 0}, {1, 0, 0}},    // x = s
          Face{{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {0, -1, 0}}};  // y = 0
}

struct Layout {
  double marker_mm = 0, gap_mm = 0;
};

Layout MarkerLayout(const CalibrationSceneOptions& o) {
  Layout l;
  l.marker_mm = 0.8 * o.box_side_mm / o.markers_per_edge;
  l.gap_mm = (o.box_side_mm - o.markers_per_edge * l.marker_mm) / (o.markers_per_edge + 1);
  return l;
}

calib::CalibObject BuildObject(const CalibrationSceneOptions& o) {
  calib::CalibObject obj;
  const auto faces = MarkedFaces(o.box_side_mm);
  if (o.kind == DetectionKind::kAruco) {
    obj.name = "synthetic_box_aruco";
    obj.detection = DetectionKind::kAruco;
    obj.dictionary_name = "DICT_4X4_50";
    obj.dictionary_id = cv::aruco::DICT_4X4_50;
    const Layout l = MarkerLayout(o);
    int id = 0;
    for (const Face& f : faces) {
      for (int j = 0; j < o.markers_per_edge; ++j) {
        for (int i = 0; i < o.markers_per_edge; ++i, ++id) {
          const double a0 = l.gap_mm + i * (l.marker_mm + l.gap_mm);
          const double b0 = l.gap_mm + j * (l.marker_mm + l.gap_mm);
          const double ca[4] = {a0, a0 + l.marker_mm, a0 + l.marker_mm, a0};
          const double cb[4] = {b0, b0, b0 + l.marker_mm, b0 + l.marker_mm};
          calib::ObjectMarker m;
          m.marker_id = id;
          for (int c = 0; c < 4; ++c) {
            m.corner_point_ids[c] = 4 * id + c;
            obj.points_mm[4 * id + c] = f.origin + ca[c] * f.u + cb[c] * f.v;
          }
          obj.markers.push_back(m);
        }
      }
    }
  } else {
    obj.name = "synthetic_box_dots";
    obj.detection = DetectionKind::kDots;
    obj.dot_diameter_mm = o.dot_diameter_mm;
    const int n = o.dots_per_edge;
    for (int fi = 0; fi < 3; ++fi) {
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
          const double a = o.box_side_mm * (i + 0.5) / n, b = o.box_side_mm * (j + 0.5) / n;
          obj.points_mm[100 * fi + j * n + i] =
              faces[fi].origin + a * faces[fi].u + b * faces[fi].v;
          obj.normals[100 * fi + j * n + i] = faces[fi].normal;
        }
      }
    }
  }
  return obj;
}

Rigid3 PoseOfFrame(int k, int count, double side, uint64_t seed, const Eigen::Vector3d& mid) {
  std::mt19937_64 rng(seed * 7919 + static_cast<uint64_t>(k));
  std::uniform_real_distribution<double> jitter(-1, 1);
  const double t = count > 1 ? static_cast<double>(k) / (count - 1) : 0.5;
  const double yaw = 0.25 * std::sin(5.1 * t) + 0.03 * jitter(rng);
  const double pitch = 0.18 * std::sin(7.3 * t + 1) + 0.03 * jitter(rng);
  const double roll = 0.18 * std::cos(3.7 * t) + 0.03 * jitter(rng);
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(55 * std::numbers::pi / 180, Eigen::Vector3d(0.61, 0, 0.79).normalized())
          .toRotationMatrix();
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix() *
                            tilt;
  const Eigen::Vector3d centre(mid.x() + 35 * std::sin(9.1 * t) + 3 * jitter(rng),
                               mid.y() + 30 * std::cos(6.7 * t) + 3 * jitter(rng),
                               mid.z() + 40 * std::sin(4.3 * t + 0.5) + 3 * jitter(rng));
  Rigid3 pose;
  pose.rotation = r;
  pose.translation = centre - r * Eigen::Vector3d(side / 2, side / 2, side / 2);
  return pose;
}

/// The normal (object frame) of the marked face a point id belongs to.
Eigen::Vector3d NormalOfPoint(const CalibrationSceneOptions& o, int id) {
  const auto faces = MarkedFaces(o.box_side_mm);
  const int face = o.kind == DetectionKind::kAruco
                       ? id / 4 / (o.markers_per_edge * o.markers_per_edge)
                       : id / 100;
  return faces[std::clamp(face, 0, 2)].normal;
}

/// Grey value of the box surface hit at object point p on box face `axis`/`high`.
class Texture {
 public:
  explicit Texture(const CalibrationSceneOptions& o) : o_(o), faces_(MarkedFaces(o.box_side_mm)) {
    if (o.kind == DetectionKind::kAruco) {
      const cv::Ptr<cv::aruco::Dictionary> dict =
          cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
      const int count = 3 * o.markers_per_edge * o.markers_per_edge;
      for (int id = 0; id < count; ++id) {
        cv::Mat bits;
        cv::aruco::drawMarker(dict, id, kMarkerCells, bits, 1);
        bits_.push_back(bits);
      }
      layout_ = MarkerLayout(o);
    }
  }

  double Value(const Eigen::Vector3d& p, int face_axis, bool high) const {
    int fi = -1;
    if (face_axis == 2 && !high) fi = 0;
    if (face_axis == 0 && high) fi = 1;
    if (face_axis == 1 && !high) fi = 2;
    if (fi < 0) return kPlainFace;
    const Face& f = faces_[fi];
    const double a = (p - f.origin).dot(f.u), b = (p - f.origin).dot(f.v);
    if (o_.kind == DetectionKind::kDots) {
      const int n = o_.dots_per_edge;
      const double pitch = o_.box_side_mm / n;
      const double ca = (std::floor(a / pitch) + 0.5) * pitch,
                   cb = (std::floor(b / pitch) + 0.5) * pitch;
      const double r = 0.5 * o_.dot_diameter_mm;
      return (a - ca) * (a - ca) + (b - cb) * (b - cb) <= r * r ? kBlack : kWhite;
    }
    const double step = layout_.marker_mm + layout_.gap_mm;
    const int i = static_cast<int>(std::floor((a - layout_.gap_mm) / step));
    const int j = static_cast<int>(std::floor((b - layout_.gap_mm) / step));
    if (i < 0 || j < 0 || i >= o_.markers_per_edge || j >= o_.markers_per_edge) return kWhite;
    const double la = a - layout_.gap_mm - i * step, lb = b - layout_.gap_mm - j * step;
    if (la >= layout_.marker_mm || lb >= layout_.marker_mm) return kWhite;
    const int col = static_cast<int>(la / layout_.marker_mm * kMarkerCells);
    const int row = static_cast<int>(lb / layout_.marker_mm * kMarkerCells);
    const int id = fi * o_.markers_per_edge * o_.markers_per_edge + j * o_.markers_per_edge + i;
    return bits_[id].at<uint8_t>(row, col) > 127 ? kWhite : kBlack;
  }

 private:
  const CalibrationSceneOptions& o_;
  std::array<Face, 3> faces_;
  std::vector<cv::Mat> bits_;
  Layout layout_;
};

/// Ray (object frame) against the box [0, s]^3: the hit's distance, axis and side.
bool HitBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double s, Eigen::Vector3d& hit,
            int& axis, bool& high) {
  double t_near = -1e300, t_far = 1e300;
  int near_axis = -1;
  bool near_high = false;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d(k)) < 1e-15) {
      if (o(k) < 0 || o(k) > s) return false;
      continue;
    }
    double t0 = (0 - o(k)) / d(k), t1 = (s - o(k)) / d(k);
    bool high0 = false;
    if (t0 > t1) {
      std::swap(t0, t1);
      high0 = true;
    }
    if (t0 > t_near) {
      t_near = t0;
      near_axis = k;
      near_high = high0;
    }
    t_far = std::min(t_far, t1);
  }
  if (near_axis < 0 || t_near > t_far || t_near <= 0) return false;
  hit = o + t_near * d;
  axis = near_axis;
  high = near_high;
  return true;
}

}  // namespace

MirrorRig DefaultCalibrationRig() {
  MirrorRig rig;
  rig.camera.fx_px = 2400;
  rig.camera.fy_px = 2400;
  rig.camera.cx_px = 639.5;
  rig.camera.cy_px = 359.5;
  rig.camera.k1 = -0.1;
  rig.camera.k2 = 0.2;
  rig.camera.p1 = 0.0005;
  rig.camera.p2 = -0.0003;
  rig.mirror_in_world.normal = Eigen::Vector3d(-1, 0, -1).normalized();
  rig.mirror_in_world.offset_mm = rig.mirror_in_world.normal.dot(Eigen::Vector3d(100, 0, 600));
  rig.front = {0, 0, 640, 720};
  rig.profile = {640, 0, 640, 720};
  return rig;
}

CalibrationScene MakeCalibrationScene(const CalibrationSceneOptions& options,
                                      const MirrorRig& rig) {
  if (options.num_frames < 1) throw InputError("calibration scene: num_frames must be >= 1");
  if (options.markers_per_edge < 1 || options.markers_per_edge > 2) {
    throw InputError(
        "calibration scene: markers_per_edge must be 1 or 2 (12 markers of "
        "DICT_4X4_50 at most)");
  }
  if (options.dots_per_edge < 2) throw InputError("calibration scene: dots_per_edge must be >= 2");
  CalibrationScene scene;
  scene.rig = rig;
  scene.object = BuildObject(options);
  const Eigen::Vector3d cam_centre = rig.cam_from_world.Inverse().translation;
  const Eigen::Vector3d virtual_centre = rig.mirror_in_world.Reflect(cam_centre);
  for (int k = 0; k < options.num_frames; ++k) {
    const Rigid3 pose = PoseOfFrame(k, options.num_frames, options.box_side_mm, options.seed, options.centre_mm);
    scene.world_from_object.push_back(pose);
    calib::FrameObservations f;
    f.frame_index = k;
    for (const auto& [id, p_obj] : scene.object.points_mm) {
      const Eigen::Vector3d p = pose * p_obj;
      const Eigen::Vector3d n = pose.rotation * NormalOfPoint(options, id);
      for (View v : {View::kFront, View::kProfile}) {
        const Eigen::Vector3d c = v == View::kFront ? cam_centre : virtual_centre;
        if (n.dot(c - p) <= 0.2 * (c - p).norm()) continue;  // grazing or facing away
        const auto px = calib::Project(rig, v, p);
        if (!px) continue;
        const calib::ViewRegion& r = rig.Region(v);
        // Keep a margin so that a point's whole neighbourhood lies in its view.
        if (px->x() < r.x + 8 || px->y() < r.y + 8 || px->x() > r.x + r.width - 9 ||
            px->y() > r.y + r.height - 9) {
          continue;
        }
        f.views[static_cast<int>(v)].push_back({id, *px});
      }
    }
    scene.truth.push_back(f);
  }
  return scene;
}

cv::Mat RenderCalibrationFrame(const CalibrationScene& scene, int frame,
                               const CalibrationSceneOptions& options) {
  ARTIFACE_CHECK(frame >= 0 && frame < static_cast<int>(scene.world_from_object.size()));
  const MirrorRig& rig = scene.rig;
  const calib::Intrinsics& k = rig.camera;
  cv::Mat image(k.height_px, k.width_px, CV_64F, cv::Scalar(kBackground));
  const Rigid3& pose = scene.world_from_object[frame];
  const Rigid3 object_from_world = pose.Inverse();
  const Rigid3 world_from_cam = rig.cam_from_world.Inverse();
  const Eigen::Vector3d cam_centre = world_from_cam.translation;
  const Texture texture(options);
  const double s = options.box_side_mm;
  const int ss = std::max(1, options.supersampling);
  for (View v : {View::kFront, View::kProfile}) {
    const calib::ViewRegion& region = rig.Region(v);
    // Bounding box of the box's projection (its 8 corners, then a margin).
    int x0 = region.x + region.width, y0 = region.y + region.height, x1 = region.x, y1 = region.y;
    bool all = true;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner(c & 1 ? s : 0, c & 2 ? s : 0, c & 4 ? s : 0);
      const auto px = calib::Project(rig, v, pose * corner);
      if (!px) {
        all = false;
        break;
      }
      x0 = std::min(x0, static_cast<int>(std::floor(px->x())) - 4);
      y0 = std::min(y0, static_cast<int>(std::floor(px->y())) - 4);
      x1 = std::max(x1, static_cast<int>(std::ceil(px->x())) + 4);
      y1 = std::max(y1, static_cast<int>(std::ceil(px->y())) + 4);
    }
    if (!all) {
      x0 = region.x;
      y0 = region.y;
      x1 = region.x + region.width - 1;
      y1 = region.y + region.height - 1;
    }
    x0 = std::max(x0, region.x);
    y0 = std::max(y0, region.y);
    x1 = std::min(x1, region.x + region.width - 1);
    y1 = std::min(y1, region.y + region.height - 1);
    if (x1 < x0 || y1 < y0) continue;
    // Rays at the pixel corners (bilinear between them for the sub-samples).
    const int gw = x1 - x0 + 2, gh = y1 - y0 + 2;
    std::vector<Eigen::Vector2d> grid(static_cast<size_t>(gw) * gh);
    for (int gy = 0; gy < gh; ++gy) {
      for (int gx = 0; gx < gw; ++gx) {
        grid[static_cast<size_t>(gy) * gw + gx] =
            calib::UndistortToNormalised(k, Eigen::Vector2d(x0 + gx - 0.5, y0 + gy - 0.5));
      }
    }
    Eigen::Vector3d origin_w = cam_centre;
    Eigen::Matrix3d dir_w_from_cam = world_from_cam.rotation;
    if (v == View::kProfile) {
      origin_w = rig.mirror_in_world.Reflect(cam_centre);
      dir_w_from_cam = rig.mirror_in_world.ReflectionLinear() * dir_w_from_cam;
    }
    const Eigen::Vector3d origin_o = object_from_world * origin_w;
    const Eigen::Matrix3d dir_o_from_cam = object_from_world.rotation * dir_w_from_cam;
    auto shade = [&](const Eigen::Vector2d& n) {
      const Eigen::Vector3d d = dir_o_from_cam * Eigen::Vector3d(n.x(), n.y(), 1);
      Eigen::Vector3d hit;
      int axis = 0;
      bool high = false;
      return HitBox(origin_o, d, s, hit, axis, high) ? texture.Value(hit, axis, high) : kBackground;
    };
    // The surface at every pixel corner: a pixel whose four corners agree lies inside one
    // uniform patch (every feature spans several pixels); the others straddle an edge and
    // are integrated over a Fibonacci lattice of at least ss^2 samples. A rank-1 lattice
    // with Fibonacci generator has no short vector in any direction (its rows of samples
    // are at most 0.11 px apart for 89 samples). (A regular ss x ss grid locates an
    // axis-aligned edge to 1/ss px only; the n-rooks lattice (q, (2 ss + 1) q) mod ss^2
    // fixes the axes but leaves rows of samples 0.18 px apart along the diagonals, which
    // biased the corners of markers seen at 45 degrees by up to 0.05 px.)
    std::vector<double> corner_value(grid.size());
    for (size_t g = 0; g < grid.size(); ++g) corner_value[g] = shade(grid[g]);
    int samples = 1, generator = 1;  // consecutive Fibonacci numbers
    while (samples < ss * ss) {
      const int next = samples + generator;
      generator = samples;
      samples = next;
    }
    for (int y = y0; y <= y1; ++y) {
      double* row = image.ptr<double>(y);
      for (int x = x0; x <= x1; ++x) {
        const size_t g = static_cast<size_t>(y - y0) * gw + (x - x0);
        const double c00 = corner_value[g], c10 = corner_value[g + 1], c01 = corner_value[g + gw],
                     c11 = corner_value[g + gw + 1];
        if (c00 == c10 && c00 == c01 && c00 == c11) {
          row[x] = c00;
          continue;
        }
        const Eigen::Vector2d& n00 = grid[g];
        const Eigen::Vector2d& n10 = grid[g + 1];
        const Eigen::Vector2d& n01 = grid[g + gw];
        const Eigen::Vector2d& n11 = grid[g + gw + 1];
        double sum = 0;
        for (int q = 0; q < samples; ++q) {
          const double fx = (q + 0.5) / samples;
          const double fy = (static_cast<int64_t>(q) * generator % samples + 0.5) / samples;
          const Eigen::Vector2d n =
              (1 - fy) * ((1 - fx) * n00 + fx * n10) + fy * ((1 - fx) * n01 + fx * n11);
          sum += shade(n);
        }
        row[x] = sum / samples;
      }
    }
  }
  cv::Mat out;
  image.convertTo(out, CV_8U);
  if (options.noise_sigma_grey > 0) {
    AddSensorNoiseExact(out, options.noise_sigma_grey,
                        options.seed * 1000003ULL + static_cast<uint64_t>(frame));
  }
  return out;
}

std::vector<calib::Seed> SimulatedSeeds(const CalibrationScene& scene,
                                        const CalibrationSceneOptions& options) {
  std::mt19937_64 rng(options.seed + 17);
  std::uniform_real_distribution<double> err(-options.seed_error_px, options.seed_error_px);
  std::vector<calib::Seed> out;
  for (const auto& f : scene.truth) {
    for (View v : {View::kFront, View::kProfile}) {
      const auto& obs = f.views[static_cast<int>(v)];
      const size_t n = std::min<size_t>(static_cast<size_t>(options.seeds_per_view), obs.size());
      // Random points, taken from the faces in turn: a regular choice can put every seed on
      // one plane (the diagonals of two faces), and the DLT needs two planes.
      std::map<int, std::vector<size_t>> by_face;
      for (size_t i = 0; i < obs.size(); ++i) by_face[obs[i].point_id / 100].push_back(i);
      for (auto& [face, idx] : by_face) std::shuffle(idx.begin(), idx.end(), rng);
      std::vector<size_t> order;
      for (size_t round = 0; order.size() < obs.size(); ++round) {
        for (auto& [face, idx] : by_face) {
          if (round < idx.size()) order.push_back(idx[round]);
        }
      }
      for (size_t i = 0; i < n; ++i) {
        const auto& o = obs[order[i]];
        out.push_back(
            {f.frame_index, v, o.point_id, o.pixel_px + Eigen::Vector2d(err(rng), err(rng))});
      }
    }
  }
  return out;
}

void WriteCalibrationSequence(const std::filesystem::path& dir, const CalibrationScene& scene,
                              const CalibrationSceneOptions& options) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir.string() + ": cannot create the folder: " + ec.message());
  for (size_t f = 0; f < scene.world_from_object.size(); ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04zu.png", f);
    std::vector<uchar> png;
    cv::imencode(".png", RenderCalibrationFrame(scene, static_cast<int>(f), options), png);
    WriteFileAtomically(dir / name, std::string(png.begin(), png.end()));
  }
  calib::RigFile rig;
  rig.name = "synthetic calibration station (nominal = ground truth)";
  rig.rig = scene.rig;
  rig.rig.camera.k1 = rig.rig.camera.k2 = rig.rig.camera.p1 = rig.rig.camera.p2 =
      rig.rig.camera.k3 = 0;  // a rig file holds a guess; the truth is in truth.json
  rig.rig.camera.fx_px = rig.rig.camera.fy_px = 2000;
  rig.rig.camera.cx_px = 0.5 * (scene.rig.camera.width_px - 1);
  rig.rig.camera.cy_px = 0.5 * (scene.rig.camera.height_px - 1);
  rig.has_nominal_geometry = true;
  calib::SaveRig(dir / "rig.json", rig);
  calib::SaveCalibObject(dir / "object.txt", scene.object);

  nlohmann::json truth;
  const calib::Intrinsics& k = scene.rig.camera;
  truth["camera"] = {{"fx_px", k.fx_px},
                     {"fy_px", k.fy_px},
                     {"cx_px", k.cx_px},
                     {"cy_px", k.cy_px},
                     {"distortion", {k.k1, k.k2, k.p1, k.p2, k.k3}}};
  truth["mirror_in_world"] = {
      {"normal",
       {scene.rig.mirror_in_world.normal.x(), scene.rig.mirror_in_world.normal.y(),
        scene.rig.mirror_in_world.normal.z()}},
      {"offset_mm", scene.rig.mirror_in_world.offset_mm}};
  truth["noise_sigma_grey"] = options.noise_sigma_grey;
  for (size_t f = 0; f < scene.truth.size(); ++f) {
    nlohmann::json jf;
    jf["frame"] = scene.truth[f].frame_index;
    const Rigid3& p = scene.world_from_object[f];
    jf["world_from_object"] = {
        {"rotation",
         {p.rotation(0, 0), p.rotation(0, 1), p.rotation(0, 2), p.rotation(1, 0), p.rotation(1, 1),
          p.rotation(1, 2), p.rotation(2, 0), p.rotation(2, 1), p.rotation(2, 2)}},
        {"translation_mm", {p.translation.x(), p.translation.y(), p.translation.z()}}};
    for (View v : {View::kFront, View::kProfile}) {
      nlohmann::json pts = nlohmann::json::array();
      for (const auto& o : scene.truth[f].views[static_cast<int>(v)]) {
        pts.push_back({o.point_id, o.pixel_px.x(), o.pixel_px.y()});
      }
      jf[calib::ViewName(v)] = pts;
    }
    truth["frames"].push_back(jf);
  }
  WriteFileAtomically(dir / "truth.json", truth.dump(1) + "\n");

  if (options.kind == DetectionKind::kDots) {
    std::ostringstream seeds;
    seeds << "# seed <frame> <front|profile> <point_id> <x_px> <y_px>  (clicked, up to "
          << options.seed_error_px << " px off)\n";
    seeds.precision(10);
    for (const calib::Seed& sd : SimulatedSeeds(scene, options)) {
      seeds << "seed " << sd.frame_index << " " << calib::ViewName(sd.view) << " " << sd.point_id
            << " " << sd.pixel_px.x() << " " << sd.pixel_px.y() << "\n";
    }
    WriteFileAtomically(dir / "seeds.txt", seeds.str());
  }
}

}  // namespace artiface::synth
