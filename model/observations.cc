#include "model/observations.h"

#include <algorithm>

namespace artiface::model {

int Observations::PointIndex(const std::string& name) const {
  auto it = std::find(point_names.begin(), point_names.end(), name);
  return it == point_names.end() ? -1 : static_cast<int>(it - point_names.begin());
}

int Observations::MeasureIndex(const std::string& name) const {
  auto it = std::find(measure_names.begin(), measure_names.end(), name);
  return it == measure_names.end() ? -1 : static_cast<int>(it - measure_names.begin());
}

std::string Observations::Describe(int row) const {
  std::string s = "observation";
  if (row >= 0 && row < static_cast<int>(ids.size())) s += " '" + ids[static_cast<size_t>(row)] + "'";
  if (row >= 0 && row < static_cast<int>(source_lines.size())) {
    s += " (" + (source_name.empty() ? std::string("line ") : source_name + " line ") +
         std::to_string(source_lines[static_cast<size_t>(row)]) + ")";
  } else if (!source_name.empty()) {
    s += " of " + source_name;
  }
  return s;
}

}  // namespace artiface::model
