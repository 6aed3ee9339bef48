#include "model/linear_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include "model/pca.h"
#include "util/error.h"

namespace artiface::model {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Where(const Recipe& recipe, const StepSpec& step, size_t index) {
  std::string s = recipe.source_name.empty() ? "recipe '" + recipe.name + "'" : recipe.source_name;
  return s + ": step " + std::to_string(index + 1) + ", " + step.Describe();
}

}  // namespace

std::map<std::string, std::vector<int>> ResolveGroups(const Recipe& recipe,
                                                      const Observations& obs) {
  std::map<std::string, std::vector<int>> groups = obs.groups;
  std::vector<int> all(static_cast<size_t>(obs.num_points()));
  for (int p = 0; p < obs.num_points(); ++p) all[static_cast<size_t>(p)] = p;
  groups["all"] = all;
  for (const GroupSpec& g : recipe.groups) {
    std::vector<int> pts;
    if (g.all) pts = all;
    for (const std::string& name : g.points) {
      const int p = obs.PointIndex(name);
      if (p < 0)
        throw InputError(recipe.source_name + ": group '" + g.name + "' names point '" + name +
                         "', which is not in " + obs.source_name);
      pts.push_back(p);
    }
    if (!g.prefix.empty()) {
      for (int p = 0; p < obs.num_points(); ++p)
        if (obs.point_names[static_cast<size_t>(p)].starts_with(g.prefix)) pts.push_back(p);
    }
    for (int p : g.indices) {
      if (p < 0 || p >= obs.num_points())
        throw InputError(recipe.source_name + ": group '" + g.name + "' has point index " +
                         std::to_string(p + 1) + " but " + obs.source_name + " has " +
                         std::to_string(obs.num_points()) + " points");
      pts.push_back(p);
    }
    if (pts.empty())
      throw InputError(recipe.source_name + ": group '" + g.name + "' matches no point of " +
                       obs.source_name);
    groups[g.name] = pts;
  }
  return groups;
}

namespace {

const std::vector<int>& FindGroup(const std::map<std::string, std::vector<int>>& groups,
                                  const std::string& name, const std::string& where) {
  auto it = groups.find(name);
  if (it == groups.end()) {
    std::string known;
    for (const auto& [k, v] : groups) known += (known.empty() ? "" : ", ") + k;
    throw InputError(where + ": unknown group '" + name + "' (groups: " + known + ")");
  }
  return it->second;
}

std::vector<int> GroupCoords(const std::vector<int>& points, int dim, const std::vector<int>& axes) {
  std::vector<int> coords;
  for (int p : points) {
    for (int a = 0; a < dim; ++a) {
      if (!axes.empty() && std::find(axes.begin(), axes.end(), a) == axes.end()) continue;
      coords.push_back(p * dim + a);
    }
  }
  std::sort(coords.begin(), coords.end());
  coords.erase(std::unique(coords.begin(), coords.end()), coords.end());
  return coords;
}

double NanMean(const Eigen::VectorXd& v, int* count = nullptr) {
  double s = 0;
  int n = 0;
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (std::isfinite(v(i))) {
      s += v(i);
      ++n;
    }
  if (count) *count = n;
  return n ? s / n : kNaN;
}

int ResolvePoint(const PointRef& ref, const Observations& obs,
                 const std::map<std::string, std::vector<int>>& groups, const Eigen::VectorXd& mean,
                 const std::string& where) {
  if (!ref.name.empty()) {
    const int p = obs.PointIndex(ref.name);
    if (p >= 0) return p;
    auto it = groups.find(ref.name);
    if (it != groups.end() && it->second.size() == 1) return it->second[0];
    throw InputError(where + ": unknown point '" + ref.name + "'");
  }
  const std::vector<int>& pts = FindGroup(groups, ref.group, where);
  if (ref.axis < 0 || ref.axis >= obs.dim) throw InputError(where + ": bad axis in point selector");
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int p : pts) {
    const double m = mean(p * obs.dim + ref.axis);
    if (std::isfinite(m) && std::abs(m - ref.value) < best_d) {
      best_d = std::abs(m - ref.value);
      best = p;
    }
  }
  if (best < 0) throw InputError(where + ": no observed point in group '" + ref.group + "'");
  return best;
}

// Raw value of a geometric definition on one reconstruction row (residual + mean).
double GeometricRaw(const ParameterDef& def, const Eigen::Ref<const Eigen::RowVectorXd>& recon) {
  if (def.kind == StepSpec::Kind::kAngle) {
    const double ax = recon(def.coords[0]), ay = recon(def.coords[1]);
    const double bx = recon(def.coords[2]), by = recon(def.coords[3]);
    if (!std::isfinite(ax + ay + bx + by)) return kNaN;
    const double a = std::atan2(by - ay, bx - ax);
    return def.reference_angle + std::remainder(a - def.reference_angle, 2 * std::numbers::pi);
  }
  double s = 0;
  for (int c : def.coords) s += recon(c);
  return s / static_cast<double>(def.coords.size());  // NaN propagates
}

// Least-squares score of a row on a loading vector over the available coordinates.
double ProjectRow(const Eigen::Ref<const Eigen::RowVectorXd>& row, const std::vector<int>& coords,
                  const Eigen::VectorXd& v) {
  double num = 0, den = 0;
  for (size_t k = 0; k < coords.size(); ++k) {
    const double x = row(coords[k]);
    if (std::isfinite(x)) {
      num += x * v(static_cast<Eigen::Index>(k));
      den += v(static_cast<Eigen::Index>(k)) * v(static_cast<Eigen::Index>(k));
    }
  }
  return den > 0 ? num / den : kNaN;
}

}  // namespace

int LinearModel::ParamIndex(const std::string& name) const {
  for (int q = 0; q < num_params(); ++q)
    if (params[static_cast<size_t>(q)].name == name) return q;
  return -1;
}

Eigen::VectorXd LinearModel::Synthesize(const Eigen::VectorXd& p) const {
  ARTIFACE_CHECK(p.size() <= num_params());
  return mean + coef.leftCols(p.size()) * p;
}

LinearModel BuildModel(const Observations& obs, const Recipe& recipe) {
  const int n = obs.num_observations();
  const int m = static_cast<int>(obs.coords.cols());
  const int dim = obs.dim;
  ARTIFACE_CHECK(m == obs.num_points() * dim);
  const int q_total = recipe.num_params();
  const std::string recipe_where =
      recipe.source_name.empty() ? "recipe '" + recipe.name + "'" : recipe.source_name;
  if (recipe.steps.empty()) throw InputError(recipe_where + ": the recipe has no step");
  if (n <= q_total)
    throw InputError(obs.source_name + ": " + std::to_string(n) + " observations cannot determine " +
                     std::to_string(q_total) + " parameters (recipe " + recipe.name +
                     "); at least " + std::to_string(q_total + 1) + " are needed");
  for (int i = 0; i < n; ++i) {
    if (m > 0 && !obs.coords.row(i).array().isFinite().any())
      throw InputError(obs.Describe(i) + ": every point is missing");
  }

  LinearModel model;
  model.recipe_name = recipe.name;
  model.point_names = obs.point_names;
  model.dim = dim;
  model.groups = ResolveGroups(recipe, obs);
  model.focus = recipe.focus;
  model.train_ids = obs.ids;

  // Mean and centred data.
  model.mean.resize(m);
  std::vector<int> count(static_cast<size_t>(m));
  for (int j = 0; j < m; ++j) model.mean(j) = NanMean(obs.coords.col(j), &count[static_cast<size_t>(j)]);
  // The residual, updated in place step by step; the original centred data is
  // obs.coords - mean, formed column by column where needed.
  Eigen::MatrixXd r = obs.coords.rowwise() - model.mean.transpose();
  // Coordinates observed in every row: their residual never holds a NaN.
  std::vector<bool> complete(static_cast<size_t>(m));
  for (int j = 0; j < m; ++j) complete[static_cast<size_t>(j)] = count[static_cast<size_t>(j)] == n;

  {
    const std::vector<int>& focus_points =
        FindGroup(model.groups, recipe.focus.empty() ? "all" : recipe.focus, recipe_where);
    for (int c : GroupCoords(focus_points, dim, {}))
      if (count[static_cast<size_t>(c)] > 0) model.focus_coords.push_back(c);
    if (model.focus_coords.empty())
      throw InputError(recipe_where + ": the focus group has no observed coordinate");
  }

  std::set<std::string> names;
  model.coef = Eigen::MatrixXd::Zero(m, q_total);
  model.train_params = Eigen::MatrixXd::Constant(n, q_total, kNaN);
  int q = 0;
  for (size_t s = 0; s < recipe.steps.size(); ++s) {
    const StepSpec& step = recipe.steps[s];
    const std::string where = Where(recipe, step, s);
    if (step.params.empty()) throw InputError(where + ": the step defines no parameter");
    for (const std::string& name : step.params)
      if (!names.insert(name).second) throw InputError(where + ": parameter '" + name + "' defined twice");

    std::vector<int> targets;
    if (!step.target.empty()) targets = GroupCoords(FindGroup(model.groups, step.target, where), dim, {});

    // Raw values, one column per parameter of the step, and their definitions.
    std::vector<ParameterDef> defs(step.params.size());
    Eigen::MatrixXd raw(n, static_cast<Eigen::Index>(step.params.size()));
    for (size_t k = 0; k < defs.size(); ++k) {
      defs[k].name = step.params[k];
      defs[k].step = static_cast<int>(s);
      defs[k].kind = step.kind;
      defs[k].target_coords = targets;
    }

    switch (step.kind) {
      case StepSpec::Kind::kPca: {
        for (int a : step.axes)
          if (a < 0 || a >= dim) throw InputError(where + ": axis out of range for " + std::to_string(dim) + "D data");
        std::vector<int> coords;
        for (int c : GroupCoords(FindGroup(model.groups, step.group, where), dim, step.axes))
          if (count[static_cast<size_t>(c)] >= 2) coords.push_back(c);
        std::vector<int> comps = step.components;
        if (comps.empty())
          for (size_t k = 0; k < step.params.size(); ++k) comps.push_back(static_cast<int>(k) + 1);
        if (comps.size() != step.params.size())
          throw InputError(where + ": " + std::to_string(comps.size()) + " components for " +
                           std::to_string(step.params.size()) + " parameters");
        const int kmax = *std::max_element(comps.begin(), comps.end());
        if (static_cast<int>(coords.size()) < kmax || n < kmax)
          throw InputError(where + ": group '" + step.group + "' has " + std::to_string(coords.size()) +
                           " observed coordinates, too few for component " + std::to_string(kmax));
        Eigen::MatrixXd d(n, static_cast<Eigen::Index>(coords.size()));
        for (size_t k = 0; k < coords.size(); ++k) {
          if (step.source == Source::kOriginal)
            d.col(static_cast<Eigen::Index>(k)) = obs.coords.col(coords[k]).array() - model.mean(coords[k]);
          else
            d.col(static_cast<Eigen::Index>(k)) = r.col(coords[k]);
        }
        const PcaResult pca = Pca(d, kmax);
        for (size_t k = 0; k < defs.size(); ++k) {
          const int c = comps[k] - 1;
          if (pca.eigenvalues(c) <= 1e-24 * std::max(1.0, pca.total_variance))
            throw InputError(where + ": component " + std::to_string(c + 1) + " of group '" +
                             step.group + "' has zero variance");
          defs[k].source = step.source;
          defs[k].component = c + 1;
          defs[k].loading_coords = coords;
          defs[k].loadings = pca.loadings.col(c);
          defs[k].eigenvalue = pca.eigenvalues(c);
          raw.col(static_cast<Eigen::Index>(k)) = pca.scores.col(c);
        }
        break;
      }
      case StepSpec::Kind::kMeasure: {
        if (defs.size() != 1) throw InputError(where + ": a measure step defines one parameter");
        const int col = obs.MeasureIndex(step.column);
        if (col < 0) {
          std::string known;
          for (const auto& k : obs.measure_names) known += (known.empty() ? "" : ", ") + k;
          throw InputError(where + ": unknown measure '" + step.column + "' (measures in " +
                           obs.source_name + ": " + (known.empty() ? "none" : known) + ")");
        }
        ParameterDef& def = defs[0];
        def.measure = step.column;
        if (std::find(model.measure_names.begin(), model.measure_names.end(), step.column) ==
            model.measure_names.end())
          model.measure_names.push_back(step.column);
        Eigen::VectorXd v = obs.measures.col(col);
        int finite = 0;
        NanMean(v, &finite);
        if (finite < 2) throw InputError(where + ": measure '" + step.column + "' has fewer than 2 values");
        if (!step.decorrelate.empty()) {
          for (const std::string& pname : step.decorrelate) {
            const int pi = model.ParamIndex(pname);
            if (pi < 0)
              throw InputError(where + ": '" + pname + "' is not an earlier parameter, cannot decorrelate from it");
            def.decorrelate_params.push_back(pi);
          }
          const int k = static_cast<int>(def.decorrelate_params.size());
          std::vector<int> rows;
          for (int i = 0; i < n; ++i) {
            bool ok = std::isfinite(v(i));
            for (int pi : def.decorrelate_params) ok = ok && std::isfinite(model.train_params(i, pi));
            if (ok) rows.push_back(i);
          }
          if (static_cast<int>(rows.size()) <= k + 1)
            throw InputError(where + ": too few observations to decorrelate '" + step.column + "'");
          Eigen::MatrixXd design(static_cast<Eigen::Index>(rows.size()), k + 1);
          Eigen::VectorXd y(static_cast<Eigen::Index>(rows.size()));
          for (size_t t = 0; t < rows.size(); ++t) {
            const auto ti = static_cast<Eigen::Index>(t);
            design(ti, 0) = 1;
            for (int l = 0; l < k; ++l) design(ti, l + 1) = model.train_params(rows[t], def.decorrelate_params[static_cast<size_t>(l)]);
            y(ti) = v(rows[t]);
          }
          const Eigen::VectorXd beta = design.colPivHouseholderQr().solve(y);
          def.intercept = beta(0);
          def.decorrelate_coef = beta.tail(k);
          for (int i = 0; i < n; ++i) {
            double pred = def.intercept;
            for (int l = 0; l < k; ++l) pred += def.decorrelate_coef(l) * model.train_params(i, def.decorrelate_params[static_cast<size_t>(l)]);
            v(i) -= pred;
          }
        }
        raw.col(0) = v;
        break;
      }
      case StepSpec::Kind::kCoordinate:
      case StepSpec::Kind::kMeanCoordinate:
      case StepSpec::Kind::kAngle: {
        if (defs.size() != 1) throw InputError(where + ": a geometric step defines one parameter");
        ParameterDef& def = defs[0];
        std::vector<int> pts;
        for (const PointRef& ref : step.points) pts.push_back(ResolvePoint(ref, obs, model.groups, model.mean, where));
        if (pts.empty()) throw InputError(where + ": the step names no point");
        if (step.kind == StepSpec::Kind::kAngle) {
          if (pts.size() != 2) throw InputError(where + ": an angle takes two points");
          for (int a : step.plane_axes)
            if (a < 0 || a >= dim) throw InputError(where + ": plane axis out of range");
          def.coords = {pts[0] * dim + step.plane_axes[0], pts[0] * dim + step.plane_axes[1],
                        pts[1] * dim + step.plane_axes[0], pts[1] * dim + step.plane_axes[1]};
        } else {
          if (step.axis < 0 || step.axis >= dim) throw InputError(where + ": axis out of range");
          if (step.kind == StepSpec::Kind::kCoordinate && pts.size() != 1)
            throw InputError(where + ": a coordinate takes one point");
          for (int p : pts) def.coords.push_back(p * dim + step.axis);
        }
        const Eigen::MatrixXd recon = r.rowwise() + model.mean.transpose();
        if (step.kind == StepSpec::Kind::kAngle) {
          double sn = 0, cs = 0;
          for (int i = 0; i < n; ++i) {
            const double dx = recon(i, def.coords[2]) - recon(i, def.coords[0]);
            const double dy = recon(i, def.coords[3]) - recon(i, def.coords[1]);
            if (std::isfinite(dx + dy)) {
              const double len = std::hypot(dx, dy);
              if (len > 0) {
                sn += dy / len;
                cs += dx / len;
              }
            }
          }
          def.reference_angle = std::atan2(sn, cs);
        }
        for (int i = 0; i < n; ++i) raw(i, 0) = GeometricRaw(def, recon.row(i));
        break;
      }
    }

    // Centre, scale, regress, remove: one parameter at a time.
    for (size_t k = 0; k < defs.size(); ++k, ++q) {
      ParameterDef& def = defs[k];
      Eigen::VectorXd p = raw.col(static_cast<Eigen::Index>(k));
      int finite = 0;
      def.offset = NanMean(p, &finite);
      if (finite < 2) throw InputError(where + ": parameter '" + def.name + "' has fewer than 2 values");
      double ss = 0;
      for (int i = 0; i < n; ++i)
        if (std::isfinite(p(i))) ss += (p(i) - def.offset) * (p(i) - def.offset);
      const double sd = std::sqrt(ss / finite);
      if (!(sd > 1e-12 * std::max(1.0, std::abs(def.offset))))
        throw InputError(where + ": parameter '" + def.name + "' has zero variance" +
                         (def.kind == StepSpec::Kind::kMeasure ? " (measure '" + def.measure + "' is constant" +
                                                                     (def.decorrelate_params.empty() ? "" : " once decorrelated") + ")"
                                                               : ""));
      def.scale = step.scaling == Scaling::kUnitVariance ? sd : 1.0;
      def.sd = sd / def.scale;
      p = (p.array() - def.offset) / def.scale;

      // Simple least squares of each target coordinate on p, over the rows where both exist.
      Eigen::VectorXd a = Eigen::VectorXd::Zero(m);
      const bool p_complete = p.allFinite();
      const double p_ss = p_complete ? p.squaredNorm() : 0.0;
      auto regress = [&](int j) {
        if (p_complete && complete[static_cast<size_t>(j)]) {  // fast path: no missing value
          a(j) = p_ss > 0 ? p.dot(r.col(j)) / p_ss : 0.0;
          return;
        }
        double num = 0, den = 0;
        for (int i = 0; i < n; ++i) {
          const double y = r(i, j);
          if (std::isfinite(y) && std::isfinite(p(i))) {
            num += p(i) * y;
            den += p(i) * p(i);
          }
        }
        a(j) = den > 0 ? num / den : 0.0;
      };
      if (targets.empty()) {
        for (int j = 0; j < m; ++j) regress(j);
      } else {
        for (int j : targets) regress(j);
      }
      // Rows whose definition could not be evaluated: least-squares estimate from the points.
      for (int i = 0; i < n; ++i) {
        if (std::isfinite(p(i))) continue;
        double num = 0, den = 0;
        for (int j = 0; j < m; ++j)
          if (a(j) != 0 && std::isfinite(r(i, j))) {
            num += a(j) * r(i, j);
            den += a(j) * a(j);
          }
        if (den <= 0)
          throw InputError(obs.Describe(i) + ": parameter '" + def.name +
                           "' can be neither measured nor estimated (no usable coordinate)");
        p(i) = num / den;
      }
      for (int j = 0; j < m; ++j)
        if (a(j) != 0) r.col(j) -= p * a(j);  // NaN entries stay NaN
      model.coef.col(q) = a;
      model.train_params.col(q) = p;
      model.params.push_back(def);
    }
  }

  // Totals and per-point covariances.
  for (int c : model.focus_coords) {
    double ss = 0;
    int cnt = 0;
    for (int i = 0; i < n; ++i) {
      const double v = obs.coords(i, c) - model.mean(c);
      if (std::isfinite(v)) {
        ss += v * v;
        ++cnt;
      }
    }
    model.total_variance += ss / cnt;
  }
  model.initial_rms = std::sqrt(model.total_variance / static_cast<double>(model.focus_coords.size()));
  const int np = obs.num_points();
  model.point_cov_data = Eigen::MatrixXd::Constant(np, dim * dim, kNaN);
  model.point_cov_residual = Eigen::MatrixXd::Constant(np, dim * dim, kNaN);
  for (int pt = 0; pt < np; ++pt) {
    Eigen::MatrixXd cd = Eigen::MatrixXd::Zero(dim, dim), cr = cd;
    int cnt = 0;
    bool point_complete = true;
    for (int a = 0; a < dim; ++a) point_complete = point_complete && complete[static_cast<size_t>(pt * dim + a)];
    const Eigen::MatrixXd dx_all =
        obs.coords.middleCols(pt * dim, dim).rowwise() - model.mean.segment(pt * dim, dim).transpose();
    if (point_complete) {
      const auto& dx = dx_all;
      const auto rx = r.middleCols(pt * dim, dim);
      cd = dx.transpose() * dx;
      cr = rx.transpose() * rx;
      cnt = n;
    } else {
      for (int i = 0; i < n; ++i) {
        const Eigen::VectorXd dv = dx_all.row(i).transpose();
        if (!dv.allFinite()) continue;
        const Eigen::VectorXd rv = r.row(i).segment(pt * dim, dim).transpose();
        cd += dv * dv.transpose();
        cr += rv * rv.transpose();
        ++cnt;
      }
    }
    if (cnt < 2) continue;
    cd /= cnt;
    cr /= cnt;
    for (int a = 0; a < dim; ++a)
      for (int b = 0; b < dim; ++b) {
        model.point_cov_data(pt, a * dim + b) = cd(a, b);
        model.point_cov_residual(pt, a * dim + b) = cr(a, b);
      }
  }
  model.figures = ComputeFigures(model, obs.coords, model.train_params);
  return model;
}

std::vector<StepFigures> ComputeFigures(const LinearModel& model, const Eigen::MatrixXd& coords,
                                        const Eigen::MatrixXd& params) {
  const Eigen::Index n = coords.rows();
  const int q_total = static_cast<int>(params.cols());
  const int dim = model.dim;
  const std::vector<int>& fc = model.focus_coords;
  std::vector<char> in_focus(static_cast<size_t>(model.num_coords()), 0);
  for (int c : fc) in_focus[static_cast<size_t>(c)] = 1;
  std::vector<double> contrib(static_cast<size_t>(q_total), 0.0), mse(contrib), dist(contrib);
  std::vector<long> dist_cnt(static_cast<size_t>(q_total), 0);
  double total = 0;
  // Point by point, one n x dim residual buffer: cache-friendly and allocation-free.
  Eigen::MatrixXd res(n, dim);
  for (int p = 0; p < model.num_points(); ++p) {
    bool any = false, all = true;
    for (int a = 0; a < dim; ++a) {
      any = any || in_focus[static_cast<size_t>(p * dim + a)];
      all = all && in_focus[static_cast<size_t>(p * dim + a)];
    }
    if (!any) continue;
    std::vector<char> complete(static_cast<size_t>(dim));
    for (int a = 0; a < dim; ++a) {
      const int c = p * dim + a;
      res.col(a) = coords.col(c).array() - model.mean(c);
      complete[static_cast<size_t>(a)] = res.col(a).allFinite();
      if (!in_focus[static_cast<size_t>(c)]) continue;
      double s = 0, ss = 0;
      int cnt = 0;
      for (Eigen::Index i = 0; i < n; ++i)
        if (std::isfinite(res(i, a))) {
          s += res(i, a);
          ss += res(i, a) * res(i, a);
          ++cnt;
        }
      if (cnt > 0) total += ss / cnt - (s / cnt) * (s / cnt);
    }
    for (int q = 0; q < q_total; ++q) {
      const auto pq = params.col(q);
      for (int a = 0; a < dim; ++a) {
        const int c = p * dim + a;
        const double coef = model.coef(c, q);
        if (complete[static_cast<size_t>(a)]) {
          res.col(a) -= pq * coef;
          if (in_focus[static_cast<size_t>(c)]) {
            const double mu = pq.mean() * coef;
            contrib[static_cast<size_t>(q)] += coef * coef * pq.squaredNorm() / static_cast<double>(n) - mu * mu;
            mse[static_cast<size_t>(q)] += res.col(a).squaredNorm() / static_cast<double>(n);
          }
          continue;
        }
        double s = 0, ss = 0, rs = 0;
        int cnt = 0;
        for (Eigen::Index i = 0; i < n; ++i) {
          if (!std::isfinite(res(i, a))) continue;
          const double v = pq(i) * coef;
          s += v;
          ss += v * v;
          res(i, a) -= v;
          rs += res(i, a) * res(i, a);
          ++cnt;
        }
        if (cnt > 0 && in_focus[static_cast<size_t>(c)]) {
          contrib[static_cast<size_t>(q)] += ss / cnt - (s / cnt) * (s / cnt);
          mse[static_cast<size_t>(q)] += rs / cnt;
        }
      }
      if (all) {
        const Eigen::VectorXd d = res.rowwise().norm();
        for (Eigen::Index i = 0; i < n; ++i)
          if (std::isfinite(d(i))) {
            dist[static_cast<size_t>(q)] += d(i);
            ++dist_cnt[static_cast<size_t>(q)];
          }
      }
    }
  }
  std::vector<StepFigures> out;
  double cumulative = 0;
  for (int q = 0; q < q_total; ++q) {
    const auto k = static_cast<size_t>(q);
    StepFigures f;
    f.param = model.params[k].name;
    f.variance_pct = total > 0 ? 100.0 * contrib[k] / total : 0.0;
    cumulative += f.variance_pct;
    f.cumulative_pct = cumulative;
    f.cumulative_rms = std::sqrt(mse[k] / static_cast<double>(fc.size()));
    f.cumulative_rms_point = dist_cnt[k] ? dist[k] / static_cast<double>(dist_cnt[k]) : kNaN;
    out.push_back(f);
  }
  return out;
}

Eigen::VectorXd MeasuresFor(const LinearModel& model, const Observations& obs, int row) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(model.measure_names.size()));
  for (size_t k = 0; k < model.measure_names.size(); ++k) {
    const int c = obs.MeasureIndex(model.measure_names[k]);
    v(static_cast<Eigen::Index>(k)) = c >= 0 ? obs.measures(row, c) : kNaN;
  }
  return v;
}

Eigen::VectorXd MeasureParameters(const LinearModel& model, const Eigen::VectorXd& x,
                                  const Eigen::VectorXd& measures) {
  ARTIFACE_CHECK(x.size() == model.num_coords());
  const int m = model.num_coords();
  const Eigen::RowVectorXd x0 = (x - model.mean).transpose();
  Eigen::RowVectorXd r = x0;
  Eigen::VectorXd p(model.num_params());
  for (int q = 0; q < model.num_params(); ++q) {
    const ParameterDef& def = model.params[static_cast<size_t>(q)];
    double raw = kNaN;
    switch (def.kind) {
      case StepSpec::Kind::kPca:
        raw = ProjectRow(def.source == Source::kOriginal ? x0 : r, def.loading_coords, def.loadings);
        break;
      case StepSpec::Kind::kMeasure: {
        auto it = std::find(model.measure_names.begin(), model.measure_names.end(), def.measure);
        const auto k = static_cast<Eigen::Index>(it - model.measure_names.begin());
        if (it != model.measure_names.end() && k < measures.size() && std::isfinite(measures(k))) {
          raw = measures(k) - def.intercept;
          for (size_t l = 0; l < def.decorrelate_params.size(); ++l)
            raw -= def.decorrelate_coef(static_cast<Eigen::Index>(l)) * p(def.decorrelate_params[l]);
        }
        break;
      }
      default: {
        const Eigen::RowVectorXd recon = r + model.mean.transpose();
        raw = GeometricRaw(def, recon);
      }
    }
    if (std::isfinite(raw)) {
      p(q) = (raw - def.offset) / def.scale;
    } else {
      double num = 0, den = 0;
      for (int j = 0; j < m; ++j) {
        const double a = model.coef(j, q);
        if (a != 0 && std::isfinite(r(j))) {
          num += a * r(j);
          den += a * a;
        }
      }
      p(q) = den > 0 ? num / den : kNaN;
      if (!std::isfinite(p(q))) p(q) = 0;
    }
    r -= p(q) * model.coef.col(q).transpose();
  }
  return p;
}

Inverter::Inverter(const LinearModel& model, int num_params, std::vector<int> use_coords)
    : model_(&model), q_(num_params < 0 ? model.num_params() : num_params) {
  ARTIFACE_CHECK(q_ >= 0 && q_ <= model.num_params());
  if (use_coords.empty()) {
    for (int c = 0; c < model.num_coords(); ++c)
      if (std::isfinite(model.mean(c))) coords_.push_back(c);
  } else {
    for (int c : use_coords)
      if (std::isfinite(model.mean(c))) coords_.push_back(c);
  }
  const auto k = static_cast<Eigen::Index>(coords_.size());
  a_.resize(k, q_);
  mean_.resize(k);
  for (Eigen::Index t = 0; t < k; ++t) {
    a_.row(t) = model.coef.row(coords_[static_cast<size_t>(t)]).head(q_);
    mean_(t) = model.mean(coords_[static_cast<size_t>(t)]);
  }
  if (q_ > 0) pinv_ = a_.completeOrthogonalDecomposition().pseudoInverse();
}

Eigen::VectorXd Inverter::Solve(const Eigen::VectorXd& x) const {
  ARTIFACE_CHECK(x.size() == model_->num_coords());
  const auto k = static_cast<Eigen::Index>(coords_.size());
  Eigen::VectorXd d(k);
  bool complete = true;
  for (Eigen::Index t = 0; t < k; ++t) {
    d(t) = x(coords_[static_cast<size_t>(t)]) - mean_(t);
    complete = complete && std::isfinite(d(t));
  }
  if (q_ == 0) return Eigen::VectorXd();
  if (complete) return pinv_ * d;
  Eigen::MatrixXd ata = Eigen::MatrixXd::Zero(q_, q_);
  Eigen::VectorXd atb = Eigen::VectorXd::Zero(q_);
  int used = 0;
  for (Eigen::Index t = 0; t < k; ++t) {
    if (!std::isfinite(d(t))) continue;
    ata.selfadjointView<Eigen::Lower>().rankUpdate(a_.row(t).transpose());
    atb += a_.row(t).transpose() * d(t);
    ++used;
  }
  if (used < q_)
    throw InputError("inversion: " + std::to_string(used) + " observed coordinates for " +
                     std::to_string(q_) + " parameters");
  return ata.selfadjointView<Eigen::Lower>().ldlt().solve(atb);
}

double Inverter::ResidualRms(const Eigen::VectorXd& x, const Eigen::VectorXd& p) const {
  double ss = 0;
  int cnt = 0;
  for (size_t t = 0; t < coords_.size(); ++t) {
    const double xv = x(coords_[t]);
    if (!std::isfinite(xv)) continue;
    const double e = xv - mean_(static_cast<Eigen::Index>(t)) - a_.row(static_cast<Eigen::Index>(t)).dot(p);
    ss += e * e;
    ++cnt;
  }
  return cnt ? std::sqrt(ss / cnt) : kNaN;
}

Eigen::MatrixXd Correlations(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  ARTIFACE_CHECK(a.rows() == b.rows());
  Eigen::MatrixXd c(a.cols(), b.cols());
  for (Eigen::Index i = 0; i < a.cols(); ++i)
    for (Eigen::Index j = 0; j < b.cols(); ++j) {
      double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
      int n = 0;
      for (Eigen::Index t = 0; t < a.rows(); ++t) {
        const double x = a(t, i), y = b(t, j);
        if (!std::isfinite(x) || !std::isfinite(y)) continue;
        sx += x;
        sy += y;
        sxx += x * x;
        syy += y * y;
        sxy += x * y;
        ++n;
      }
      const double cov = sxy / n - (sx / n) * (sy / n);
      const double vx = sxx / n - (sx / n) * (sx / n), vy = syy / n - (sy / n) * (sy / n);
      c(i, j) = (n > 1 && vx > 0 && vy > 0) ? cov / std::sqrt(vx * vy) : kNaN;
    }
  return c;
}

}  // namespace artiface::model
