// Optimal (minimum-cost) assignment of tracks to detections: the Hungarian algorithm with
// row and column potentials (shortest augmenting paths), O(n^3) for n = rows + columns.
// OpenCV 4.6 exposes no assignment solver (its EMD solver is a transport problem, and the
// Hungarian code inside its video module is private), and none of the project's other
// libraries has one, so this small implementation is the project's own (docs/tracking.md).
#pragma once

#include <vector>

#include <Eigen/Core>

namespace artiface::tracking {

/// Assigns each row (track) at most one column (detection) and each column at most one row,
/// minimising the total cost, where leaving a row unassigned costs `unassigned_cost`.
/// Entries that are not finite, or not below `unassigned_cost`, forbid that pair (a gate).
/// Returns, per row, the assigned column or -1.
std::vector<int> MinCostAssignment(const Eigen::MatrixXd& cost, double unassigned_cost);

}  // namespace artiface::tracking
