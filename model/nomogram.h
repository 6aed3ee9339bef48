// Pictures of a model as data: nomograms (each parameter swept with the others at 0) and
// dispersion ellipses of each point, in the projections a reader looks at.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/linear_model.h"

namespace artiface::model {

/// A 2D view of the points: horizontal and vertical axes (0 = x, 1 = y, 2 = z).
struct Projection {
  std::string name;
  int horizontal = 0;
  int vertical = 1;
};

/// The projections of a model: for 3D data (head frame: x anterior, y left, z up) the front
/// view (y, z) and the profile view (x, z); for 2D data the plane itself (x, y).
std::vector<Projection> ProjectionsFor(int dim);

struct Nomogram {
  std::string param;
  std::vector<double> values;                ///< in standard deviations of the parameter
  std::vector<Eigen::VectorXd> configurations;  ///< one synthesised configuration per value
};

/// For each parameter, the configurations at values lo..hi (in units of the parameter's
/// standard deviation on the training data) in `count` even steps, the others at 0.
std::vector<Nomogram> Nomograms(const LinearModel& model, double lo = -3, double hi = 3, int count = 7);

/// The outline of the ellipse at k standard deviations of a 2x2 covariance, centred at c.
std::vector<Eigen::Vector2d> EllipseOutline(const Eigen::Matrix2d& cov, const Eigen::Vector2d& c,
                                            double k = 1.0, int segments = 48);

/// The 2x2 covariance of point p in a projection, from the model's stored covariances.
Eigen::Matrix2d ProjectedCovariance(const LinearModel& model, int point, const Projection& proj,
                                    bool residual);

}  // namespace artiface::model
