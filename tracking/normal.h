// The standard normal distribution's cdf and density, as the bead fits' edge model takes them.
#pragma once

#include <algorithm>
#include <cmath>

namespace artiface::tracking {

/// Phi(z), from erfc.
double NormalCdf(double z);

namespace normal_detail {
constexpr double kInvSqrt2Pi = 0.3989422804014327;
/// Phi, phi and phi' at knots 1/32 apart over [-8, 8] (normal.cc).
struct NormalTable {
  static constexpr double kLimit = 8, kPerUnit = 32;
  static constexpr int kKnots = static_cast<int>(2 * kLimit * kPerUnit) + 1;
  double cdf[kKnots], pdf[kKnots], pdf_slope[kKnots];
  NormalTable();
};
extern const NormalTable kTable;
}  // namespace normal_detail

/// Phi(z) and the density phi(z) together, from a table (knots every 1/32 over [-8, 8]) by
/// cubic Hermite interpolation with the exact derivatives at the knots: within 3e-9 of
/// NormalCdf and of exp(-z^2 / 2) / sqrt(2 pi) (tests/tracking/beads_test.cc), a few times
/// faster than erfc and exp. The outline fit's every band pixel takes both at each
/// iteration (hence inline). Beyond +-8, the exact functions.
inline void NormalCdfAndPdf(double z, double* cdf, double* pdf) {
  using normal_detail::NormalTable;
  if (!(std::abs(z) < NormalTable::kLimit)) {
    *cdf = NormalCdf(z);
    *pdf = normal_detail::kInvSqrt2Pi * std::exp(-0.5 * z * z);
    return;
  }
  const double x = (z + NormalTable::kLimit) * NormalTable::kPerUnit;
  const int i = std::min(static_cast<int>(x), NormalTable::kKnots - 2);
  const double u = x - i, v = 1 - u;
  constexpr double kStep = 1 / NormalTable::kPerUnit;
  // The cubic Hermite basis on [z_i, z_i+1], the slopes' terms scaled by the step.
  const double h00 = (1 + 2 * u) * v * v, h10 = u * v * v * kStep, h01 = u * u * (3 - 2 * u),
               h11 = -u * u * v * kStep;
  const NormalTable& t = normal_detail::kTable;
  *cdf = h00 * t.cdf[i] + h10 * t.pdf[i] + h01 * t.cdf[i + 1] + h11 * t.pdf[i + 1];
  *pdf = h00 * t.pdf[i] + h10 * t.pdf_slope[i] + h01 * t.pdf[i + 1] + h11 * t.pdf_slope[i + 1];
}

/// Phi(z) from that table (within 1.4e-9 of NormalCdf).
inline double NormalCdfFromTable(double z) {
  double cdf, pdf;
  NormalCdfAndPdf(z, &cdf, &pdf);
  return cdf;
}

}  // namespace artiface::tracking
