#include "formats/model_io.h"

#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::formats {
namespace {

using nlohmann::json;
using model::StepSpec;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double FromNum(const json& v) { return v.is_null() ? kNaN : v.get<double>(); }

json Vec(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(Num(v(i)));
  return a;
}
Eigen::VectorXd ToVec(const json& a) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(a.size()));
  for (size_t i = 0; i < a.size(); ++i) v(static_cast<Eigen::Index>(i)) = FromNum(a[i]);
  return v;
}
// Matrices row by row.
json Mat(const Eigen::MatrixXd& m) {
  json a = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) a.push_back(Vec(m.row(r).transpose()));
  return a;
}
Eigen::MatrixXd ToMat(const json& a, Eigen::Index cols) {
  Eigen::MatrixXd m(static_cast<Eigen::Index>(a.size()), cols);
  for (size_t r = 0; r < a.size(); ++r) {
    if (a[r].size() != static_cast<size_t>(cols))
      throw InputError("row " + std::to_string(r) + " has " + std::to_string(a[r].size()) +
                       " values, " + std::to_string(cols) + " expected");
    m.row(static_cast<Eigen::Index>(r)) = ToVec(a[r]).transpose();
  }
  return m;
}

const char* KindName(StepSpec::Kind k) { return model::StepKindName(k); }
StepSpec::Kind KindFrom(const std::string& s) {
  for (auto k : {StepSpec::Kind::kPca, StepSpec::Kind::kMeasure, StepSpec::Kind::kCoordinate,
                 StepSpec::Kind::kMeanCoordinate, StepSpec::Kind::kAngle})
    if (s == model::StepKindName(k)) return k;
  throw InputError("unknown parameter kind '" + s + "'");
}

}  // namespace

std::string FormatModel(const model::LinearModel& m) {
  json j;
  j["format"] = "artiface-model";
  j["version"] = 1;
  j["recipe"] = m.recipe_name;
  j["unit"] = m.unit;
  j["dim"] = m.dim;
  j["points"] = m.point_names;
  json groups = json::object();
  for (const auto& [name, pts] : m.groups) groups[name] = pts;
  j["groups"] = groups;
  j["focus"] = m.focus;
  j["focus_coords"] = m.focus_coords;
  j["measures"] = m.measure_names;
  j["mean"] = Vec(m.mean);
  j["coefficients"] = Mat(m.coef);
  json params = json::array();
  for (const model::ParameterDef& d : m.params) {
    json p;
    p["name"] = d.name;
    p["step"] = d.step;
    p["kind"] = KindName(d.kind);
    p["offset"] = d.offset;
    p["scale"] = d.scale;
    p["sd"] = d.sd;
    if (!d.target_coords.empty()) p["target_coords"] = d.target_coords;
    switch (d.kind) {
      case StepSpec::Kind::kPca:
        p["source"] = d.source == model::Source::kOriginal ? "original" : "residual";
        p["component"] = d.component;
        p["eigenvalue"] = d.eigenvalue;
        p["loading_coords"] = d.loading_coords;
        p["loadings"] = Vec(d.loadings);
        break;
      case StepSpec::Kind::kMeasure:
        p["measure"] = d.measure;
        p["intercept"] = d.intercept;
        p["decorrelate_params"] = d.decorrelate_params;
        p["decorrelate_coef"] = Vec(d.decorrelate_coef);
        break;
      default:
        p["coords"] = d.coords;
        p["reference_angle"] = d.reference_angle;
    }
    params.push_back(p);
  }
  j["parameters"] = params;
  json t;
  t["ids"] = m.train_ids;
  t["params"] = Mat(m.train_params);
  t["total_variance"] = m.total_variance;
  t["initial_rms"] = m.initial_rms;
  json figs = json::array();
  for (const auto& f : m.figures)
    figs.push_back({{"param", f.param},
                    {"variance_pct", f.variance_pct},
                    {"cumulative_pct", f.cumulative_pct},
                    {"cumulative_rms", f.cumulative_rms},
                    {"cumulative_rms_point", Num(f.cumulative_rms_point)}});
  t["figures"] = figs;
  t["point_cov_data"] = Mat(m.point_cov_data);
  t["point_cov_residual"] = Mat(m.point_cov_residual);
  j["training"] = t;
  return j.dump(1) + "\n";
}

void SaveModel(const model::LinearModel& m, const std::filesystem::path& path) {
  WriteFileAtomically(path, FormatModel(m));
}

model::LinearModel ParseModel(const std::string& text, const std::string& source) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError(source + ": not valid JSON (" + std::string(e.what()) + ")");
  }
  if (!j.is_object() || j.value("format", "") != "artiface-model")
    throw InputError(source + ": not an Artiface model file (\"format\": \"artiface-model\" expected)");
  if (j.value("version", 0) != 1)
    throw InputError(source + ": model file version " + j.value("version", json(0)).dump() + " is not supported");
  model::LinearModel m;
  std::string field;
  try {
    field = "points";
    m.point_names = j.at("points").get<std::vector<std::string>>();
    field = "dim";
    m.dim = j.at("dim").get<int>();
    if (m.dim != 2 && m.dim != 3) throw InputError("dim must be 2 or 3");
    m.recipe_name = j.value("recipe", "");
    m.unit = j.value("unit", "");
    field = "groups";
    for (auto it = j.at("groups").begin(); it != j.at("groups").end(); ++it)
      m.groups[it.key()] = it->get<std::vector<int>>();
    m.focus = j.value("focus", "");
    field = "focus_coords";
    m.focus_coords = j.at("focus_coords").get<std::vector<int>>();
    m.measure_names = j.value("measures", std::vector<std::string>{});
    field = "mean";
    m.mean = ToVec(j.at("mean"));
    const Eigen::Index ncoords = static_cast<Eigen::Index>(m.point_names.size()) * m.dim;
    if (m.mean.size() != ncoords)
      throw InputError("mean has " + std::to_string(m.mean.size()) + " values for " + std::to_string(ncoords) + " coordinates");
    field = "parameters";
    for (const json& p : j.at("parameters")) {
      model::ParameterDef d;
      d.name = p.at("name").get<std::string>();
      d.step = p.at("step").get<int>();
      d.kind = KindFrom(p.at("kind").get<std::string>());
      d.offset = p.at("offset").get<double>();
      d.scale = p.at("scale").get<double>();
      d.sd = p.at("sd").get<double>();
      d.target_coords = p.value("target_coords", std::vector<int>{});
      switch (d.kind) {
        case StepSpec::Kind::kPca:
          d.source = p.at("source").get<std::string>() == "original" ? model::Source::kOriginal : model::Source::kResidual;
          d.component = p.at("component").get<int>();
          d.eigenvalue = p.at("eigenvalue").get<double>();
          d.loading_coords = p.at("loading_coords").get<std::vector<int>>();
          d.loadings = ToVec(p.at("loadings"));
          if (d.loadings.size() != static_cast<Eigen::Index>(d.loading_coords.size()))
            throw InputError("parameter '" + d.name + "': loadings and loading_coords differ in length");
          break;
        case StepSpec::Kind::kMeasure:
          d.measure = p.at("measure").get<std::string>();
          d.intercept = p.at("intercept").get<double>();
          d.decorrelate_params = p.at("decorrelate_params").get<std::vector<int>>();
          d.decorrelate_coef = ToVec(p.at("decorrelate_coef"));
          break;
        default:
          d.coords = p.at("coords").get<std::vector<int>>();
          d.reference_angle = p.at("reference_angle").get<double>();
      }
      for (int c : d.loading_coords) if (c < 0 || c >= ncoords) throw InputError("parameter '" + d.name + "': coordinate out of range");
      for (int c : d.coords) if (c < 0 || c >= ncoords) throw InputError("parameter '" + d.name + "': coordinate out of range");
      m.params.push_back(d);
    }
    field = "coefficients";
    m.coef = ToMat(j.at("coefficients"), static_cast<Eigen::Index>(m.params.size()));
    if (m.coef.rows() != ncoords) throw InputError("coefficients have " + std::to_string(m.coef.rows()) + " rows");
    field = "training";
    const json& t = j.at("training");
    m.train_ids = t.at("ids").get<std::vector<std::string>>();
    m.train_params = ToMat(t.at("params"), static_cast<Eigen::Index>(m.params.size()));
    m.total_variance = t.at("total_variance").get<double>();
    m.initial_rms = t.at("initial_rms").get<double>();
    for (const json& f : t.at("figures"))
      m.figures.push_back({f.at("param").get<std::string>(), f.at("variance_pct").get<double>(),
                           f.at("cumulative_pct").get<double>(), f.at("cumulative_rms").get<double>(),
                           FromNum(f.at("cumulative_rms_point"))});
    m.point_cov_data = ToMat(t.at("point_cov_data"), m.dim * m.dim);
    m.point_cov_residual = ToMat(t.at("point_cov_residual"), m.dim * m.dim);
  } catch (const InputError& e) {
    throw InputError(source + ": field '" + field + "': " + e.what());
  } catch (const json::exception& e) {
    throw InputError(source + ": field '" + field + "': " + e.what());
  }
  return m;
}

model::LinearModel LoadModel(const std::filesystem::path& path) {
  return ParseModel(ReadFile(path), path.string());
}

std::string FormatGroupPredictor(const model::GroupPredictor& gp, const std::vector<std::string>& point_names) {
  json j;
  j["format"] = "artiface-group-predictor";
  j["version"] = 1;
  j["from"] = gp.from_group;
  j["to"] = gp.to_group;
  j["dim"] = gp.dim;
  j["points"] = point_names;
  j["input_coords"] = gp.input_coords;
  j["output_coords"] = gp.output_coords;
  j["input_mean"] = Vec(gp.input_mean);
  j["output_mean"] = Vec(gp.output_mean);
  j["weights"] = Mat(gp.weights);
  j["lambda"] = gp.lambda;
  j["loo_rms"] = gp.loo_rms;
  j["loo_rms_point"] = gp.loo_rms_point;
  j["nested_loo_rms"] = gp.nested_loo_rms;
  j["baseline_rms"] = gp.baseline_rms;
  j["observations"] = gp.observations;
  j["dropped"] = gp.dropped;
  json curve = json::array();
  for (auto [l, r] : gp.curve) curve.push_back({l, r});
  j["curve"] = curve;
  return j.dump(1) + "\n";
}

model::GroupPredictor ParseGroupPredictor(const std::string& text, const std::string& source) {
  return ParseGroupPredictorFile(text, source).predictor;
}

GroupPredictorFile LoadGroupPredictor(const std::filesystem::path& path) {
  return ParseGroupPredictorFile(ReadFile(path), path.string());
}

GroupPredictorFile ParseGroupPredictorFile(const std::string& text, const std::string& source) {
  GroupPredictorFile file;
  model::GroupPredictor& gp = file.predictor;
  try {
    json j = json::parse(text);
    if (j.value("format", "") != "artiface-group-predictor")
      throw InputError("not a group predictor file");
    gp.from_group = j.at("from");
    gp.to_group = j.at("to");
    gp.dim = j.at("dim");
    gp.input_coords = j.at("input_coords").get<std::vector<int>>();
    gp.output_coords = j.at("output_coords").get<std::vector<int>>();
    gp.input_mean = ToVec(j.at("input_mean"));
    gp.output_mean = ToVec(j.at("output_mean"));
    gp.weights = ToMat(j.at("weights"), static_cast<Eigen::Index>(gp.input_coords.size()));
    gp.lambda = j.at("lambda");
    gp.loo_rms = j.at("loo_rms");
    gp.nested_loo_rms = j.at("nested_loo_rms");
    gp.baseline_rms = j.at("baseline_rms");
    gp.observations = j.at("observations");
    if (j.contains("points")) file.point_names = j.at("points").get<std::vector<std::string>>();
  } catch (const std::exception& e) {
    throw InputError(source + ": " + e.what());
  }
  return file;
}

}  // namespace artiface::formats
