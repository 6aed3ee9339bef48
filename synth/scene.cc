#include "synth/scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "synth/head_model.h"
#include "util/error.h"

namespace artiface::synth {
namespace {

// The share of a disc of radius r covered by a disc of radius big_r whose centre is d away.
double DiscOverlapShare(double r, double big_r, double d) {
  if (r <= 0) return 0;
  if (d >= r + big_r) return 0;
  if (d <= std::abs(big_r - r)) return big_r >= r ? 1.0 : (big_r * big_r) / (r * r);
  // The lens: two circular segments, one of each disc.
  const double a = std::acos(std::clamp((d * d + r * r - big_r * big_r) / (2 * d * r), -1.0, 1.0));
  const double b =
      std::acos(std::clamp((d * d + big_r * big_r - r * r) / (2 * d * big_r), -1.0, 1.0));
  const double lens =
      r * r * (a - 0.5 * std::sin(2 * a)) + big_r * big_r * (b - 0.5 * std::sin(2 * b));
  return std::clamp(lens / (std::numbers::pi * r * r), 0.0, 1.0);
}

constexpr double kDeg = std::numbers::pi / 180.0;

Eigen::Matrix3d RotY(double rad) {
  const double c = std::cos(rad), s = std::sin(rad);
  Eigen::Matrix3d r;
  r << c, 0, s, 0, 1, 0, -s, 0, c;
  return r;
}

Eigen::Matrix3d SmallRotation(const Eigen::Vector3d& rad) {
  return (Eigen::AngleAxisd(rad.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rad.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rad.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// A deterministic phase in [0, 2 pi) from the seed and an index.
double Phase(uint64_t seed, int k) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(k) * 0xD1B54A32D192ED03ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return 2 * std::numbers::pi * static_cast<double>(z >> 11) * 0x1.0p-53;
}

std::vector<cv::Point> ToFixedPoint(const std::vector<Eigen::Vector2d>& pts, int shift) {
  const double scale = static_cast<double>(1 << shift);
  std::vector<cv::Point> out;
  out.reserve(pts.size());
  for (const auto& p : pts) out.emplace_back(cvRound(p.x() * scale), cvRound(p.y() * scale));
  return out;
}

// Least-squares 2D affine transform mapping src to dst.
cv::Mat FitAffine(const std::vector<Eigen::Vector2d>& src,
                  const std::vector<Eigen::Vector2d>& dst) {
  Eigen::MatrixXd a(2 * src.size(), 6);
  Eigen::VectorXd b(2 * src.size());
  a.setZero();
  for (size_t i = 0; i < src.size(); ++i) {
    a.row(2 * i) << src[i].x(), src[i].y(), 1, 0, 0, 0;
    a.row(2 * i + 1) << 0, 0, 0, src[i].x(), src[i].y(), 1;
    b(2 * i) = dst[i].x();
    b(2 * i + 1) = dst[i].y();
  }
  const Eigen::VectorXd x = a.colPivHouseholderQr().solve(b);
  cv::Mat m(2, 3, CV_64F);
  for (int k = 0; k < 6; ++k) m.at<double>(k / 3, k % 3) = x(k);
  return m;
}

// Fills a polygon (pixel coordinates of `image`, even-odd rule) with `colour`, blending each
// pixel by the fraction of it the polygon covers: 16 sub-rows per pixel row, the horizontal
// overlap of each span computed exactly. (cv::fillPoly with LINE_AA draws an anti-aliased
// outline around the filled interior, which grows the polygon by about 0.7 px; the lips'
// truth needs their edges where the outline says.)
void FillPolygonCoverage(cv::Mat& image, const std::vector<Eigen::Vector2d>& pts,
                         const cv::Scalar& colour) {
  if (pts.size() < 3) return;
  constexpr int kSub = 16;
  double x0 = 1e30, y0 = 1e30, x1 = -1e30, y1 = -1e30;
  for (const auto& p : pts) {
    x0 = std::min(x0, p.x());
    y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x());
    y1 = std::max(y1, p.y());
  }
  const cv::Rect box =
      cv::Rect(static_cast<int>(std::floor(x0)) - 1, static_cast<int>(std::floor(y0)) - 1,
               static_cast<int>(std::ceil(x1 - x0)) + 3, static_cast<int>(std::ceil(y1 - y0)) + 3) &
      cv::Rect(0, 0, image.cols, image.rows);
  if (box.area() == 0) return;
  cv::Mat cover(box.size(), CV_64F, cv::Scalar(0));
  std::vector<double> xs;
  const size_t n = pts.size();
  for (int j = 0; j < box.height * kSub; ++j) {
    const double y = box.y - 0.5 + (j + 0.5) / kSub;
    xs.clear();
    for (size_t k = 0; k < n; ++k) {
      const Eigen::Vector2d& a = pts[k];
      const Eigen::Vector2d& b = pts[(k + 1) % n];
      if ((a.y() <= y && y < b.y()) || (b.y() <= y && y < a.y()))
        xs.push_back(a.x() + (y - a.y()) * (b.x() - a.x()) / (b.y() - a.y()));
    }
    std::sort(xs.begin(), xs.end());
    double* row = cover.ptr<double>(j / kSub);
    for (size_t k = 0; k + 1 < xs.size(); k += 2) {
      const double xl = xs[k] - box.x, xr = xs[k + 1] - box.x;
      const int u0 = std::max(0, static_cast<int>(std::floor(xl + 0.5)));
      const int u1 = std::min(box.width - 1, static_cast<int>(std::floor(xr + 0.5)));
      for (int u = u0; u <= u1; ++u)
        row[u] += std::max(0.0, std::min(xr, u + 0.5) - std::max(xl, u - 0.5)) / kSub;
    }
  }
  for (int v = 0; v < box.height; ++v) {
    cv::Vec3b* row = image.ptr<cv::Vec3b>(box.y + v) + box.x;
    const double* c = cover.ptr<double>(v);
    for (int u = 0; u < box.width; ++u) {
      const double a = std::min(1.0, c[u]);
      if (a <= 0) continue;
      for (int k = 0; k < 3; ++k)
        row[u][k] = cv::saturate_cast<uchar>((1 - a) * row[u][k] + a * colour[k]);
    }
  }
}

}  // namespace

calib::MirrorRig DefaultRig(int width_px, int height_px) {
  calib::MirrorRig rig;
  const double scale = width_px / 1280.0;
  rig.camera.width_px = width_px;
  rig.camera.height_px = height_px;
  rig.camera.fx_px = rig.camera.fy_px = 1000.0 * scale;
  rig.camera.cx_px = 0.5 * width_px + 0.7 * scale;
  rig.camera.cy_px = 0.5 * height_px - 1.3 * scale;
  rig.camera.k1 = -0.08;
  rig.camera.k2 = 0.02;
  rig.camera.p1 = 0.0004;
  rig.camera.p2 = -0.0003;
  rig.camera.k3 = 0;
  rig.mirror_in_world.normal = Eigen::Vector3d(-1, 0, -1).normalized();
  rig.mirror_in_world.offset_mm = rig.mirror_in_world.normal.dot(Eigen::Vector3d(190, 0, 470));
  rig.front = {0, 0, width_px / 2, height_px};
  rig.profile = {width_px / 2, 0, width_px - width_px / 2, height_px};
  return rig;
}

calib::Rigid3 DefaultWorldFromHead() {
  // Head x (anterior) -> world -z, head y (speaker's left) -> world +x, head z (up) -> -y.
  Eigen::Matrix3d r0;
  r0.col(0) = Eigen::Vector3d(0, 0, -1);
  r0.col(1) = Eigen::Vector3d(1, 0, 0);
  r0.col(2) = Eigen::Vector3d(0, -1, 0);
  calib::Rigid3 t;
  t.rotation = RotY(-20 * kDeg) * r0;  // turned toward the mirror
  t.translation = Eigen::Vector3d(-125, -10, 470);
  return t;
}

void DrawBead(cv::Mat& bgr, const Eigen::Vector2d& c, double r, const cv::Vec3b& colour,
              const Eigen::Vector3d& light, int ss) {
  ARTIFACE_CHECK(bgr.type() == CV_8UC3 && r > 0 && ss >= 1);
  const int u0 = std::max(0, static_cast<int>(std::floor(c.x() - r - 1)));
  const int u1 = std::min(bgr.cols - 1, static_cast<int>(std::ceil(c.x() + r + 1)));
  const int v0 = std::max(0, static_cast<int>(std::floor(c.y() - r - 1)));
  const int v1 = std::min(bgr.rows - 1, static_cast<int>(std::ceil(c.y() + r + 1)));
  const Eigen::Vector3d to_view(0, 0, -1);
  const Eigen::Vector3d half = (light + to_view).normalized();
  const double r2 = r * r;
  const double inv_n = 1.0 / (ss * ss);
  for (int v = v0; v <= v1; ++v) {
    cv::Vec3b* row = bgr.ptr<cv::Vec3b>(v);
    for (int u = u0; u <= u1; ++u) {
      double cover = 0;
      double acc[3] = {0, 0, 0};
      for (int j = 0; j < ss; ++j) {
        const double dy = v - 0.5 + (j + 0.5) / ss - c.y();
        for (int i = 0; i < ss; ++i) {
          const double dx = u - 0.5 + (i + 0.5) / ss - c.x();
          const double d2 = dx * dx + dy * dy;
          if (d2 >= r2) continue;
          const Eigen::Vector3d n(dx / r, dy / r, -std::sqrt(1 - d2 / r2));
          const double diffuse = std::max(0.0, n.dot(light));
          double spec = std::max(0.0, n.dot(half));  // ^32 by squaring
          spec *= spec;
          spec *= spec;
          spec *= spec;
          spec *= spec;
          spec *= spec;
          const double shade = 0.3 + 0.7 * diffuse;
          for (int k = 0; k < 3; ++k) acc[k] += colour[k] * shade + 200 * spec;
          cover += 1;
        }
      }
      if (cover == 0) continue;
      const double a = cover * inv_n;
      for (int k = 0; k < 3; ++k) {
        const double fg = acc[k] / cover;
        row[u][k] = cv::saturate_cast<uchar>((1 - a) * row[u][k] + a * fg);
      }
    }
  }
}

Eigen::Vector3d SceneRenderer::LightInView(calib::View view) const {
  return (rig_.CamFromWorld(view).leftCols<3>() * light_in_world_).normalized();
}

SceneRenderer::SceneRenderer(calib::MirrorRig rig, BeadLayout layout, SceneOptions options)
    : rig_(std::move(rig)),
      layout_(std::move(layout)),
      options_(std::move(options)),
      rest_world_from_head_(DefaultWorldFromHead()),
      warp_(rig_.camera),
      noise_(rig_.camera.height_px, rig_.camera.width_px, 3, options_.effects.noise_sigma_grey,
             options_.seed ^ 0x5EED5EEDull) {
  light_in_world_ = Eigen::Vector3d(-0.35, -0.55, -1).normalized();
  camera_centre_[0] = rig_.cam_from_world.Inverse().translation;
  camera_centre_[1] = rig_.mirror_in_world.Reflect(camera_centre_[0]);
  for (const Occlusion& o : options_.occlusions) {
    bool known = false;
    for (const auto* group : {&layout_.skin, &layout_.references, &layout_.splint})
      for (const auto& m : *group) known |= m.name == o.marker;
    if (!known) throw InputError("occlusion: unknown marker '" + o.marker + "'");
  }
  RenderStaticHead();
}

std::optional<Eigen::Vector2d> SceneRenderer::ProjectIdeal(calib::View view,
                                                           const Eigen::Vector3d& world) const {
  const Eigen::Vector3d p = rig_.CamFromWorld(view) * world.homogeneous();
  if (p.z() <= 1e-9) return std::nullopt;
  return Eigen::Vector2d(rig_.camera.fx_px * p.x() / p.z() + rig_.camera.cx_px,
                         rig_.camera.fy_px * p.y() / p.z() + rig_.camera.cy_px);
}

void SceneRenderer::RenderStaticHead() {
  const calib::Intrinsics& k = rig_.camera;
  static_head_.create(k.height_px, k.width_px, CV_8UC3);
  RenderHead(static_head_, nullptr, cv::Rect(0, 0, k.width_px, k.height_px));
  // The part of each view the jaw can change (a box around the lower face, at rest).
  for (int v = 0; v < 2; ++v) {
    const auto view = static_cast<calib::View>(v);
    double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner(c & 1 ? 45 : -100, c & 2 ? 70 : -70, c & 4 ? 5 : -95);
      const auto px = ProjectIdeal(view, rest_world_from_head_ * corner);
      if (!px) continue;
      u0 = std::min(u0, px->x());
      v0 = std::min(v0, px->y());
      u1 = std::max(u1, px->x());
      v1 = std::max(v1, px->y());
    }
    const calib::ViewRegion& r = rig_.Region(view);
    const cv::Rect region(r.x, r.y, r.width, r.height);
    const cv::Rect box(static_cast<int>(u0) - 8, static_cast<int>(v0) - 8,
                       static_cast<int>(u1 - u0) + 16, static_cast<int>(v1 - v0) + 16);
    jaw_rect_[v] = box & region;
  }
}

std::shared_ptr<const cv::Mat> SceneRenderer::HeadImage(const ArticulationParams& params) const {
  if (!options_.moving_jaw) return nullptr;
  // Buckets of 1.5 degrees of jaw rotation and 1 mm of jaw advance.
  const auto key = std::make_pair(static_cast<int>(std::lround(params.jaw_rotation_deg / 1.5)),
                                  static_cast<int>(std::lround(params.jaw_advance_mm)));
  std::lock_guard lock(cache_mutex_);
  auto it = jaw_cache_.find(key);
  if (it != jaw_cache_.end()) return it->second;
  ArticulationParams q;
  q.jaw_rotation_deg = 1.5 * key.first;
  q.jaw_advance_mm = key.second;
  const Articulation a = Articulate(q, layout_, 4);
  JawMotion jaw;
  jaw.rotation = a.head_from_splint.rotation;
  jaw.translation = a.head_from_splint.translation - jaw.rotation * layout_.incisor_rest_head_mm;
  auto img = std::make_shared<cv::Mat>(static_head_.clone());
  for (const cv::Rect& r : jaw_rect_) RenderHead(*img, &jaw, r);
  jaw_cache_.emplace(key, img);
  return img;
}

void SceneRenderer::RenderHead(cv::Mat& image, const JawMotion* jaw, const cv::Rect& rect) const {
  const calib::Intrinsics& k = rig_.camera;
  const calib::Rigid3 head_from_world = rest_world_from_head_.Inverse();
  const Eigen::Matrix3d world_from_cam = rig_.cam_from_world.rotation.transpose();
  const Eigen::Matrix3d mirror = rig_.mirror_in_world.ReflectionLinear();
  const Eigen::Vector3d light_head = head_from_world.rotation * light_in_world_;
  const cv::Vec3d skin(options_.skin_bgr[0], options_.skin_bgr[1], options_.skin_bgr[2]);
  const Eigen::Vector3d bound_centre(-60, 0, -10);
  const double bound_radius = 190;
  cv::parallel_for_(cv::Range(rect.y, rect.y + rect.height), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      cv::Vec3b* out = image.ptr<cv::Vec3b>(v);
      for (int u = rect.x; u < rect.x + rect.width; ++u) {
        const bool profile = rig_.profile.Contains(Eigen::Vector2d(u, v));
        Eigen::Vector3d d_world =
            world_from_cam * Eigen::Vector3d((u - k.cx_px) / k.fx_px, (v - k.cy_px) / k.fy_px, 1);
        Eigen::Vector3d o_world = camera_centre_[0];
        if (profile) {
          d_world = mirror * d_world;
          o_world = camera_centre_[1];
        }
        const Eigen::Vector3d o = head_from_world * o_world;
        const Eigen::Vector3d d = (head_from_world.rotation * d_world).normalized();
        // Background: a dim vertical gradient.
        const double g = 38 + 14.0 * v / k.height_px;
        cv::Vec3d colour(g + 6, g + 2, g);
        // Bounding sphere, then sphere tracing.
        const Eigen::Vector3d oc = o - bound_centre;
        const double b = oc.dot(d);
        const double disc = b * b - (oc.squaredNorm() - bound_radius * bound_radius);
        if (disc > 0) {
          const double t0 = std::max(0.0, -b - std::sqrt(disc));
          const double t1 = -b + std::sqrt(disc);
          const auto hit = RayCastHead(o + t0 * d, d, t1 - t0, jaw);
          if (hit) {
            const Eigen::Vector3d p = o + (t0 + *hit) * d;
            if (p.z() > -170) {
              const Eigen::Vector3d n = HeadNormal(p, jaw);
              const double lambert = std::max(0.0, n.dot(light_head));
              const double spec = std::pow(std::max(0.0, n.dot((light_head - d).normalized())), 12);
              const double albedo = SkinAlbedo(p, jaw);
              colour = skin * (albedo * (0.28 + 0.72 * lambert)) + cv::Vec3d(1, 1, 1) * (18 * spec);
            }
          }
        }
        if (profile) colour *= 0.92;  // mirror reflectance
        out[u] = cv::Vec3b(cv::saturate_cast<uchar>(colour[0]), cv::saturate_cast<uchar>(colour[1]),
                           cv::saturate_cast<uchar>(colour[2]));
      }
    }
  });
}

calib::Rigid3 SceneRenderer::WorldFromHead(int64_t frame) const {
  const double t = 2 * std::numbers::pi * static_cast<double>(frame) /
                   std::max(1.0, options_.head_motion_period_frames);
  Eigen::Vector3d rot, trans;
  for (int k = 0; k < 3; ++k) {
    // Two incommensurate sinusoids per axis.
    const double a = 0.7 * std::sin(t + Phase(options_.seed, k)) +
                     0.3 * std::sin(2.31 * t + Phase(options_.seed, k + 3));
    const double b = 0.7 * std::sin(1.13 * t + Phase(options_.seed, k + 6)) +
                     0.3 * std::sin(2.77 * t + Phase(options_.seed, k + 9));
    rot(k) = options_.head_motion_deg * kDeg * a;
    trans(k) = options_.head_motion_mm * b;
  }
  calib::Rigid3 motion;
  motion.rotation = SmallRotation(rot);
  motion.translation = trans;
  return rest_world_from_head_ * motion;
}

FrameTruth SceneRenderer::Truth(int64_t frame, const FrameArticulation& articulation) const {
  FrameTruth truth;
  truth.frame = frame;
  truth.articulation = articulation;
  truth.world_from_head = WorldFromHead(frame);
  truth.lighting_gain = options_.effects.lighting_gain *
                        LightingDriftGain(frame, options_.effects.lighting_drift_amplitude,
                                          options_.effects.lighting_drift_period_frames);
  const Articulation a = Articulate(articulation.params, layout_);
  truth.measures = a.measures;
  const calib::Rigid3& w_h = truth.world_from_head;
  const calib::Rigid3 h_w = w_h.Inverse();
  const double bead_r = 0.5 * layout_.bead_diameter_mm;

  // `rest_head`: where the marker sits on the (static) skin, for the facing and head-occlusion
  // tests; the skin moves with the bead, so these are judged at rest.
  auto add = [&](const std::string& name, const Eigen::Vector3d& head,
                 const Eigen::Vector3d* normal_head, const Eigen::Vector3d* rest_head, bool drawn) {
    PointTruth p;
    p.name = name;
    p.head_mm = head;
    p.world_mm = w_h * head;
    p.drawn = drawn;
    bool lost = false;
    std::array<bool, 2> hidden{false, false};
    for (const Occlusion& o : options_.occlusions) {
      if (o.marker != name) continue;
      if (o.lost && frame >= o.first_frame) lost = true;
      if (!o.lost && frame >= o.first_frame && frame <= o.last_frame) {
        for (int v = 0; v < 2; ++v)
          if (!o.view || static_cast<int>(*o.view) == v) hidden[v] = true;
      }
    }
    p.lost = lost;
    for (int v = 0; v < 2; ++v) {
      const auto view = static_cast<calib::View>(v);
      const auto px = calib::Project(rig_, view, p.world_mm);
      if (!px) continue;
      p.projects[v] = true;
      p.image_px[v] = *px;
      if (drawn)
        p.radius_px[v] =
            rig_.camera.fx_px * bead_r / (rig_.CamFromWorld(view) * p.world_mm.homogeneous()).z();
      bool vis = rig_.Region(view).Contains(*px) && !lost && !hidden[v];
      const Eigen::Vector3d to_cam_head = h_w.rotation * (camera_centre_[v] - p.world_mm);
      const double dist = to_cam_head.norm();
      const Eigen::Vector3d dir = to_cam_head / dist;
      if (vis && normal_head != nullptr) vis = normal_head->dot(dir) > 0.05;
      if (vis && drawn) {
        // Hidden by the head (sphere tracing from just outside the bead toward the camera).
        const Eigen::Vector3d from = rest_head != nullptr ? *rest_head : head;
        vis = !RayCastHead(from + 1.05 * bead_r * dir, dir, 400).has_value();
      }
      if (vis && name.rfind("lip", 0) == 0 && view == calib::View::kProfile) {
        vis = head.y() >= -0.5;  // the far half of the lips is behind the near half
      }
      if (name == "incisor") vis = false;  // inside the mouth
      p.visible[v] = vis;
    }
    truth.points.push_back(std::move(p));
  };
  add("incisor", a.incisor, nullptr, nullptr, false);
  for (int i = 0; i < 30; ++i) add(LipName(i), a.lips[i], nullptr, nullptr, false);
  // Skin normals move with the skin; the displacement is small, the rest normal is used.
  for (size_t i = 0; i < a.skin.size(); ++i) {
    add(layout_.skin[i].name, a.skin[i], &layout_.skin[i].normal_head,
        &layout_.skin[i].rest_head_mm, true);
  }
  for (size_t i = 0; i < a.references.size(); ++i) {
    add(layout_.references[i].name, a.references[i], &layout_.references[i].normal_head,
        &layout_.references[i].rest_head_mm, true);
  }
  for (size_t i = 0; i < a.splint.size(); ++i)
    add(layout_.splint[i].name, a.splint[i], nullptr, nullptr, true);
  // A hidden bead's occluder (the disc Render draws over it) hides whatever else it covers in
  // that view: a point whose image centre lies under the disc.
  for (const Occlusion& o : options_.occlusions) {
    if (o.lost || frame < o.first_frame || frame > o.last_frame) continue;
    const auto under = std::find_if(truth.points.begin(), truth.points.end(),
                                    [&](const PointTruth& p) { return p.name == o.marker; });
    if (under == truth.points.end()) continue;
    for (int v = 0; v < 2; ++v) {
      if ((o.view && static_cast<int>(*o.view) != v) || !under->projects[v]) continue;
      for (PointTruth& p : truth.points) {
        if (!p.projects[v]) continue;
        const double d = (p.image_px[v] - under->image_px[v]).norm();
        if (d < kOccluderRadiusPx) p.visible[v] = false;
        if (p.drawn) {
          p.covered[v] =
              std::max(p.covered[v], DiscOverlapShare(p.radius_px[v], kOccluderRadiusPx, d));
        }
      }
    }
  }
  return truth;
}

FrameTruth SceneRenderer::Render(int64_t frame, const FrameArticulation& articulation,
                                 cv::Mat& bgr) const {
  FrameTruth truth = Truth(frame, articulation);
  const calib::Intrinsics& k = rig_.camera;
  const calib::Rigid3& w_h = truth.world_from_head;
  cv::Mat ideal(k.height_px, k.width_px, CV_8UC3);
  const std::shared_ptr<const cv::Mat> head_image = HeadImage(articulation.params);
  const cv::Mat& head = head_image ? *head_image : static_head_;

  // 1. The head (at rest, or with the jaw of this frame's bucket), moved by a per-view affine
  // approximation of the head motion (the skin texture is a backdrop; the measured features below
  // are drawn exactly).
  static const Eigen::Vector3d kAnchors[] = {{10, 0, 30},  {0, 40, 0},  {-20, 60, 40},
                                             {0, 20, -45}, {5, 10, 70}, {-40, 65, -20}};
  for (int v = 0; v < 2; ++v) {
    const auto view = static_cast<calib::View>(v);
    std::vector<Eigen::Vector2d> src, dst;
    for (const auto& h : kAnchors) {
      const auto s = ProjectIdeal(view, rest_world_from_head_ * h);
      const auto d = ProjectIdeal(view, w_h * h);
      if (s && d) {
        src.push_back(*s);
        dst.push_back(*d);
      }
    }
    const calib::ViewRegion& r = rig_.Region(view);
    const cv::Rect roi(r.x, r.y, r.width, r.height);
    cv::Mat m = FitAffine(src, dst);
    // In ROI coordinates: x_roi = x - offset on both sides.
    const double ox = r.x, oy = r.y;
    m.at<double>(0, 2) += m.at<double>(0, 0) * ox + m.at<double>(0, 1) * oy - ox;
    m.at<double>(1, 2) += m.at<double>(1, 0) * ox + m.at<double>(1, 1) * oy - oy;
    cv::Mat out_roi = ideal(roi);
    cv::warpAffine(head(roi), out_roi, m, roi.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  }

  // 2. Lips (blue surface, dark opening) and the splint's frame, in the ideal image.
  const Articulation a = Articulate(articulation.params, layout_);
  constexpr int kShift = 4;
  const cv::Scalar lip_colour(190, 84, 34), mouth_colour(32, 18, 24), splint_colour(85, 88, 92);
  const int n = static_cast<int>(a.outer_outline.size()) / 2;
  for (int v = 0; v < 2; ++v) {
    const auto view = static_cast<calib::View>(v);
    const calib::ViewRegion& r = rig_.Region(view);
    cv::Mat region = ideal(cv::Rect(r.x, r.y, r.width, r.height));
    auto project_all = [&](const std::vector<Eigen::Vector3d>& loop, bool near_half) {
      std::vector<Eigen::Vector2d> pts;
      auto push = [&](const Eigen::Vector3d& h) {
        const auto p = ProjectIdeal(view, w_h * h);
        if (p) pts.push_back(*p - Eigen::Vector2d(r.x, r.y));
      };
      if (!near_half) {
        for (const auto& h : loop) push(h);
      } else {  // y >= 0: upper from the midline to the corner, lower back to the midline
        for (int i = n / 2; i < n; ++i) push(loop[i]);
        for (int i = 0; i <= n / 2; ++i) push(loop[n + i]);
      }
      return pts;
    };
    const bool near_half = view == calib::View::kProfile;
    const auto outer = project_all(a.outer_outline, near_half);
    const auto inner = project_all(a.inner_outline, near_half);
    FillPolygonCoverage(region, outer, lip_colour);
    if (truth.measures.lip_hei > 0) FillPolygonCoverage(region, inner, mouth_colour);
    // Splint frame: bars between the markers.
    const double depth = (rig_.CamFromWorld(view) * (w_h * a.splint[0]).homogeneous()).z();
    const int thick =
        std::max(1, static_cast<int>(std::lround(k.fx_px * layout_.splint_arm_width_mm / depth)));
    for (const auto& arm : layout_.splint_arms) {
      const auto p0 = ProjectIdeal(view, w_h * a.splint.at(static_cast<size_t>(arm[0])));
      const auto p1 = ProjectIdeal(view, w_h * a.splint.at(static_cast<size_t>(arm[1])));
      if (!p0 || !p1) continue;
      const auto ends =
          ToFixedPoint({*p0 - Eigen::Vector2d(r.x, r.y), *p1 - Eigen::Vector2d(r.x, r.y)}, kShift);
      cv::line(region, ends[0], ends[1], splint_colour, thick, cv::LINE_AA, kShift);
    }
  }

  // 3. Lens distortion.
  warp_.Apply(ideal, bgr);

  // 4. Beads at their exact distorted projections.
  const cv::Vec3b bead_colour(static_cast<uchar>(layout_.bead_bgr[0]),
                              static_cast<uchar>(layout_.bead_bgr[1]),
                              static_cast<uchar>(layout_.bead_bgr[2]));
  const cv::Vec3b splint_bead(static_cast<uchar>(layout_.splint_bead_bgr[0]),
                              static_cast<uchar>(layout_.splint_bead_bgr[1]),
                              static_cast<uchar>(layout_.splint_bead_bgr[2]));
  for (const PointTruth& p : truth.points) {
    if (!p.drawn) continue;
    for (int v = 0; v < 2; ++v) {
      if (!p.visible[v]) continue;
      const auto view = static_cast<calib::View>(v);
      const Eigen::Matrix<double, 3, 4> cfw = rig_.CamFromWorld(view);
      const Eigen::Vector3d light = (cfw.leftCols<3>() * light_in_world_).normalized();
      const bool on_splint = p.name.rfind("splint", 0) == 0;
      DrawBead(bgr, p.image_px[v], p.radius_px[v], on_splint ? splint_bead : bead_colour, light,
               options_.bead_supersample);
    }
  }
  // Hidden (not lost) beads: draw the occluder, a grey disc over where the bead is.
  for (const Occlusion& o : options_.occlusions) {
    if (o.lost || frame < o.first_frame || frame > o.last_frame) continue;
    for (const PointTruth& p : truth.points) {
      if (p.name != o.marker) continue;
      for (int v = 0; v < 2; ++v) {
        if (o.view && static_cast<int>(*o.view) != v) continue;
        if (!p.projects[v]) continue;
        const cv::Point c(cvRound(p.image_px[v].x() * 16), cvRound(p.image_px[v].y() * 16));
        cv::circle(bgr, c, cvRound(16 * kOccluderRadiusPx), cv::Scalar(70, 75, 80), cv::FILLED,
                   cv::LINE_AA, 4);
      }
    }
  }

  // 5. Lighting, blur, noise.
  ApplySensorEffects(bgr, options_.effects, frame,
                     options_.seed * 0x100000001B3ull + static_cast<uint64_t>(frame), &noise_);
  return truth;
}

}  // namespace artiface::synth
