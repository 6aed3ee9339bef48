// The observations a model is built from: N observations of P points in 2D or 3D, plus
// named scalar measures. A missing value is NaN, everywhere.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace artiface::model {

/// A table of observed configurations.
struct Observations {
  std::vector<std::string> ids;        ///< one per observation (row)
  std::vector<int> source_lines;       ///< line of each row in its file (1-based), or empty
  std::string source_name;             ///< the file the table came from, for messages
  std::vector<std::string> point_names;
  int dim = 3;                         ///< 2 or 3 coordinates per point
  /// N x (P*dim): column dim*p + a is axis a (x, y, z) of point p. NaN = missing.
  Eigen::MatrixXd coords;
  std::vector<std::string> measure_names;
  Eigen::MatrixXd measures;            ///< N x K, NaN = missing
  /// Text columns (label, item, ...), each with one value per observation.
  std::vector<std::pair<std::string, std::vector<std::string>>> text_columns;
  /// Point groups resolved to 0-based point indices (filled from a recipe or a side file).
  std::map<std::string, std::vector<int>> groups;

  int num_observations() const { return static_cast<int>(coords.rows()); }
  int num_points() const { return static_cast<int>(point_names.size()); }
  /// Index of a point by name, or -1.
  int PointIndex(const std::string& name) const;
  /// Index of a measure by name, or -1.
  int MeasureIndex(const std::string& name) const;
  /// "observation 's07' (file.csv line 8)" for messages.
  std::string Describe(int row) const;
};

/// The axis letter of coordinate axis a (0 -> "x").
inline char AxisName(int a) { return "xyz"[a]; }

}  // namespace artiface::model
