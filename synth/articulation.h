// The ground-truth articulation generator: a small set of articulatory parameters (jaw
// rotation and advance, lip protrusion, opening and vertical motion, larynx) mapped to the
// head-frame positions of the lower incisor, the 30 lip control points, the 32 skin beads,
// the head-reference and splint markers, and the measures of docs/geometry.md; and the
// reference corpus of 34 sustained articulations as takes with onset, plateau and offset.
// Everything is deterministic from a seed.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calib/camera.h"

namespace artiface::synth {

/// The generator's parameters. Absolute values (not centred); see ParameterStdDevs() for
/// their spread over the corpus.
struct ArticulationParams {
  double jaw_rotation_deg = 4;   // opening about the condyle axis; 0 = teeth in occlusion
  double jaw_advance_mm = 0;     // forward translation of the jaw
  double lip_protrusion_mm = 0;  // forward motion of both lips (rounding); negative = spread
  double lip_opening_mm = 0;     // opening beyond what the jaw gives; negative compresses
  double lip_vertical_mm = 0;    // upward motion of the upper lip
  double larynx_mm = 0;          // larynx height (moves the throat skin)

  static constexpr int kCount = 6;
  std::array<double, kCount> AsArray() const;
  static ArticulationParams FromArray(const std::array<double, kCount>& a);
  static const std::array<const char*, kCount>& Names();
};

/// The measures of docs/geometry.md, in mm.
struct Measures {
  double jaw_hei = 0, jaw_adv = 0, pro_top = 0, lip_hei = 0, lip_top = 0, lip_wid = 0;
  static const std::array<const char*, 6>& Names();  // JawHei, JawAdv, ProTop, LipHei, ...
  std::array<double, 6> AsArray() const;
};

/// A marker of the bead layout, at rest, in the head frame.
struct LayoutMarker {
  std::string name;
  Eigen::Vector3d rest_head_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_head = Eigen::Vector3d::UnitX();  // skin normal at rest
  // How the skin beads move: the fraction of the jaw's displacement, of the lips'
  // displacement and of the larynx motion they follow (0 for references).
  double jaw_weight = 0, lip_weight = 0, larynx_weight = 0;
};

/// The station's bead layout: 32 skin beads, 3 head references, the splint markers (given in
/// the splint frame, whose origin is the lower-incisor tip at rest) and bead appearance.
struct BeadLayout {
  std::vector<LayoutMarker> skin;        // skin01..skin32
  std::vector<LayoutMarker> references;  // ref1..ref3 (head frame)
  std::vector<LayoutMarker> splint;      // splint1..splint3 (splint frame)
  Eigen::Vector3d incisor_in_splint_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d incisor_rest_head_mm{-1.5, 0, -2.0};
  double bead_diameter_mm = 3.0;
  std::array<int, 3> bead_bgr{235, 235, 240};        // white plastic beads
  std::array<int, 3> splint_bead_bgr{40, 200, 240};  // yellow markers on the splint
  /// The splint's frame: straight arms (bars) joining pairs of splint markers (indices into
  /// `splint`), of this width; the markers sit on them.
  std::vector<std::array<int, 2>> splint_arms{{0, 1}, {0, 2}};
  double splint_arm_width_mm = 1.6;
};

/// The default layout: 32 skin beads on the midline-left of the face where both views see
/// them, references on the left forehead, the left flank of the nose and the left cheekbone
/// (all seen in both views), three splint markers in front of the chin.
BeadLayout DefaultBeadLayout();

/// Writes / reads the layout as JSON. Reading throws InputError naming the file and field.
std::string BeadLayoutToJson(const BeadLayout& layout);
BeadLayout BeadLayoutFromJson(const std::string& json, const std::string& file_name);

/// The articulated head-frame geometry of one frame.
struct Articulation {
  ArticulationParams params;
  calib::Rigid3 head_from_splint;  // the jaw (splint) pose
  Eigen::Vector3d incisor = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, 30> lips;  // lip01..lip30
  std::vector<Eigen::Vector3d> skin;     // skin01..skin32
  std::vector<Eigen::Vector3d> references;
  std::vector<Eigen::Vector3d> splint;
  Measures measures;
  // Dense closed outlines for rendering, head frame: the outer contour (corner, upper outer
  // right to left, corner, lower outer left to right) and the inner contour, same order.
  std::vector<Eigen::Vector3d> outer_outline, inner_outline;
};

/// Computes the geometry for `params` with `layout`. `outline_samples` per half-contour.
Articulation Articulate(const ArticulationParams& params, const BeadLayout& layout,
                        int outline_samples = 96);

/// The measures of docs/geometry.md from head-frame points (incisor and lip01..lip30).
Measures ComputeMeasures(const Eigen::Vector3d& incisor,
                         const std::array<Eigen::Vector3d, 30>& lips);

/// The rigid transform (det +1) best mapping `from` onto `to` in least squares (Kabsch);
/// at least three non-collinear points. E.g. world_from_head from the references.
calib::Rigid3 RigidFromPoints(const std::vector<Eigen::Vector3d>& from,
                              const std::vector<Eigen::Vector3d>& to);

/// Name of point `i` (0-based) of each group: "lip01", "skin07", "ref2", "splint3".
std::string LipName(int i);
std::string SkinName(int i);

/// One item of the reference corpus.
struct CorpusItem {
  std::string id;   // ASCII: vowels i e E a O o u y 2 9 (X-SAMPA); VCV items apa, ipi, ...
  std::string ipa;  // e.g. "ɛ", "aʃa"
  ArticulationParams target;
};

/// The 34 items: 10 French oral vowels and [p t k f s ʃ R l] in [a i u] contexts.
const std::vector<CorpusItem>& ReferenceCorpus();
/// The item with this id; throws InputError naming the id (and listing valid ones) if unknown.
const CorpusItem& FindCorpusItem(const std::string& id);

/// Standard deviation of each parameter over the corpus targets (the generator's variance
/// structure; docs/synth.md lists it).
std::array<double, ArticulationParams::kCount> ParameterStdDevs();

/// The rest (neutral, lips closed relaxed) posture, start and end of every take.
ArticulationParams NeutralParams();

/// One frame of a generated session.
struct FrameArticulation {
  int item_index = 0;  // index into the session's item list
  std::string item;    // corpus id
  std::string phase;   // "onset", "plateau", "offset"
  int frame_in_item = 0;
  ArticulationParams params;
};

/// A session: each item is a take of `frames_per_item` frames (onset = first quarter,
/// neutral to target with a smooth ramp; plateau = middle half, target plus a small
/// per-take offset and tremor; offset = last quarter, back to neutral). The per-take target
/// offset (0.08 of each parameter's corpus spread) and the tremor (0.02) come from `seed`.
std::vector<FrameArticulation> GenerateSession(const std::vector<std::string>& items,
                                               int frames_per_item, uint64_t seed);

}  // namespace artiface::synth
