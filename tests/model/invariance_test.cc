// Invariance of the figures under rigid motion and change of unit; determinism and the
// sign convention.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "formats/model_io.h"
#include "formats/recipe_io.h"
#include "model/linear_model.h"
#include "model/planted.h"

namespace artiface::model {
namespace {

Observations Transformed(const Observations& in, const Eigen::Matrix3d& r, const Eigen::Vector3d& t, double unit) {
  Observations o = in;
  for (int i = 0; i < o.num_observations(); ++i)
    for (int p = 0; p < o.num_points(); ++p) {
      const Eigen::Vector3d x = in.coords.row(i).segment<3>(3 * p).transpose();
      o.coords.row(i).segment<3>(3 * p) = (unit * (r * x + t)).transpose();
    }
  o.measures = in.measures * unit;
  return o;
}

class Invariance : public ::testing::TestWithParam<std::string> {};

TEST_P(Invariance, SharesUnchangedUnderRigidMotionAndUnitRmsScales) {
  PlantedOptions opt;
  opt.noise_mm = 0.1;
  opt.seed = 4;
  const PlantedTable planted = PlantedArticulation(opt);
  const Recipe recipe = formats::LoadRecipe(GetParam()).recipe;
  const LinearModel base = BuildModel(planted.obs, recipe);
  const Eigen::Matrix3d rot =
      (Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -0.5).normalized())).toRotationMatrix();
  const Eigen::Vector3d shift(120, -35, 410);
  for (double unit : {1.0, 0.1}) {  // mm, then cm
    const LinearModel moved = BuildModel(Transformed(planted.obs, rot, shift, unit), recipe);
    ASSERT_EQ(moved.figures.size(), base.figures.size());
    for (size_t k = 0; k < base.figures.size(); ++k) {
      EXPECT_NEAR(moved.figures[k].variance_pct, base.figures[k].variance_pct, 1e-7) << GetParam() << " " << k;
      EXPECT_NEAR(moved.figures[k].cumulative_rms, unit * base.figures[k].cumulative_rms,
                  1e-9 * base.figures[k].cumulative_rms)
          << k;
      EXPECT_NEAR(moved.figures[k].cumulative_rms_point, unit * base.figures[k].cumulative_rms_point,
                  1e-9 * base.figures[k].cumulative_rms_point);
    }
    // Unit-variance parameters do not change, up to the documented sign convention.
    for (int q = 0; q < base.num_params(); ++q) {
      const double d1 = (moved.train_params.col(q) - base.train_params.col(q)).cwiseAbs().maxCoeff();
      const double d2 = (moved.train_params.col(q) + base.train_params.col(q)).cwiseAbs().maxCoeff();
      EXPECT_LT(std::min(d1, d2), 1e-7) << q;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Recipes, Invariance, ::testing::Values("av", "ms"));

TEST(Determinism, SameInputSameModelFileAndSignConvention) {
  const PlantedTable planted = PlantedArticulation({});
  const Recipe recipe = formats::LoadRecipe("av").recipe;
  const std::string a = formats::FormatModel(BuildModel(planted.obs, recipe));
  const std::string b = formats::FormatModel(BuildModel(planted.obs, recipe));
  EXPECT_EQ(a, b);
  const LinearModel m = BuildModel(planted.obs, recipe);
  for (const ParameterDef& d : m.params) {
    ASSERT_EQ(d.kind, StepSpec::Kind::kPca);
    Eigen::Index big = 0;
    d.loadings.cwiseAbs().maxCoeff(&big);
    EXPECT_GT(d.loadings(big), 0) << d.name << ": the largest loading is positive";
    EXPECT_NEAR(d.loadings.norm(), 1.0, 1e-12);
  }
}

}  // namespace
}  // namespace artiface::model
