// MinCostAssignment against exhaustive search on small random problems, and a case where
// the greedy nearest-first rule is not optimal.
#include "tracking/assignment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace artiface::tracking {
namespace {

double Total(const Eigen::MatrixXd& cost, double unassigned, const std::vector<int>& a) {
  double t = 0;
  std::vector<int> used(static_cast<size_t>(cost.cols()), 0);
  for (size_t r = 0; r < a.size(); ++r) {
    if (a[r] < 0) {
      t += unassigned;
      continue;
    }
    EXPECT_EQ(used[static_cast<size_t>(a[r])]++, 0) << "column given twice";
    const double c = cost(static_cast<Eigen::Index>(r), a[r]);
    EXPECT_TRUE(std::isfinite(c) && c < unassigned) << "a gated pair was assigned";
    t += c;
  }
  return t;
}

// Exhaustive: every row takes a free column or none.
double Best(const Eigen::MatrixXd& cost, double unassigned, size_t row, std::vector<int>& used) {
  if (row == static_cast<size_t>(cost.rows())) return 0;
  double best = unassigned + Best(cost, unassigned, row + 1, used);
  for (Eigen::Index c = 0; c < cost.cols(); ++c) {
    const double v = cost(static_cast<Eigen::Index>(row), c);
    if (used[static_cast<size_t>(c)] || !std::isfinite(v) || v >= unassigned) continue;
    used[static_cast<size_t>(c)] = 1;
    best = std::min(best, v + Best(cost, unassigned, row + 1, used));
    used[static_cast<size_t>(c)] = 0;
  }
  return best;
}

TEST(MinCostAssignment, BeatsTheGreedyRule) {
  // Greedy gives row 0 its nearest column 0 and leaves row 1 unassigned (51); the optimum
  // crosses them (4).
  Eigen::MatrixXd cost(2, 2);
  cost << 1, 2, 2, 100;
  const std::vector<int> a = MinCostAssignment(cost, 50);
  EXPECT_EQ(a, (std::vector<int>{1, 0}));
  EXPECT_DOUBLE_EQ(Total(cost, 50, a), 4);
}

TEST(MinCostAssignment, MatchesExhaustiveSearch) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 10);
  std::uniform_int_distribution<int> size(0, 6);
  const double inf = std::numeric_limits<double>::infinity();
  for (int trial = 0; trial < 300; ++trial) {
    const int rows = size(rng), cols = size(rng);
    Eigen::MatrixXd cost(rows, cols);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) cost(r, c) = u(rng) < 2 ? inf : u(rng);
    const double unassigned = 1 + u(rng) * 0.8;
    const std::vector<int> a = MinCostAssignment(cost, unassigned);
    ASSERT_EQ(a.size(), static_cast<size_t>(rows));
    std::vector<int> used(static_cast<size_t>(cols), 0);
    EXPECT_NEAR(Total(cost, unassigned, a), Best(cost, unassigned, 0, used), 1e-9)
        << "trial " << trial;
  }
}

}  // namespace
}  // namespace artiface::tracking
