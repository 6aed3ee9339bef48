#include "model/validation.h"

#include <cmath>
#include <functional>

#include "util/error.h"

namespace artiface::model {

const char* HeldOutModeName(HeldOutMode mode) {
  return mode == HeldOutMode::kMeasure ? "measure" : "invert";
}

namespace {

Observations WithoutRow(const Observations& obs, int skip) {
  Observations out = obs;
  const int n = obs.num_observations();
  out.coords.resize(n - 1, obs.coords.cols());
  out.measures.resize(n - 1, obs.measures.cols());
  out.ids.clear();
  out.source_lines.clear();
  for (auto& [name, col] : out.text_columns) col.clear();
  int t = 0;
  for (int i = 0; i < n; ++i) {
    if (i == skip) continue;
    out.coords.row(t) = obs.coords.row(i);
    if (obs.measures.cols() > 0) out.measures.row(t) = obs.measures.row(i);
    if (i < static_cast<int>(obs.ids.size())) out.ids.push_back(obs.ids[static_cast<size_t>(i)]);
    if (i < static_cast<int>(obs.source_lines.size()))
      out.source_lines.push_back(obs.source_lines[static_cast<size_t>(i)]);
    for (size_t c = 0; c < obs.text_columns.size(); ++c)
      out.text_columns[c].second.push_back(obs.text_columns[c].second[static_cast<size_t>(i)]);
    ++t;
  }
  return out;
}

}  // namespace

CrossValidation LeaveOneOut(const Observations& obs, const Recipe& recipe, HeldOutMode mode,
                            const std::function<void(int, int)>& progress) {
  const int n = obs.num_observations();
  const LinearModel full = BuildModel(obs, recipe);  // validates, and gives the focus
  const int q_total = full.num_params();
  const std::vector<int>& fc = full.focus_coords;
  // Squared held-out errors per step and focus coordinate.
  Eigen::MatrixXd sse = Eigen::MatrixXd::Zero(q_total, static_cast<Eigen::Index>(fc.size()));
  Eigen::MatrixXd rec_sum = sse, rec_sq = sse;  // sums of the reconstructions and their squares
  Eigen::VectorXi cnt = Eigen::VectorXi::Zero(static_cast<Eigen::Index>(fc.size()));
  for (int i = 0; i < n; ++i) {
    if (progress) progress(i, n);
    const Observations train = WithoutRow(obs, i);
    const LinearModel m = BuildModel(train, recipe);
    const Eigen::VectorXd x = obs.coords.row(i).transpose();
    std::vector<Eigen::VectorXd> per_k;
    if (mode == HeldOutMode::kMeasure) {
      const Eigen::VectorXd p = MeasureParameters(m, x, MeasuresFor(m, obs, i));
      for (int k = 1; k <= q_total; ++k) per_k.push_back(p.head(k));
    } else {
      for (int k = 1; k <= q_total; ++k) per_k.push_back(Inverter(m, k, m.focus_coords).Solve(x));
    }
    for (int k = 0; k < q_total; ++k) {
      const Eigen::VectorXd rec = m.Synthesize(per_k[static_cast<size_t>(k)]);
      for (size_t t = 0; t < fc.size(); ++t) {
        const double xv = x(fc[t]);
        if (!std::isfinite(xv) || !std::isfinite(rec(fc[t]))) continue;
        const auto ti = static_cast<Eigen::Index>(t);
        sse(k, ti) += (xv - rec(fc[t])) * (xv - rec(fc[t]));
        rec_sum(k, ti) += rec(fc[t]);
        rec_sq(k, ti) += rec(fc[t]) * rec(fc[t]);
        if (k == 0) cnt(static_cast<Eigen::Index>(t)) += 1;
      }
    }
  }
  if (progress) progress(n, n);
  // Data variance of each focus coordinate (1/N), over the whole table.
  Eigen::VectorXd var = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(fc.size()));
  for (size_t t = 0; t < fc.size(); ++t) {
    double s = 0, ss = 0;
    int c = 0;
    for (int i = 0; i < n; ++i) {
      const double v = obs.coords(i, fc[t]);
      if (std::isfinite(v)) {
        s += v;
        ss += v * v;
        ++c;
      }
    }
    var(static_cast<Eigen::Index>(t)) = c ? ss / c - (s / c) * (s / c) : 0;
  }
  CrossValidation out;
  out.mode = mode;
  out.folds = n;
  for (int k = 0; k < q_total; ++k) {
    double mse = 0, total = 0, rec_var = 0;
    int used = 0;
    for (size_t t = 0; t < fc.size(); ++t) {
      const auto ti = static_cast<Eigen::Index>(t);
      if (cnt(ti) == 0) continue;
      mse += sse(k, ti) / cnt(ti);
      const double mu = rec_sum(k, ti) / cnt(ti);
      rec_var += rec_sq(k, ti) / cnt(ti) - mu * mu;
      total += var(ti);
      ++used;
    }
    CrossValidationStep s;
    s.param = full.params[static_cast<size_t>(k)].name;
    s.cumulative_pct = total > 0 ? 100.0 * rec_var / total : 0;
    s.predictive_pct = total > 0 ? 100.0 * (1.0 - mse / total) : 0;
    s.cumulative_rms = used ? std::sqrt(mse / used) : 0;
    out.steps.push_back(s);
  }
  return out;
}

}  // namespace artiface::model
