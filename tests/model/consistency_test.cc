// The parts of a model agree with each other: measuring the training data by the
// definitions gives the training parameters, inversion recovers synthesised parameters,
// a model file reads back identical, cross-validation and the group predictor behave.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "formats/model_io.h"
#include "formats/recipe_io.h"
#include "model/group_predictor.h"
#include "model/linear_model.h"
#include "model/pca.h"
#include "model/planted.h"
#include "model/transform.h"
#include "model/validation.h"
#include "util/error.h"

namespace artiface::model {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

class Consistency : public ::testing::TestWithParam<std::string> {};

TEST_P(Consistency, DefinitionsReproduceTrainingParameters) {
  const PlantedTable t = PlantedArticulation({});
  const LinearModel m = BuildModel(t.obs, formats::LoadRecipe(GetParam()).recipe);
  for (int i = 0; i < t.obs.num_observations(); ++i) {
    const Eigen::VectorXd p = MeasureParameters(m, t.obs.coords.row(i).transpose(), MeasuresFor(m, t.obs, i));
    EXPECT_LT((p - m.train_params.row(i).transpose()).cwiseAbs().maxCoeff(), 1e-9) << i;
  }
}

TEST_P(Consistency, ModelFileRoundTrip) {
  const PlantedTable t = PlantedArticulation({});
  const LinearModel m = BuildModel(t.obs, formats::LoadRecipe(GetParam()).recipe);
  const std::string text = formats::FormatModel(m);
  const LinearModel back = formats::ParseModel(text, "memory");
  EXPECT_EQ(formats::FormatModel(back), text);
  for (int i = 0; i < 5; ++i) {
    const Eigen::VectorXd x = t.obs.coords.row(i).transpose();
    EXPECT_LT((MeasureParameters(back, x, MeasuresFor(back, t.obs, i)) - m.train_params.row(i).transpose()).norm(), 1e-12);
  }
}

INSTANTIATE_TEST_SUITE_P(Recipes, Consistency, ::testing::Values("av", "ms"));

TEST(Inversion, RecoversSynthesisedParametersAlsoWithMissingPoints) {
  const PlantedTable t = PlantedArticulation({});
  const LinearModel m = BuildModel(t.obs, formats::LoadRecipe("av").recipe);
  const Inverter inv(m);
  Eigen::VectorXd p(m.num_params());
  p << 1.5, -0.7, 2.0, 0.3, -1.1, 0.8;
  Eigen::VectorXd x = m.Synthesize(p);
  EXPECT_LT((inv.Solve(x) - p).norm(), 1e-9);
  EXPECT_LT(inv.ResidualRms(x, inv.Solve(x)), 1e-9);
  for (int pt = 0; pt < 20; ++pt) x.segment<3>(3 * (pt * 3)).setConstant(kNaN);  // 20 points missing
  EXPECT_LT((inv.Solve(x) - p).norm(), 1e-9);
  Eigen::VectorXd empty = Eigen::VectorXd::Constant(m.num_coords(), kNaN);
  empty.head(3) = x.head(3);
  EXPECT_THROW(inv.Solve(empty), artiface::InputError);
}

TEST(Pca, MissingValuesGiveTheCompleteDataComponentsOnLowRankData) {
  // Exactly rank-2 data: NIPALS with 10 % of entries missing recovers the same subspace.
  const PlantedTable t = PlantedArticulation({1, 0.0, 2});
  Eigen::MatrixXd d = t.obs.coords.leftCols(3 * 31);  // incisor and lips
  d = d.rowwise() - d.colwise().mean();
  const PcaResult full = Pca(d, 2);
  Eigen::MatrixXd holes = d;
  for (Eigen::Index i = 0; i < holes.rows(); ++i)
    for (Eigen::Index j = 0; j < holes.cols(); ++j)
      if ((i * 7 + j * 3) % 10 == 0) holes(i, j) = kNaN;
  const PcaResult part = Pca(holes, 2);
  EXPECT_TRUE(part.had_missing);
  EXPECT_FALSE(full.had_missing);
  // Same first component (both signed by the convention).
  EXPECT_GT(std::abs(full.loadings.col(0).dot(part.loadings.col(0))), 0.999);
}

TEST(CrossValidation, InversionNeverWorseThanDefinitionsAndFinalErrorNearNoise) {
  PlantedOptions opt;
  opt.noise_mm = 0.2;
  const PlantedTable t = PlantedArticulation(opt);
  const Recipe r = formats::LoadRecipe("av").recipe;
  const LinearModel full = BuildModel(t.obs, r);
  const CrossValidation by_def = LeaveOneOut(t.obs, r, HeldOutMode::kMeasure);
  const CrossValidation by_inv = LeaveOneOut(t.obs, r, HeldOutMode::kInvert);
  ASSERT_EQ(by_def.steps.size(), 6u);
  EXPECT_EQ(by_def.folds, 34);
  for (size_t k = 0; k < 6; ++k) {
    // Same fold models, same first k coefficients: the least-squares inversion of each
    // held-out observation cannot do worse than the parameters given by the definitions.
    EXPECT_LE(by_inv.steps[k].cumulative_rms, by_def.steps[k].cumulative_rms + 1e-12) << k;
    EXPECT_GT(by_def.steps[k].cumulative_pct, 0);
  }
  // With every parameter, the held-out error exceeds the in-sample one (34 observations
  // fit 6 parameters and a mean per coordinate) but stays near the noise: within 50 %.
  EXPECT_GT(by_def.steps.back().cumulative_rms, full.figures.back().cumulative_rms);
  EXPECT_LT(by_def.steps.back().cumulative_rms, 1.5 * 0.2);
  EXPECT_GT(by_def.steps.back().cumulative_rms, 0.2);
}

TEST(GroupPredictor, PredictsIncisorFromSkinBetterThanTheMean) {
  PlantedOptions opt;
  opt.noise_mm = 0.05;
  const PlantedTable t = PlantedArticulation(opt);
  std::vector<int> skin, incisor{0};
  for (int p = 0; p < t.obs.num_points(); ++p)
    if (t.obs.point_names[static_cast<size_t>(p)].starts_with("skin")) skin.push_back(p);
  ASSERT_EQ(skin.size(), 32u);
  const GroupPredictor gp = FitGroupPredictor(t.obs, skin, incisor, "skin", "incisor");
  EXPECT_EQ(gp.observations, 34);
  EXPECT_GT(gp.lambda, 0);
  // 96 inputs, 34 observations: ridge keeps the held-out error near the noise level, far
  // below predicting the mean.
  EXPECT_LT(gp.nested_loo_rms, 0.5 * gp.baseline_rms);
  EXPECT_LT(gp.nested_loo_rms, 0.3);  // mm
  EXPECT_GE(gp.nested_loo_rms, gp.loo_rms * 0.9);
  const Eigen::VectorXd pred = PredictGroup(gp, t.obs.coords.row(3).transpose());
  EXPECT_LT((pred - t.obs.coords.row(3).head(3).transpose()).norm(), 1.0);
}

TEST(Transform, MsToAvIsNearlyExactOnPlantedData) {
  const PlantedTable t = PlantedArticulation({});
  const LinearModel av = BuildModel(t.obs, formats::LoadRecipe("av").recipe);
  const LinearModel ms = BuildModel(t.obs, formats::LoadRecipe("ms").recipe);
  const ParameterTransform tr = FitTransform(ms, av, t.obs);
  EXPECT_EQ(tr.observations, 34);
  EXPECT_GE(tr.rms_through, tr.rms_to - 1e-12);    // cannot beat the AV model itself
  EXPECT_LE(tr.rms_through, tr.rms_from + 1e-12);  // the AV basis with the MS information
  // jaw1 (PCA of the incisor) and ZJH (incisor height) measure the same thing.
  EXPECT_GT(std::abs(tr.correlations(0, 0)), 0.95);
}

}  // namespace
}  // namespace artiface::model
