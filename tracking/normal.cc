#include "tracking/normal.h"

#include <algorithm>
#include <cmath>

namespace artiface::tracking {
namespace {

constexpr double kInvSqrt2Pi = 0.3989422804014327;

struct NormalTable {
  static constexpr double kLimit = 8, kPerUnit = 32;
  static constexpr int kKnots = static_cast<int>(2 * kLimit * kPerUnit) + 1;
  double cdf[kKnots], pdf[kKnots], pdf_slope[kKnots];
  NormalTable() {
    for (int i = 0; i < kKnots; ++i) {
      const double z = i / kPerUnit - kLimit;
      cdf[i] = NormalCdf(z);
      pdf[i] = kInvSqrt2Pi * std::exp(-0.5 * z * z);
      pdf_slope[i] = -z * pdf[i];  // phi'(z)
    }
  }
};
const NormalTable kTable;

}  // namespace

double NormalCdf(double z) { return 0.5 * std::erfc(-z * M_SQRT1_2); }

void NormalCdfAndPdf(double z, double* cdf, double* pdf) {
  if (!(std::abs(z) < NormalTable::kLimit)) {
    *cdf = NormalCdf(z);
    *pdf = kInvSqrt2Pi * std::exp(-0.5 * z * z);
    return;
  }
  const double x = (z + NormalTable::kLimit) * NormalTable::kPerUnit;
  const int i = std::min(static_cast<int>(x), NormalTable::kKnots - 2);
  const double u = x - i, v = 1 - u;
  constexpr double kStep = 1 / NormalTable::kPerUnit;
  // The cubic Hermite basis on [z_i, z_i+1], the slopes' terms scaled by the step.
  const double h00 = (1 + 2 * u) * v * v, h10 = u * v * v * kStep, h01 = u * u * (3 - 2 * u),
               h11 = -u * u * v * kStep;
  const NormalTable& t = kTable;
  *cdf = h00 * t.cdf[i] + h10 * t.pdf[i] + h01 * t.cdf[i + 1] + h11 * t.pdf[i + 1];
  *pdf = h00 * t.pdf[i] + h10 * t.pdf_slope[i] + h01 * t.pdf[i + 1] + h11 * t.pdf_slope[i + 1];
}

}  // namespace artiface::tracking
