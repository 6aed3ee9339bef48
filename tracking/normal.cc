#include "tracking/normal.h"

#include <cmath>

namespace artiface::tracking {

double NormalCdf(double z) { return 0.5 * std::erfc(-z * M_SQRT1_2); }

namespace normal_detail {

NormalTable::NormalTable() {
  for (int i = 0; i < kKnots; ++i) {
    const double z = i / kPerUnit - kLimit;
    cdf[i] = NormalCdf(z);
    pdf[i] = kInvSqrt2Pi * std::exp(-0.5 * z * z);
    pdf_slope[i] = -z * pdf[i];  // phi'(z)
  }
}

const NormalTable kTable;

}  // namespace normal_detail
}  // namespace artiface::tracking
