// The markers the tracking follows, read from the station's bead-layout file
// ("artiface-bead-layout", see docs/geometry.md): 32 skin beads and 3 head references with
// their rest positions in the head frame, the splint markers and the lower-incisor tip in the
// splint frame, and the beads' colours and diameter.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace artiface::tracking {

enum class MarkerKind { kSkin = 0, kReference = 1, kSplint = 2 };

struct MarkerSpec {
  std::string name;
  MarkerKind kind = MarkerKind::kSkin;
  /// Rest position: head frame (skin, references) or splint frame (splint), mm.
  Eigen::Vector3d rest_mm = Eigen::Vector3d::Zero();
  /// Skin normal at rest (head frame; splint frame for splint markers).
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
  cv::Vec3d colour_bgr{235, 235, 240};
};

struct TrackingLayout {
  std::vector<MarkerSpec> markers;  // skin, then references, then splint
  Eigen::Vector3d incisor_in_splint_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d incisor_rest_head_mm = Eigen::Vector3d::Zero();
  double bead_diameter_mm = 3.0;
  /// The splint's frame: arms joining pairs of splint markers (indices into `markers`), of
  /// this width. Next to a splint marker its arms lie over the background, and the bead's
  /// measure models them (BeadPrior::bars). Optional in the file.
  std::vector<std::array<int, 2>> splint_arms;
  double splint_arm_width_mm = 0;

  /// Indices into `markers` of one kind, in file order.
  std::vector<int> IndicesOf(MarkerKind kind) const;
  /// The index of the marker called `name`, or -1.
  int IndexOf(const std::string& name) const;
};

/// Parses a bead-layout file's text. Throws InputError naming `file_name` and the field or
/// marker at fault; requires exactly 3 references and at least 3 splint markers.
TrackingLayout TrackingLayoutFromJson(const std::string& text, const std::string& file_name);
/// Reads a bead-layout file.
TrackingLayout ReadTrackingLayout(const std::string& path);

}  // namespace artiface::tracking
