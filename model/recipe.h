// A recipe: the ordered steps of a guided analysis. Each step defines one or more control
// parameters; after each parameter the residual is regressed on it and the prediction is
// removed (docs/modelling.md describes the method and docs/formats.md the JSON form).
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace artiface::model {

enum class Source { kResidual, kOriginal };
enum class Scaling { kNone, kUnitVariance };

/// How a group of points is defined, resolved against a table's point names.
struct GroupSpec {
  std::string name;
  std::vector<std::string> points;  ///< explicit point names
  std::string prefix;               ///< every point whose name starts with this
  std::vector<int> indices;         ///< 0-based indices into the table's points
  bool all = false;                 ///< every point
};

/// A reference to one point: by name (or a one-point group), or chosen at build time as
/// the point of `group` whose mean along `axis` is closest to `value`.
struct PointRef {
  std::string name;
  std::string group;
  int axis = -1;
  double value = 0;
  std::string Describe() const;
};

struct StepSpec {
  enum class Kind { kPca, kMeasure, kCoordinate, kMeanCoordinate, kAngle };
  Kind kind = Kind::kPca;
  std::vector<std::string> params;  ///< the parameter names this step defines
  Scaling scaling = Scaling::kUnitVariance;
  std::string target;               ///< group whose coordinates are regressed; empty: all

  // kPca
  std::string group;
  std::vector<int> axes;            ///< axes of the group used (empty: all)
  Source source = Source::kResidual;
  std::vector<int> components;      ///< 1-based component numbers, one per param

  // kMeasure
  std::string column;
  std::vector<std::string> decorrelate;  ///< earlier parameters regressed out of the measure

  // kCoordinate (points[0], axis), kMeanCoordinate (all points, axis),
  // kAngle (points[0] -> points[1], atan2 of plane_axes[1] over plane_axes[0], radians)
  std::vector<PointRef> points;
  int axis = 0;
  int plane_axes[2] = {0, 1};

  std::string Describe() const;     ///< "step 3 (lip1, lip2, lip3)"
};

struct Recipe {
  std::string name;
  std::string description;
  std::string source_name;          ///< file the recipe came from, for messages
  std::vector<GroupSpec> groups;
  std::string focus;                ///< group the figures are computed on; empty: all points
  std::vector<StepSpec> steps;

  int num_params() const;
};

const char* StepKindName(StepSpec::Kind kind);

}  // namespace artiface::model
