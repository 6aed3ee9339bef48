#include "tracking/assignment.h"

#include <cmath>
#include <limits>

#include "util/error.h"

namespace artiface::tracking {

std::vector<int> MinCostAssignment(const Eigen::MatrixXd& cost, double unassigned_cost) {
  ARTIFACE_CHECK(std::isfinite(unassigned_cost) && unassigned_cost >= 0);
  const int rows = static_cast<int>(cost.rows()), cols = static_cast<int>(cost.cols());
  std::vector<int> result(static_cast<size_t>(rows), -1);
  if (rows == 0) return result;
  // Square problem of size rows + cols: the real pairs (gated) top left; top right, one
  // "unassigned" slot per row (cost `unassigned_cost`); bottom left, one dummy row per
  // column that takes it at no cost when no real row does; bottom right, zeros, which pair
  // the dummy rows of the taken columns with the slots of the assigned rows. The total is
  // the sum of the assigned costs plus `unassigned_cost` per unassigned row.
  const int n = rows + cols;
  const double kForbidden = 1e6 * (unassigned_cost + 1) + 1e9;
  auto c = [&](int i, int j) -> double {
    if (i < rows && j < cols) {
      const double v = cost(i, j);
      return std::isfinite(v) && v < unassigned_cost ? v : kForbidden;
    }
    if (i < rows) return j - cols == i ? unassigned_cost : kForbidden;
    if (j < cols) return i - rows == j ? 0.0 : kForbidden;
    return 0.0;
  };
  // Hungarian algorithm, 1-based with a virtual column 0 (potentials u, v; p[j] the row of
  // column j; way[] the augmenting path).
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(static_cast<size_t>(n + 1), 0), v(static_cast<size_t>(n + 1), 0);
  std::vector<int> p(static_cast<size_t>(n + 1), 0), way(static_cast<size_t>(n + 1), 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(static_cast<size_t>(n + 1), inf);
    std::vector<char> used(static_cast<size_t>(n + 1), 0);
    do {
      used[static_cast<size_t>(j0)] = 1;
      const int i0 = p[static_cast<size_t>(j0)];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= n; ++j) {
        if (used[static_cast<size_t>(j)]) continue;
        const double cur =
            c(i0 - 1, j - 1) - u[static_cast<size_t>(i0)] - v[static_cast<size_t>(j)];
        if (cur < minv[static_cast<size_t>(j)]) {
          minv[static_cast<size_t>(j)] = cur;
          way[static_cast<size_t>(j)] = j0;
        }
        if (minv[static_cast<size_t>(j)] < delta) {
          delta = minv[static_cast<size_t>(j)];
          j1 = j;
        }
      }
      for (int j = 0; j <= n; ++j) {
        if (used[static_cast<size_t>(j)]) {
          u[static_cast<size_t>(p[static_cast<size_t>(j)])] += delta;
          v[static_cast<size_t>(j)] -= delta;
        } else {
          minv[static_cast<size_t>(j)] -= delta;
        }
      }
      j0 = j1;
    } while (p[static_cast<size_t>(j0)] != 0);
    do {
      const int j1 = way[static_cast<size_t>(j0)];
      p[static_cast<size_t>(j0)] = p[static_cast<size_t>(j1)];
      j0 = j1;
    } while (j0 != 0);
  }
  for (int j = 1; j <= cols; ++j) {
    const int i = p[static_cast<size_t>(j)] - 1;
    if (i >= 0 && i < rows && c(i, j - 1) < kForbidden) result[static_cast<size_t>(i)] = j - 1;
  }
  return result;
}

}  // namespace artiface::tracking
