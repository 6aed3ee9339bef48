// A planted articulatory table: 3D configurations generated from a known mean, a known
// linear basis and known factor values, with optional noise. It drives tests, benchmarks
// and the demo wherever the truth must be known. Points follow the station's naming
// (incisor, lip01..lip30, skin01..skin32) in the head frame (mm; x anterior, y left, z up,
// origin at the upper-incisor tip), and the measures JawHei, JawAdv, ProTop, LipHei, LipTop
// are computed from the generated points.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "model/observations.h"

namespace artiface::model {

struct PlantedTable {
  Observations obs;
  Eigen::VectorXd mean;                   ///< M coordinates
  Eigen::MatrixXd basis;                  ///< M x F, one column per factor
  Eigen::MatrixXd factors;                ///< N x F
  std::vector<std::string> factor_names;  ///< jaw1, lip1, lip2, lip3, jaw2, skin1
};

struct PlantedOptions {
  int frames_per_item = 1;      ///< observations per corpus item (34 items)
  double noise_mm = 0.05;       ///< Gaussian noise added to every coordinate
  std::uint32_t seed = 1;
};

/// The 34 items of the reference corpus: the 10 French oral vowels, then [p t k f s S R l]
/// in [a i u] contexts ("apa", "ipi", ...).
std::vector<std::string> ReferenceCorpusItems();

/// Generates the planted table (deterministic for a seed).
PlantedTable PlantedArticulation(const PlantedOptions& options = {});

}  // namespace artiface::model
