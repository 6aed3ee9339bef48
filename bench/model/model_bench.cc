// Benchmarks of the modelling core, each beside the time to copy its data matrix (the
// memory-bandwidth floor of any work that reads the data once).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <map>

#include "formats/recipe_io.h"
#include "model/linear_model.h"
#include "model/planted.h"

namespace artiface::model {
namespace {

const PlantedTable& Table(int frames_per_item) {
  static std::map<int, PlantedTable> cache;
  auto it = cache.find(frames_per_item);
  if (it == cache.end()) {
    PlantedOptions o;
    o.frames_per_item = frames_per_item;
    o.noise_mm = 0.05;
    it = cache.emplace(frames_per_item, PlantedArticulation(o)).first;
  }
  return it->second;
}

// frames_per_item 1 -> 34 observations; 295 -> 10,030 observations.
void BM_CopyData(benchmark::State& state) {
  const Observations& obs = Table(static_cast<int>(state.range(0))).obs;
  Eigen::MatrixXd copy;
  for (auto _ : state) {
    copy = obs.coords;
    benchmark::DoNotOptimize(copy.data());
    benchmark::ClobberMemory();
  }
  state.counters["observations"] = obs.num_observations();
  state.counters["points"] = obs.num_points();
}

// Seconds to copy a matrix once (median of repeated copies), measured in the same run.
double CopySeconds(const Eigen::MatrixXd& x) {
  std::vector<double> t;
  Eigen::MatrixXd y;
  for (int k = 0; k < 21; ++k) {
    const auto a = std::chrono::steady_clock::now();
    y = x;
    benchmark::DoNotOptimize(y.data());
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
  }
  std::nth_element(t.begin(), t.begin() + 10, t.end());
  return t[10];
}

void BM_BuildModel(benchmark::State& state, const char* recipe_name) {
  const Observations& obs = Table(static_cast<int>(state.range(0))).obs;
  const Recipe recipe = formats::LoadRecipe(recipe_name).recipe;
  double seconds = 0;
  for (auto _ : state) {
    const auto a = std::chrono::steady_clock::now();
    LinearModel m = BuildModel(obs, recipe);
    benchmark::DoNotOptimize(m.coef.data());
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
  }
  // How many copies of the data matrix one build costs.
  state.counters["x_copy"] = seconds / static_cast<double>(state.iterations()) / CopySeconds(obs.coords);
  state.counters["observations"] = obs.num_observations();
  state.counters["points"] = obs.num_points();
}

void BM_CopyFrame(benchmark::State& state) {
  const Eigen::VectorXd x = Table(1).obs.coords.row(0).transpose();
  Eigen::VectorXd y;
  for (auto _ : state) {
    y = x;
    benchmark::DoNotOptimize(y.data());
  }
}

void BM_InvertFrame(benchmark::State& state) {
  const PlantedTable& t = Table(1);
  const LinearModel m = BuildModel(t.obs, formats::LoadRecipe("av").recipe);
  const Inverter inv(m);
  Eigen::VectorXd x = t.obs.coords.row(5).transpose();
  if (state.range(0)) x.segment(30, 12).setConstant(std::numeric_limits<double>::quiet_NaN());  // 4 points missing
  double seconds = 0;
  for (auto _ : state) {
    const auto a = std::chrono::steady_clock::now();
    Eigen::VectorXd p = inv.Solve(x);
    benchmark::DoNotOptimize(p.data());
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
  }
  const Eigen::MatrixXd frame = x.transpose();
  state.counters["x_copy"] = seconds / static_cast<double>(state.iterations()) / CopySeconds(frame);
}

void BM_MeasureFrame(benchmark::State& state) {
  const PlantedTable& t = Table(1);
  const LinearModel m = BuildModel(t.obs, formats::LoadRecipe("av").recipe);
  const Eigen::VectorXd x = t.obs.coords.row(5).transpose();
  const Eigen::VectorXd meas = MeasuresFor(m, t.obs, 5);
  for (auto _ : state) {
    Eigen::VectorXd p = MeasureParameters(m, x, meas);
    benchmark::DoNotOptimize(p.data());
  }
}

BENCHMARK(BM_CopyData)->Arg(1)->Arg(295)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_BuildModel, av, "av")->Arg(1)->Arg(295)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BuildModel, ms, "ms")->Arg(1)->Arg(295)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CopyFrame)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_InvertFrame)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MeasureFrame)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace artiface::model

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
