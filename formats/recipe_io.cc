#include "formats/recipe_io.h"

#include <set>

#include <nlohmann/json.hpp>

#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::formats {
namespace {

using nlohmann::json;
using model::StepSpec;

// The paper's two analyses. Point groups follow the station's naming (docs/formats.md):
// the lower incisor `incisor`, lip points `lip01..lip30`, skin beads `skin01..skin32`.
constexpr const char* kAvRecipe = R"({
  "name": "av",
  "description": "Guided PCA in the order jaw1, lip1-lip3, jaw2, skin1: the articulatory (AV) analysis",
  "groups": {
    "incisor": {"prefix": "incisor"},
    "lips": {"prefix": "lip"},
    "skin": {"prefix": "skin"}
  },
  "steps": [
    {"type": "pca", "group": "incisor", "source": "original", "components": [1], "params": ["jaw1"]},
    {"type": "pca", "group": "lips", "params": ["lip1", "lip2", "lip3"]},
    {"type": "pca", "group": "incisor", "source": "original", "components": [2], "params": ["jaw2"]},
    {"type": "pca", "group": "skin", "params": ["skin1"]}
  ]
})";

constexpr const char* kMsRecipe = R"({
  "name": "ms",
  "description": "Guided analysis driven by the measures JawHei, ProTop, LipHei, LipTop, JawAdv, then skin: the MS analysis",
  "groups": {
    "incisor": {"prefix": "incisor"},
    "lips": {"prefix": "lip"},
    "skin": {"prefix": "skin"}
  },
  "steps": [
    {"type": "measure", "column": "JawHei", "param": "ZJH"},
    {"type": "measure", "column": "ProTop", "param": "ZLP"},
    {"type": "measure", "column": "LipHei", "param": "ZLH"},
    {"type": "measure", "column": "LipTop", "param": "ZLV", "decorrelate": ["ZJH", "ZLP", "ZLH"]},
    {"type": "measure", "column": "JawAdv", "param": "ZJA", "decorrelate": ["ZJH"]},
    {"type": "pca", "group": "skin", "params": ["ZSK"]}
  ]
})";

std::vector<int> ParseAxes(const json& v, const std::string& where) {
  if (!v.is_string()) throw InputError(where + ": axes must be a string such as \"xy\"");
  std::vector<int> axes;
  for (char c : v.get<std::string>()) {
    if (c < 'x' || c > 'z') throw InputError(where + ": unknown axis '" + std::string(1, c) + "'");
    axes.push_back(c - 'x');
  }
  if (axes.empty()) throw InputError(where + ": empty axes");
  return axes;
}

int ParseAxis(const json& v, const std::string& where) {
  const std::vector<int> a = ParseAxes(v, where);
  if (a.size() != 1) throw InputError(where + ": one axis expected (x, y or z)");
  return a[0];
}

model::PointRef ParsePointRef(const json& v, const std::string& where) {
  model::PointRef ref;
  if (v.is_string()) {
    ref.name = v.get<std::string>();
    return ref;
  }
  if (v.is_object() && v.contains("group") && v.contains("closest_mean")) {
    ref.group = v["group"].get<std::string>();
    const json& cm = v["closest_mean"];
    if (!cm.contains("axis") || !cm.contains("value") || !cm["value"].is_number())
      throw InputError(where + ": closest_mean needs \"axis\" and a numeric \"value\"");
    ref.axis = ParseAxis(cm["axis"], where);
    ref.value = cm["value"].get<double>();
    return ref;
  }
  throw InputError(where + ": a point is a name or {\"group\": G, \"closest_mean\": {\"axis\": A, \"value\": V}}");
}

StepSpec ParseStep(const json& s, const std::string& where) {
  if (!s.is_object()) throw InputError(where + ": a step is a JSON object");
  static const std::set<std::string> known{"type", "param", "params", "scale", "target", "group",
                                           "axes", "source", "components", "column", "decorrelate",
                                           "point", "points", "axis", "from", "to", "plane", "note"};
  for (auto it = s.begin(); it != s.end(); ++it)
    if (!known.count(it.key())) throw InputError(where + ": unknown field '" + it.key() + "'");
  if (!s.contains("type") || !s["type"].is_string()) throw InputError(where + ": missing \"type\"");
  StepSpec st;
  const std::string type = s["type"];
  if (type == "pca") st.kind = StepSpec::Kind::kPca;
  else if (type == "measure") st.kind = StepSpec::Kind::kMeasure;
  else if (type == "coordinate") st.kind = StepSpec::Kind::kCoordinate;
  else if (type == "mean") st.kind = StepSpec::Kind::kMeanCoordinate;
  else if (type == "angle") st.kind = StepSpec::Kind::kAngle;
  else throw InputError(where + ": unknown type '" + type + "' (pca, measure, coordinate, mean, angle)");

  if (s.contains("param")) st.params.push_back(s["param"].get<std::string>());
  if (s.contains("params"))
    for (const auto& p : s["params"]) st.params.push_back(p.get<std::string>());
  if (st.params.empty()) throw InputError(where + ": \"param\" or \"params\" is required");
  if (s.contains("scale")) {
    const std::string sc = s["scale"];
    if (sc == "unit") st.scaling = model::Scaling::kUnitVariance;
    else if (sc == "none") st.scaling = model::Scaling::kNone;
    else throw InputError(where + ": scale must be \"unit\" or \"none\"");
  }
  if (s.contains("target")) st.target = s["target"].get<std::string>();
  auto require = [&](const char* key) -> const json& {
    if (!s.contains(key)) throw InputError(where + ": a " + type + " step needs \"" + key + "\"");
    return s[key];
  };
  switch (st.kind) {
    case StepSpec::Kind::kPca:
      st.group = require("group").get<std::string>();
      if (s.contains("axes")) st.axes = ParseAxes(s["axes"], where);
      if (s.contains("source")) {
        const std::string src = s["source"];
        if (src == "residual") st.source = model::Source::kResidual;
        else if (src == "original") st.source = model::Source::kOriginal;
        else throw InputError(where + ": source must be \"residual\" or \"original\"");
      }
      if (s.contains("components"))
        for (const auto& c : s["components"]) {
          if (!c.is_number_integer() || c.get<int>() < 1)
            throw InputError(where + ": components are positive integers");
          st.components.push_back(c.get<int>());
        }
      break;
    case StepSpec::Kind::kMeasure:
      st.column = require("column").get<std::string>();
      if (s.contains("decorrelate"))
        for (const auto& p : s["decorrelate"]) st.decorrelate.push_back(p.get<std::string>());
      break;
    case StepSpec::Kind::kCoordinate:
      st.points.push_back(ParsePointRef(require("point"), where));
      st.axis = ParseAxis(require("axis"), where);
      break;
    case StepSpec::Kind::kMeanCoordinate:
      for (const auto& p : require("points")) st.points.push_back(ParsePointRef(p, where));
      st.axis = ParseAxis(require("axis"), where);
      break;
    case StepSpec::Kind::kAngle: {
      st.points.push_back(ParsePointRef(require("from"), where));
      st.points.push_back(ParsePointRef(require("to"), where));
      const std::vector<int> plane = s.contains("plane") ? ParseAxes(s["plane"], where) : std::vector<int>{0, 1};
      if (plane.size() != 2 || plane[0] == plane[1]) throw InputError(where + ": plane is two axes, e.g. \"xy\"");
      st.plane_axes[0] = plane[0];
      st.plane_axes[1] = plane[1];
      break;
    }
  }
  return st;
}

model::GroupSpec ParseGroup(const std::string& name, const json& g, const std::string& where) {
  model::GroupSpec spec;
  spec.name = name;
  if (g.is_array()) {
    for (const auto& e : g) spec.points.push_back(e.get<std::string>());
  } else if (g.is_object() && g.contains("prefix")) {
    spec.prefix = g["prefix"].get<std::string>();
  } else if (g.is_object() && g.contains("points")) {
    for (const auto& e : g["points"]) spec.points.push_back(e.get<std::string>());
  } else if (g.is_string() && g.get<std::string>() == "all") {
    spec.all = true;
  } else {
    throw InputError(where + ": group '" + name + "' must be a list of point names, {\"prefix\": P} or \"all\"");
  }
  return spec;
}

}  // namespace

std::string BuiltinRecipeText(const std::string& name) {
  if (name == "av") return kAvRecipe;
  if (name == "ms") return kMsRecipe;
  return {};
}

LoadedRecipe ParseRecipe(const std::string& text, const std::string& source,
                         const std::filesystem::path& base_dir) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    int line = 1;
    for (size_t k = 0; k < e.byte && k < text.size(); ++k) line += text[k] == '\n';
    throw InputError(source + ":" + std::to_string(line) + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) throw InputError(source + ": a recipe is a JSON object");
  LoadedRecipe out;
  model::Recipe& r = out.recipe;
  r.source_name = source;
  try {
    static const std::set<std::string> known{"name", "description", "groups", "groups_file", "focus",
                                             "steps", "unit", "note"};
    for (auto it = j.begin(); it != j.end(); ++it)
      if (!known.count(it.key())) throw InputError(source + ": unknown field '" + it.key() + "'");
    r.name = j.value("name", std::filesystem::path(source).stem().string());
    r.description = j.value("description", "");
    r.focus = j.value("focus", "");
    out.unit = j.value("unit", "");
    if (j.contains("groups_file")) {
      std::filesystem::path gf = j["groups_file"].get<std::string>();
      out.groups_file = gf.is_absolute() ? gf : base_dir / gf;
    }
    if (j.contains("groups")) {
      if (!j["groups"].is_object()) throw InputError(source + ": \"groups\" is an object");
      for (auto it = j["groups"].begin(); it != j["groups"].end(); ++it)
        r.groups.push_back(ParseGroup(it.key(), *it, source));
    }
    if (!j.contains("steps") || !j["steps"].is_array() || j["steps"].empty())
      throw InputError(source + ": \"steps\" must be a non-empty list");
    int k = 0;
    for (const auto& s : j["steps"]) {
      ++k;
      StepSpec st = ParseStep(s, source + ": step " + std::to_string(k));
      r.steps.push_back(std::move(st));
    }
  } catch (const json::exception& e) {
    throw InputError(source + ": wrong type of value (" + std::string(e.what()) + ")");
  }
  return out;
}

LoadedRecipe LoadRecipe(const std::string& name_or_path) {
  const std::string builtin = BuiltinRecipeText(name_or_path);
  if (!builtin.empty()) return ParseRecipe(builtin, "built-in recipe '" + name_or_path + "'");
  const std::filesystem::path p(name_or_path);
  if (!std::filesystem::exists(p))
    throw InputError(name_or_path + ": no such recipe file (built-in recipes: av, ms)");
  return ParseRecipe(ReadFile(p), p.string(), p.parent_path());
}

}  // namespace artiface::formats
