#include "report/tables.h"

#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "formats/csv.h"
#include "util/error.h"

namespace artiface::report {
namespace {

using nlohmann::json;

std::string Fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// A text table with right-aligned numeric columns.
std::string TextTable(const std::vector<std::string>& head, const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> w(head.size());
  for (size_t c = 0; c < head.size(); ++c) w[c] = head[c].size();
  for (const auto& r : rows)
    for (size_t c = 0; c < r.size() && c < w.size(); ++c) w[c] = std::max(w[c], r[c].size());
  auto line = [&](const std::vector<std::string>& r) {
    std::string s;
    for (size_t c = 0; c < r.size(); ++c) {
      const std::string pad(w[c] - r[c].size(), ' ');
      s += (c == 0 ? r[c] + pad : "  " + pad + r[c]);
    }
    return s + "\n";
  };
  std::string out = line(head);
  size_t total = 0;
  for (size_t c = 0; c < w.size(); ++c) total += w[c] + (c ? 2 : 0);
  out += std::string(total, '-') + "\n";
  for (const auto& r : rows) out += line(r);
  return out;
}

json CorrelationJson(const std::vector<std::string>& a, const std::vector<std::string>& b,
                     const Eigen::MatrixXd& c) {
  json j = json::object();
  for (size_t i = 0; i < a.size(); ++i)
    for (size_t k = 0; k < b.size(); ++k) {
      const double v = c(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k));
      j[a[i]][b[k]] = std::isfinite(v) ? json(v) : json(nullptr);
    }
  return j;
}

std::string CorrelationTable(const std::vector<std::string>& a, const std::vector<std::string>& b,
                             const Eigen::MatrixXd& c) {
  std::vector<std::string> head{""};
  head.insert(head.end(), b.begin(), b.end());
  std::vector<std::vector<std::string>> rows;
  for (size_t i = 0; i < a.size(); ++i) {
    std::vector<std::string> r{a[i]};
    for (size_t k = 0; k < b.size(); ++k) r.push_back(Fixed(c(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)), 3));
    rows.push_back(r);
  }
  return TextTable(head, rows);
}

std::vector<std::string> ParamNames(const model::LinearModel& m) {
  std::vector<std::string> n;
  for (const auto& p : m.params) n.push_back(p.name);
  return n;
}

std::string UnitSuffix(const std::string& unit) { return unit.empty() ? "" : " " + unit; }

}  // namespace

Format ParseFormat(const std::string& name) {
  if (name == "table") return Format::kTable;
  if (name == "csv") return Format::kCsv;
  if (name == "json") return Format::kJson;
  throw InputError("--format: '" + name + "' is not one of table, csv, json");
}

std::string ModelReport(const model::LinearModel& m, Format f) {
  const std::vector<std::string> names = ParamNames(m);
  const Eigen::MatrixXd corr = model::Correlations(m.train_params, m.train_params);
  if (f == Format::kCsv) {
    formats::CsvWriter w;
    w.Row({"step", "variance_pct", "cumulative_pct", "cumulative_rms", "cumulative_rms_point"});
    for (const auto& s : m.figures)
      w.Row({s.param, formats::FormatNumber(s.variance_pct), formats::FormatNumber(s.cumulative_pct),
             formats::FormatNumber(s.cumulative_rms), formats::FormatNumber(s.cumulative_rms_point)});
    return w.str();
  }
  if (f == Format::kJson) {
    json j;
    j["recipe"] = m.recipe_name;
    j["unit"] = m.unit;
    j["observations"] = m.train_ids.size();
    j["points"] = m.num_points();
    j["focus"] = m.focus.empty() ? "all" : m.focus;
    j["focus_coordinates"] = m.focus_coords.size();
    j["total_variance"] = m.total_variance;
    j["initial_rms"] = m.initial_rms;
    json steps = json::array();
    for (const auto& s : m.figures)
      steps.push_back({{"step", s.param},
                       {"variance_pct", s.variance_pct},
                       {"cumulative_pct", s.cumulative_pct},
                       {"cumulative_rms", s.cumulative_rms},
                       {"cumulative_rms_point", std::isfinite(s.cumulative_rms_point) ? json(s.cumulative_rms_point) : json(nullptr)}});
    j["steps"] = steps;
    j["correlations"] = CorrelationJson(names, names, corr);
    return j.dump(2) + "\n";
  }
  std::string out = "Model '" + m.recipe_name + "': " + std::to_string(m.train_ids.size()) +
                    " observations, " + std::to_string(m.num_points()) + " points (" +
                    std::to_string(m.dim) + "D), " + std::to_string(m.num_params()) +
                    " parameters; figures over " + (m.focus.empty() ? "all points" : "group '" + m.focus + "'") +
                    " (" + std::to_string(m.focus_coords.size()) + " coordinates)\n";
  out += "Total variance " + Fixed(m.total_variance, 6) + UnitSuffix(m.unit) + "^2, RMS about the mean " +
         Fixed(m.initial_rms, 4) + UnitSuffix(m.unit) + "\n\n";
  std::vector<std::vector<std::string>> rows;
  for (const auto& s : m.figures)
    rows.push_back({s.param, Fixed(s.variance_pct, 3), Fixed(s.cumulative_pct, 2), Fixed(s.cumulative_rms, 4),
                    Fixed(s.cumulative_rms_point, 4)});
  out += TextTable({"step", "variance %", "cumulative %", "RMS" + UnitSuffix(m.unit), "point dist" + UnitSuffix(m.unit)}, rows);
  out += "\nCorrelations between parameters (training data)\n";
  out += CorrelationTable(names, names, corr);
  return out;
}

std::string CrossValidationReport(const model::LinearModel& full, const model::CrossValidation& cv, Format f) {
  if (f == Format::kCsv) {
    formats::CsvWriter w;
    w.Row({"step", "cumulative_pct", "cumulative_rms", "predictive_pct"});
    for (const auto& s : cv.steps)
      w.Row({s.param, formats::FormatNumber(s.cumulative_pct), formats::FormatNumber(s.cumulative_rms),
             formats::FormatNumber(s.predictive_pct)});
    return w.str();
  }
  if (f == Format::kJson) {
    json j;
    j["recipe"] = full.recipe_name;
    j["mode"] = model::HeldOutModeName(cv.mode);
    j["folds"] = cv.folds;
    json steps = json::array();
    for (size_t k = 0; k < cv.steps.size(); ++k)
      steps.push_back({{"step", cv.steps[k].param},
                       {"cumulative_pct", cv.steps[k].cumulative_pct},
                       {"cumulative_rms", cv.steps[k].cumulative_rms},
                       {"predictive_pct", cv.steps[k].predictive_pct},
                       {"in_sample_cumulative_pct", full.figures[k].cumulative_pct},
                       {"in_sample_cumulative_rms", full.figures[k].cumulative_rms}});
    j["steps"] = steps;
    return j.dump(2) + "\n";
  }
  std::string out = "Leave-one-out cross-validation of '" + full.recipe_name + "': " + std::to_string(cv.folds) +
                    " folds, held-out parameters by " + (cv.mode == model::HeldOutMode::kMeasure ? "their definitions" : "inversion") + "\n\n";
  std::vector<std::vector<std::string>> rows;
  for (size_t k = 0; k < cv.steps.size(); ++k)
    rows.push_back({cv.steps[k].param, Fixed(cv.steps[k].cumulative_pct, 2), Fixed(cv.steps[k].predictive_pct, 2),
                    Fixed(cv.steps[k].cumulative_rms, 4), Fixed(full.figures[k].cumulative_pct, 2),
                    Fixed(full.figures[k].cumulative_rms, 4)});
  out += TextTable({"step", "held-out cum. %", "predictive R2 %", "held-out RMS" + UnitSuffix(full.unit),
                    "in-sample cum. %", "in-sample RMS"}, rows);
  out += "\nheld-out cum. %: variance of the held-out reconstructions / data variance; predictive R2: 1 - held-out MSE / data variance\n";
  return out;
}

std::string TransformReport(const model::ParameterTransform& t, const std::string& unit, Format f) {
  if (f == Format::kJson) {
    json j;
    j["observations"] = t.observations;
    j["from"] = t.from_params;
    j["to"] = t.to_params;
    json mat = json::array();
    for (Eigen::Index r = 0; r < t.matrix.rows(); ++r) {
      json row = json::array();
      for (Eigen::Index c = 0; c < t.matrix.cols(); ++c) row.push_back(t.matrix(r, c));
      mat.push_back(row);
    }
    j["matrix"] = mat;
    j["offset"] = std::vector<double>(t.offset.data(), t.offset.data() + t.offset.size());
    j["correlations"] = CorrelationJson(t.from_params, t.to_params, t.correlations);
    j["rms_from"] = t.rms_from;
    j["rms_to"] = t.rms_to;
    j["rms_through"] = t.rms_through;
    return j.dump(2) + "\n";
  }
  if (f == Format::kCsv) {
    formats::CsvWriter w;
    std::vector<std::string> head{"from"};
    head.insert(head.end(), t.to_params.begin(), t.to_params.end());
    w.Row(head);
    for (size_t i = 0; i < t.from_params.size(); ++i) {
      std::vector<std::string> r{t.from_params[i]};
      for (size_t k = 0; k < t.to_params.size(); ++k)
        r.push_back(formats::FormatNumber(t.correlations(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k))));
      w.Row(r);
    }
    return w.str();
  }
  std::string out = "Transform fitted on " + std::to_string(t.observations) + " observations\n\n";
  out += "Correlations (rows: from, columns: to)\n" + CorrelationTable(t.from_params, t.to_params, t.correlations);
  out += "\nTransform matrix (to = M from + c)\n";
  std::vector<std::string> head{"to"};
  head.insert(head.end(), t.from_params.begin(), t.from_params.end());
  head.push_back("c");
  std::vector<std::vector<std::string>> rows;
  for (size_t r = 0; r < t.to_params.size(); ++r) {
    std::vector<std::string> row{t.to_params[r]};
    for (size_t c = 0; c < t.from_params.size(); ++c) row.push_back(Fixed(t.matrix(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)), 4));
    row.push_back(Fixed(t.offset(static_cast<Eigen::Index>(r)), 4));
    rows.push_back(row);
  }
  out += TextTable(head, rows);
  out += "\nRMS reconstruction" + UnitSuffix(unit) + ": from-model " + Fixed(t.rms_from, 4) + ", to-model " +
         Fixed(t.rms_to, 4) + ", to-model through the transform " + Fixed(t.rms_through, 4) + "\n";
  return out;
}

std::string GroupPredictorReport(const model::GroupPredictor& gp, const std::string& unit, Format f) {
  if (f == Format::kJson || f == Format::kCsv) {
    if (f == Format::kCsv) {
      formats::CsvWriter w;
      w.Row({"lambda", "loo_rms"});
      for (auto [l, r] : gp.curve) w.Row({formats::FormatNumber(l), formats::FormatNumber(r)});
      return w.str();
    }
    json j{{"from", gp.from_group}, {"to", gp.to_group}, {"observations", gp.observations},
           {"dropped", gp.dropped}, {"lambda", gp.lambda}, {"loo_rms", gp.loo_rms},
           {"loo_rms_point", gp.loo_rms_point}, {"nested_loo_rms", gp.nested_loo_rms},
           {"baseline_rms", gp.baseline_rms}};
    return j.dump(2) + "\n";
  }
  std::string u = UnitSuffix(unit);
  return "Predictor of '" + gp.to_group + "' from '" + gp.from_group + "': " + std::to_string(gp.observations) +
         " complete observations (" + std::to_string(gp.dropped) + " dropped), " +
         std::to_string(gp.input_coords.size()) + " inputs, " + std::to_string(gp.output_coords.size()) + " outputs\n" +
         "ridge lambda " + Fixed(gp.lambda, 6) + " chosen by leave-one-out\n" +
         "held-out RMS per coordinate: " + Fixed(gp.loo_rms, 4) + u + " at that lambda, " +
         Fixed(gp.nested_loo_rms, 4) + u + " with lambda chosen without the held-out observation (nested)\n" +
         "held-out mean distance per point: " + Fixed(gp.loo_rms_point, 4) + u + "\n" +
         "baseline (predict the mean): " + Fixed(gp.baseline_rms, 4) + u + "\n";
}

}  // namespace artiface::report
