#include "model/recipe.h"

namespace artiface::model {

std::string PointRef::Describe() const {
  if (!name.empty()) return name;
  return "the point of " + group + " whose mean " + std::string(1, "xyz"[axis < 0 ? 0 : axis]) +
         " is closest to " + std::to_string(value);
}

std::string StepSpec::Describe() const {
  std::string names;
  for (const std::string& p : params) names += (names.empty() ? "" : ", ") + p;
  return std::string(StepKindName(kind)) + " step (" + names + ")";
}

int Recipe::num_params() const {
  int q = 0;
  for (const StepSpec& s : steps) q += static_cast<int>(s.params.size());
  return q;
}

const char* StepKindName(StepSpec::Kind kind) {
  switch (kind) {
    case StepSpec::Kind::kPca: return "pca";
    case StepSpec::Kind::kMeasure: return "measure";
    case StepSpec::Kind::kCoordinate: return "coordinate";
    case StepSpec::Kind::kMeanCoordinate: return "mean";
    case StepSpec::Kind::kAngle: return "angle";
  }
  return "?";
}

}  // namespace artiface::model
