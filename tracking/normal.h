// The standard normal distribution's cdf and density, as the bead fits' edge model takes them.
#pragma once

namespace artiface::tracking {

/// Phi(z), from erfc.
double NormalCdf(double z);

/// Phi(z) and the density phi(z) together, from a table (knots every 1/32 over [-8, 8]) by
/// cubic Hermite interpolation with the exact derivatives at the knots: within 3e-9 of
/// NormalCdf and of exp(-z^2 / 2) / sqrt(2 pi) (tests/tracking/beads_test.cc), a few times
/// faster than erfc and exp. The outline fit's every band pixel takes both at each
/// iteration. Beyond +-8, the exact functions.
void NormalCdfAndPdf(double z, double* cdf, double* pdf);

}  // namespace artiface::tracking
