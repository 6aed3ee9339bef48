#include "synth/articulation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <Eigen/SVD>
#include <nlohmann/json.hpp>

#include "synth/head_model.h"
#include "util/error.h"

namespace artiface::synth {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
const Eigen::Vector3d kCondyle(-80, 0, 22);  // jaw rotation axis (parallel to y), head frame

double SmoothStep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// Portable standard normal from a 64-bit engine (Box-Muller), so sessions are identical
// with any standard library.
double Normal(std::mt19937_64& rng) {
  const double u1 = (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53;
  const double u2 = (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53;
  return std::sqrt(-2 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
}

calib::Rigid3 JawPose(const ArticulationParams& p, const Eigen::Vector3d& incisor_rest) {
  const double th = p.jaw_rotation_deg * kDegToRad;
  const double c = std::cos(th), s = std::sin(th);
  calib::Rigid3 head_from_splint;
  head_from_splint.rotation << c, 0, s, 0, 1, 0, -s, 0, c;
  head_from_splint.translation = head_from_splint.rotation * (incisor_rest - kCondyle) + kCondyle +
                                 Eigen::Vector3d(p.jaw_advance_mm, 0, 0);
  return head_from_splint;
}

struct LipShape {
  double half_width, x_corner, z_corner;
  double x_uo, z_uo, x_ui, z_ui, x_li, z_li, x_lo, z_lo;
};

// Contour point at s in [-1, 1] (y = s * half_width) between the corner and a midline point.
Eigen::Vector3d ContourPoint(const LipShape& l, double s, double x_mid, double z_mid,
                             double z_exponent) {
  const double w = std::max(0.0, 1 - s * s);
  return {l.x_corner + (x_mid - l.x_corner) * std::sqrt(w), s * l.half_width,
          l.z_corner + (z_mid - l.z_corner) * std::pow(w, z_exponent)};
}

LayoutMarker SkinMarker(const std::string& name, double y, double z, double bead_radius) {
  const auto surface = SkinPointAtFront(y, z);
  ARTIFACE_CHECK_MSG(surface.has_value(), name);
  LayoutMarker m;
  m.name = name;
  m.normal_head = HeadNormal(*surface);
  m.rest_head_mm = *surface + bead_radius * m.normal_head;
  return m;
}

Eigen::Vector3d ReadVec(const nlohmann::json& j, const std::string& file, const std::string& key) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3) {
    throw InputError(file + ": field '" + key + "' must be an array of 3 numbers");
  }
  return {j[key][0].get<double>(), j[key][1].get<double>(), j[key][2].get<double>()};
}

nlohmann::json VecJson(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

std::array<double, ArticulationParams::kCount> ArticulationParams::AsArray() const {
  return {jaw_rotation_deg, jaw_advance_mm,  lip_protrusion_mm,
          lip_opening_mm,   lip_vertical_mm, larynx_mm};
}

ArticulationParams ArticulationParams::FromArray(const std::array<double, kCount>& a) {
  ArticulationParams p;
  p.jaw_rotation_deg = a[0];
  p.jaw_advance_mm = a[1];
  p.lip_protrusion_mm = a[2];
  p.lip_opening_mm = a[3];
  p.lip_vertical_mm = a[4];
  p.larynx_mm = a[5];
  return p;
}

const std::array<const char*, ArticulationParams::kCount>& ArticulationParams::Names() {
  static const std::array<const char*, kCount> names{"jaw_rotation_deg",  "jaw_advance_mm",
                                                     "lip_protrusion_mm", "lip_opening_mm",
                                                     "lip_vertical_mm",   "larynx_mm"};
  return names;
}

const std::array<const char*, 6>& Measures::Names() {
  static const std::array<const char*, 6> names{"JawHei", "JawAdv", "ProTop",
                                                "LipHei", "LipTop", "LipWid"};
  return names;
}

std::array<double, 6> Measures::AsArray() const {
  return {jaw_hei, jaw_adv, pro_top, lip_hei, lip_top, lip_wid};
}

std::string LipName(int i) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "lip%02d", i + 1);
  return buf;
}

std::string SkinName(int i) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "skin%02d", i + 1);
  return buf;
}

BeadLayout DefaultBeadLayout() {
  BeadLayout layout;
  const double r = layout.bead_diameter_mm / 2;
  // Front coordinates (y, z) of the skin beads: the midline-left of the face (y > 0, the side
  // the mirror shows), clear of the lips, the nose and the references.
  static const double kSkinYz[32][2] = {
      {6, -30},  {6, -44}, {6, -58},  {16, 64},  {16, 46},  {16, -28}, {16, -42}, {16, -56},
      {28, 50},  {28, 30}, {28, -28}, {28, -42}, {38, 22},  {38, 6},   {38, -10}, {38, -24},
      {38, -38}, {48, 46}, {48, 14},  {48, -2},  {48, -18}, {48, -32}, {58, 22},  {58, 4},
      {58, -14}, {8, -82}, {12, 90},  {50, 70},  {22, -66}, {40, -52}, {64, 10},  {30, 70}};
  for (int i = 0; i < 32; ++i) {
    LayoutMarker m = SkinMarker(SkinName(i), kSkinYz[i][0], kSkinYz[i][1], r);
    const double y = m.rest_head_mm.y(), z = m.rest_head_mm.z();
    m.jaw_weight = SmoothStep(-5, -32, z) * (1 - 0.6 * SmoothStep(40, 66, std::abs(y))) *
                   (1 - SmoothStep(-70, -85, z));
    m.lip_weight = std::exp(-(y / 32) * (y / 32) - ((z + 3) / 20) * ((z + 3) / 20));
    m.larynx_weight = std::exp(-((z + 82) / 14) * ((z + 82) / 14));
    layout.skin.push_back(m);
  }
  // Head references on skin that does not move with speech, each facing both views (away
  // from the midline, which is the face's outline in the profile view) and spread as wide as
  // the visible half-face allows: lateral forehead, the flank of the nose at the cheek, and
  // the cheekbone. A wide triangle keeps the head frame's error small at the incisor.
  layout.references.push_back(SkinMarker("ref1", 42, 80, r));
  layout.references.push_back(SkinMarker("ref2", 14, 35, r));
  layout.references.push_back(SkinMarker("ref3", 50, 25, r));
  // Splint markers in the splint frame (origin: lower-incisor tip in occlusion): the splint
  // leaves the mouth and bends down in front of the chin, clear of the lips; its arms are
  // spread (about 40 mm) so that the jaw pose is well determined at the incisor, and no
  // marker sits over the dark, low-chroma skin of the left jaw line in the front view or
  // over a chin bead.
  const std::array<Eigen::Vector3d, 3> splint{
      Eigen::Vector3d(30, -8, -26), Eigen::Vector3d(46, -30, -44), Eigen::Vector3d(42, -4, -66)};
  for (int i = 0; i < 3; ++i) {
    LayoutMarker m;
    m.name = "splint" + std::to_string(i + 1);
    m.rest_head_mm = splint[i];
    m.normal_head = Eigen::Vector3d(1, 0.3, 0).normalized();
    layout.splint.push_back(m);
  }
  return layout;
}

std::string BeadLayoutToJson(const BeadLayout& layout) {
  nlohmann::json j;
  j["format"] = "artiface-bead-layout";
  j["version"] = 1;
  j["units"] = "mm";
  j["bead_diameter_mm"] = layout.bead_diameter_mm;
  j["bead_bgr"] = layout.bead_bgr;
  j["splint_bead_bgr"] = layout.splint_bead_bgr;
  j["incisor_rest_head_mm"] = VecJson(layout.incisor_rest_head_mm);
  j["incisor_in_splint_mm"] = VecJson(layout.incisor_in_splint_mm);
  auto group = [](const std::vector<LayoutMarker>& ms) {
    nlohmann::json a = nlohmann::json::array();
    for (const LayoutMarker& m : ms) {
      a.push_back({{"name", m.name},
                   {"rest_mm", VecJson(m.rest_head_mm)},
                   {"normal", VecJson(m.normal_head)},
                   {"jaw_weight", m.jaw_weight},
                   {"lip_weight", m.lip_weight},
                   {"larynx_weight", m.larynx_weight}});
    }
    return a;
  };
  j["skin"] = group(layout.skin);
  j["references"] = group(layout.references);
  j["splint"] = group(layout.splint);
  nlohmann::json arms = nlohmann::json::array();
  for (const auto& arm : layout.splint_arms) {
    arms.push_back({layout.splint.at(static_cast<size_t>(arm[0])).name,
                    layout.splint.at(static_cast<size_t>(arm[1])).name});
  }
  j["splint_arms"] = arms;
  j["splint_arm_width_mm"] = layout.splint_arm_width_mm;
  j["frames"] = {{"skin", "head"}, {"references", "head"}, {"splint", "splint"}};
  return j.dump(2) + "\n";
}

BeadLayout BeadLayoutFromJson(const std::string& text, const std::string& file) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(file + ": not valid JSON: " + e.what());
  }
  if (j.value("format", "") != "artiface-bead-layout") {
    throw InputError(file + ": field 'format' must be \"artiface-bead-layout\"");
  }
  BeadLayout layout;
  try {
    layout.bead_diameter_mm = j.at("bead_diameter_mm").get<double>();
    layout.bead_bgr = j.at("bead_bgr").get<std::array<int, 3>>();
    layout.splint_bead_bgr = j.at("splint_bead_bgr").get<std::array<int, 3>>();
    layout.incisor_rest_head_mm = ReadVec(j, file, "incisor_rest_head_mm");
    layout.incisor_in_splint_mm = ReadVec(j, file, "incisor_in_splint_mm");
    auto group = [&](const char* key, std::vector<LayoutMarker>& out) {
      if (!j.contains(key) || !j[key].is_array()) {
        throw InputError(file + ": field '" + key + "' must be an array");
      }
      for (const auto& e : j[key]) {
        LayoutMarker m;
        m.name = e.at("name").get<std::string>();
        m.rest_head_mm = ReadVec(e, file + " (" + m.name + ")", "rest_mm");
        m.normal_head = ReadVec(e, file + " (" + m.name + ")", "normal").normalized();
        m.jaw_weight = e.value("jaw_weight", 0.0);
        m.lip_weight = e.value("lip_weight", 0.0);
        m.larynx_weight = e.value("larynx_weight", 0.0);
        out.push_back(m);
      }
    };
    group("skin", layout.skin);
    group("references", layout.references);
    group("splint", layout.splint);
    // (Files written before the arms were recorded: the default frame, as they were drawn.)
    layout.splint_arm_width_mm = j.value("splint_arm_width_mm", layout.splint_arm_width_mm);
    if (j.contains("splint_arms")) layout.splint_arms.clear();
    for (const auto& arm : j.value("splint_arms", nlohmann::json::array())) {
      std::array<int, 2> ends{-1, -1};
      for (size_t e = 0; e < 2; ++e) {
        const std::string name = arm.at(e).get<std::string>();
        for (size_t i = 0; i < layout.splint.size(); ++i)
          if (layout.splint[i].name == name) ends[e] = static_cast<int>(i);
        if (ends[e] < 0)
          throw InputError(file + ": field 'splint_arms' names '" + name +
                           "', which is not a splint marker");
      }
      layout.splint_arms.push_back(ends);
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file + ": " + e.what());
  }
  if (layout.bead_diameter_mm <= 0) {
    throw InputError(file + ": field 'bead_diameter_mm' must be positive");
  }
  if (layout.references.size() != 3) {
    throw InputError(file + ": field 'references' must hold exactly 3 markers");
  }
  if (layout.splint.size() < 3) {
    throw InputError(file + ": field 'splint' must hold at least 3 markers");
  }
  return layout;
}

Measures ComputeMeasures(const Eigen::Vector3d& incisor,
                         const std::array<Eigen::Vector3d, 30>& lips) {
  Measures m;
  m.jaw_hei = incisor.z();
  m.jaw_adv = incisor.x();
  m.pro_top = lips[4].x();                  // lip05
  m.lip_hei = lips[19].z() - lips[26].z();  // lip20 - lip27
  m.lip_top = lips[19].z();                 // lip20
  m.lip_wid = lips[8].y() - lips[0].y();    // lip09 - lip01
  return m;
}

Articulation Articulate(const ArticulationParams& p, const BeadLayout& layout,
                        int outline_samples) {
  Articulation a;
  a.params = p;
  a.head_from_splint = JawPose(p, layout.incisor_rest_head_mm);
  a.incisor = a.head_from_splint * layout.incisor_in_splint_mm;
  const Eigen::Vector3d incisor_shift = a.incisor - layout.incisor_rest_head_mm;

  // Lips: midline points, corners and half-width from the parameters and the jaw.
  LipShape l;
  const double prot = p.lip_protrusion_mm;
  l.z_ui = 1.0 + 0.8 * p.lip_vertical_mm;
  l.x_ui = 10.5 + prot;
  const double lower_base = a.incisor.z() + 6.5;
  const double opening = std::max(0.0, l.z_ui - lower_base + p.lip_opening_mm);
  l.z_li = l.z_ui - opening;
  l.x_li = 10.0 + 0.8 * prot + 0.7 * incisor_shift.x();
  l.z_uo = l.z_ui + 7.0 + 0.15 * prot;
  l.x_uo = l.x_ui + 2.5 + 0.2 * prot;
  l.z_lo = l.z_li - 9.0 - 0.1 * prot;
  l.x_lo = l.x_li + 1.5;
  l.half_width = 25.0 - 0.9 * prot + 0.15 * p.jaw_rotation_deg;
  l.z_corner = 0.5 * (l.z_ui + l.z_li) - 1.0;
  l.x_corner = -6.0 + 0.5 * prot;

  static const double kOuter[7] = {-0.75, -0.5, -0.25, 0, 0.25, 0.5, 0.75};
  static const double kInner[7] = {-0.7, -0.45, -0.2, 0, 0.2, 0.45, 0.7};
  a.lips[0] = ContourPoint(l, -1, l.x_uo, l.z_uo, 0.5);
  a.lips[8] = ContourPoint(l, 1, l.x_uo, l.z_uo, 0.5);
  for (int k = 0; k < 7; ++k) {
    a.lips[1 + k] = ContourPoint(l, kOuter[k], l.x_uo, l.z_uo, 0.5);    // lip02..08
    a.lips[9 + k] = ContourPoint(l, -kOuter[k], l.x_lo, l.z_lo, 0.5);   // lip10..16
    a.lips[16 + k] = ContourPoint(l, kInner[k], l.x_ui, l.z_ui, 0.7);   // lip17..23
    a.lips[23 + k] = ContourPoint(l, -kInner[k], l.x_li, l.z_li, 0.7);  // lip24..30
  }
  a.measures = ComputeMeasures(a.incisor, a.lips);

  const int n = std::max(4, outline_samples);
  for (int i = 0; i < n; ++i) {
    const double s = -1 + 2.0 * i / n;
    a.outer_outline.push_back(ContourPoint(l, s, l.x_uo, l.z_uo, 0.5));
    a.inner_outline.push_back(ContourPoint(l, s, l.x_ui, l.z_ui, 0.7));
  }
  for (int i = 0; i < n; ++i) {
    const double s = 1 - 2.0 * i / n;
    a.outer_outline.push_back(ContourPoint(l, s, l.x_lo, l.z_lo, 0.5));
    a.inner_outline.push_back(ContourPoint(l, s, l.x_li, l.z_li, 0.7));
  }

  // Skin beads follow a blend of the jaw, the lips and the larynx.
  const calib::Rigid3 splint_from_rest_head = [&] {
    calib::Rigid3 t;
    t.translation = -layout.incisor_rest_head_mm;
    return t;
  }();
  const calib::Rigid3 jaw_motion = a.head_from_splint * splint_from_rest_head;
  const Eigen::Vector3d lip_motion(0.6 * prot, 0, 0.5 * p.lip_vertical_mm);
  for (const LayoutMarker& m : layout.skin) {
    const Eigen::Vector3d jaw_disp = jaw_motion * m.rest_head_mm - m.rest_head_mm;
    a.skin.push_back(m.rest_head_mm + m.jaw_weight * jaw_disp + m.lip_weight * lip_motion +
                     m.larynx_weight * Eigen::Vector3d(0, 0, p.larynx_mm));
  }
  for (const LayoutMarker& m : layout.references) a.references.push_back(m.rest_head_mm);
  for (const LayoutMarker& m : layout.splint)
    a.splint.push_back(a.head_from_splint * m.rest_head_mm);
  return a;
}

calib::Rigid3 RigidFromPoints(const std::vector<Eigen::Vector3d>& from,
                              const std::vector<Eigen::Vector3d>& to) {
  ARTIFACE_CHECK(from.size() == to.size() && from.size() >= 3);
  Eigen::Vector3d cf = Eigen::Vector3d::Zero(), ct = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) {
    cf += from[i];
    ct += to[i];
  }
  cf /= static_cast<double>(from.size());
  ct /= static_cast<double>(to.size());
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) h += (from[i] - cf) * (to[i] - ct).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) d(2, 2) = -1;
  calib::Rigid3 t;
  t.rotation = svd.matrixV() * d * svd.matrixU().transpose();
  t.translation = ct - t.rotation * cf;
  return t;
}

ArticulationParams NeutralParams() {
  ArticulationParams p;
  p.jaw_rotation_deg = 4;
  p.lip_opening_mm = -2.5;
  return p;
}

const std::vector<CorpusItem>& ReferenceCorpus() {
  static const std::vector<CorpusItem> corpus = [] {
    struct V {
      const char* id;
      const char* ipa;
      double jaw, adv, prot, open, vert, lar;
    };
    // French oral vowels: jaw rotation (deg), jaw advance, protrusion, extra opening, upper-lip
    // vertical, larynx (mm).
    static const V kVowels[10] = {
        {"i", "i", 3, 0.5, -2, 4, 1, 2},       {"e", "e", 5, 0.3, -1.5, 4, 0.5, 1},
        {"E", "ɛ", 8, 0, -1, 4.5, 0, 0},       {"a", "a", 13, -1, 0, 5, -0.5, -1},
        {"O", "ɔ", 10, -0.5, 2.5, 3.5, 0, -2}, {"o", "o", 6, -0.3, 4.5, 1.5, 0.5, -3},
        {"u", "u", 3, 0, 6.5, 0, 1, -4},       {"y", "y", 3, 0.5, 6, 0, 1, -3},
        {"2", "ø", 5, 0, 4.5, 1, 0.5, -2},     {"9", "œ", 8, -0.3, 2.5, 2.5, 0, -1}};
    std::vector<CorpusItem> items;
    for (const V& v : kVowels) {
      ArticulationParams p;
      p.jaw_rotation_deg = v.jaw;
      p.jaw_advance_mm = v.adv;
      p.lip_protrusion_mm = v.prot;
      p.lip_opening_mm = v.open;
      p.lip_vertical_mm = v.vert;
      p.larynx_mm = v.lar;
      items.push_back({v.id, v.ipa, p});
    }
    const char* consonants[8][2] = {{"p", "p"}, {"t", "t"}, {"k", "k"}, {"f", "f"},
                                    {"s", "s"}, {"S", "ʃ"}, {"R", "ʁ"}, {"l", "l"}};
    const char* contexts[3] = {"a", "i", "u"};
    for (const auto& c : consonants) {
      for (const char* ctx : contexts) {
        const ArticulationParams v = [&] {
          for (const CorpusItem& it : items)
            if (it.id == ctx) return it.target;
          return ArticulationParams{};
        }();
        ArticulationParams p = v;
        const std::string cid = c[0];
        if (cid == "p") {
          p.jaw_rotation_deg = std::min(v.jaw_rotation_deg, 4.0);
          p.lip_opening_mm = -6;  // bilabial closure
        } else if (cid == "t") {
          p.jaw_rotation_deg = 2;
          p.lip_opening_mm = v.lip_opening_mm + 1;
        } else if (cid == "k") {
          p.jaw_rotation_deg = 0.7 * v.jaw_rotation_deg + 1;
        } else if (cid == "f") {
          p.jaw_rotation_deg = 2.5;
          p.lip_protrusion_mm = v.lip_protrusion_mm - 1;
          p.lip_opening_mm = 1;
          p.lip_vertical_mm = v.lip_vertical_mm + 1.5;
        } else if (cid == "s") {
          p.jaw_rotation_deg = 1.5;
          p.jaw_advance_mm = v.jaw_advance_mm + 0.8;
          p.lip_protrusion_mm = 0.5 * v.lip_protrusion_mm - 1;
          p.lip_opening_mm = 2.5;
        } else if (cid == "S") {
          p.jaw_rotation_deg = 2;
          p.jaw_advance_mm = v.jaw_advance_mm + 0.5;
          p.lip_protrusion_mm = std::max(v.lip_protrusion_mm, 5.5);
          p.lip_opening_mm = 2.5;
        } else if (cid == "R") {
          p.jaw_rotation_deg = 0.8 * v.jaw_rotation_deg + 1;
          p.larynx_mm = v.larynx_mm - 1;
        } else {  // l
          p.jaw_rotation_deg = 0.6 * v.jaw_rotation_deg + 1.5;
        }
        items.push_back({std::string(ctx) + cid + ctx, std::string(ctx) + c[1] + ctx, p});
      }
    }
    return items;
  }();
  return corpus;
}

const CorpusItem& FindCorpusItem(const std::string& id) {
  for (const CorpusItem& it : ReferenceCorpus())
    if (it.id == id) return it;
  std::string valid;
  for (const CorpusItem& it : ReferenceCorpus()) valid += (valid.empty() ? "" : ",") + it.id;
  throw InputError("unknown corpus item '" + id + "' (valid items: " + valid + ")");
}

std::array<double, ArticulationParams::kCount> ParameterStdDevs() {
  std::array<double, ArticulationParams::kCount> mean{}, sq{};
  const auto& corpus = ReferenceCorpus();
  for (const CorpusItem& it : corpus) {
    const auto a = it.target.AsArray();
    for (int k = 0; k < ArticulationParams::kCount; ++k) mean[k] += a[k];
  }
  for (double& m : mean) m /= static_cast<double>(corpus.size());
  for (const CorpusItem& it : corpus) {
    const auto a = it.target.AsArray();
    for (int k = 0; k < ArticulationParams::kCount; ++k)
      sq[k] += (a[k] - mean[k]) * (a[k] - mean[k]);
  }
  for (double& s : sq) s = std::sqrt(s / static_cast<double>(corpus.size() - 1));
  return sq;
}

std::vector<FrameArticulation> GenerateSession(const std::vector<std::string>& items,
                                               int frames_per_item, uint64_t seed) {
  if (frames_per_item < 3) {
    throw InputError("--frames-per-item must be at least 3 (onset, plateau, offset), got " +
                     std::to_string(frames_per_item));
  }
  std::mt19937_64 rng(seed);
  const auto spread = ParameterStdDevs();
  const auto neutral = NeutralParams().AsArray();
  std::vector<FrameArticulation> frames;
  const int onset = std::max(1, frames_per_item / 4);
  const int offset = std::max(1, frames_per_item / 4);
  const int plateau = frames_per_item - onset - offset;
  for (size_t i = 0; i < items.size(); ++i) {
    const CorpusItem& item = FindCorpusItem(items[i]);
    auto target = item.target.AsArray();
    for (int k = 0; k < ArticulationParams::kCount; ++k)
      target[k] += 0.08 * spread[k] * Normal(rng);
    for (int f = 0; f < frames_per_item; ++f) {
      FrameArticulation fa;
      fa.item_index = static_cast<int>(i);
      fa.item = item.id;
      fa.frame_in_item = f;
      double w;  // weight of the target against neutral
      if (f < onset) {
        fa.phase = "onset";
        w = SmoothStep(0, 1, static_cast<double>(f + 1) / (onset + 1));
      } else if (f < onset + plateau) {
        fa.phase = "plateau";
        w = 1;
      } else {
        fa.phase = "offset";
        w = 1 - SmoothStep(0, 1, static_cast<double>(f - onset - plateau + 1) / (offset + 1));
      }
      std::array<double, ArticulationParams::kCount> a;
      for (int k = 0; k < ArticulationParams::kCount; ++k) {
        a[k] = neutral[k] + w * (target[k] - neutral[k]) + 0.02 * spread[k] * Normal(rng);
      }
      fa.params = ArticulationParams::FromArray(a);
      frames.push_back(fa);
    }
  }
  return frames;
}

}  // namespace artiface::synth
