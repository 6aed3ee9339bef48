#include "model/transform.h"

#include <cmath>
#include <map>

#include <Eigen/QR>

#include "util/error.h"

namespace artiface::model {
namespace {

double RmsOver(const LinearModel& ref, const Eigen::MatrixXd& data, const Eigen::MatrixXd& recon) {
  double sum = 0;
  for (int c : ref.focus_coords) {
    double ss = 0;
    int cnt = 0;
    for (Eigen::Index i = 0; i < data.rows(); ++i) {
      if (!std::isfinite(data(i, c))) continue;
      ss += (data(i, c) - recon(i, c)) * (data(i, c) - recon(i, c));
      ++cnt;
    }
    if (cnt) sum += ss / cnt;
  }
  return std::sqrt(sum / static_cast<double>(ref.focus_coords.size()));
}

}  // namespace

ParameterTransform FitTransform(const LinearModel& from, const LinearModel& to, const Observations& obs) {
  if (from.num_coords() != to.num_coords() || from.num_coords() != obs.coords.cols())
    throw InputError("compare: the two models and " + obs.source_name + " do not have the same points");
  std::map<std::string, int> from_row, to_row;
  for (size_t i = 0; i < from.train_ids.size(); ++i) from_row[from.train_ids[i]] = static_cast<int>(i);
  for (size_t i = 0; i < to.train_ids.size(); ++i) to_row[to.train_ids[i]] = static_cast<int>(i);
  std::vector<int> rows_obs, rows_from, rows_to;
  for (int i = 0; i < obs.num_observations(); ++i) {
    const std::string& id = obs.ids[static_cast<size_t>(i)];
    auto f = from_row.find(id);
    auto t = to_row.find(id);
    if (f != from_row.end() && t != to_row.end()) {
      rows_obs.push_back(i);
      rows_from.push_back(f->second);
      rows_to.push_back(t->second);
    }
  }
  const int n = static_cast<int>(rows_obs.size());
  const int qf = from.num_params(), qt = to.num_params();
  if (n <= qf + 1)
    throw InputError("compare: the models share " + std::to_string(n) + " observations with " +
                     obs.source_name + ", too few to fit " + std::to_string(qf) + " parameters");
  Eigen::MatrixXd pf(n, qf), pt(n, qt), data(n, obs.coords.cols());
  for (int i = 0; i < n; ++i) {
    pf.row(i) = from.train_params.row(rows_from[static_cast<size_t>(i)]);
    pt.row(i) = to.train_params.row(rows_to[static_cast<size_t>(i)]);
    data.row(i) = obs.coords.row(rows_obs[static_cast<size_t>(i)]);
  }
  Eigen::MatrixXd design(n, qf + 1);
  design.leftCols(qf) = pf;
  design.col(qf).setOnes();
  const Eigen::MatrixXd beta = design.colPivHouseholderQr().solve(pt);  // (qf+1) x qt
  ParameterTransform out;
  for (const auto& p : from.params) out.from_params.push_back(p.name);
  for (const auto& p : to.params) out.to_params.push_back(p.name);
  out.matrix = beta.topRows(qf).transpose();
  out.offset = beta.row(qf).transpose();
  out.correlations = Correlations(pf, pt);
  out.observations = n;
  const Eigen::MatrixXd through = design * beta;  // n x qt
  Eigen::MatrixXd rec_from = (pf * from.coef.transpose()).rowwise() + from.mean.transpose();
  Eigen::MatrixXd rec_to = (pt * to.coef.transpose()).rowwise() + to.mean.transpose();
  Eigen::MatrixXd rec_through = (through * to.coef.transpose()).rowwise() + to.mean.transpose();
  out.rms_from = RmsOver(to, data, rec_from);
  out.rms_to = RmsOver(to, data, rec_to);
  out.rms_through = RmsOver(to, data, rec_through);
  return out;
}

}  // namespace artiface::model
