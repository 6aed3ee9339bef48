#include "formats/table_io.h"

#include <array>
#include <limits>
#include <map>
#include <regex>
#include <set>

#include <nlohmann/json.hpp>

#include "formats/csv.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::formats {
namespace {

std::string At(const std::string& source, int line, const std::string& column) {
  return source + ":" + std::to_string(line) + ": column '" + column + "'";
}

}  // namespace

model::Observations ParseObservations(const std::string& text, const std::string& source) {
  const std::vector<CsvRecord> records = ParseCsv(text, source);
  if (records.empty()) throw InputError(source + ": empty file (a header row is expected)");
  const std::vector<std::string>& header = records[0].fields;
  const size_t ncol = header.size();
  {
    std::set<std::string> seen;
    for (size_t c = 0; c < ncol; ++c) {
      if (header[c].empty())
        throw InputError(source + ":" + std::to_string(records[0].line) + ": column " +
                         std::to_string(c + 1) + " has no name");
      if (!seen.insert(header[c]).second)
        throw InputError(source + ":" + std::to_string(records[0].line) + ": column '" + header[c] +
                         "' appears twice");
    }
  }
  if (records.size() < 2) throw InputError(source + ": no observation (only a header row)");
  for (size_t r = 1; r < records.size(); ++r)
    if (records[r].fields.size() != ncol)
      throw InputError(source + ":" + std::to_string(records[r].line) + ": " +
                       std::to_string(records[r].fields.size()) + " fields, but the header has " +
                       std::to_string(ncol));

  size_t id_col = 0;
  for (size_t c = 0; c < ncol; ++c)
    if (header[c] == "id") id_col = c;

  // Classify the columns.
  enum class Kind { kId, kCoord, kText, kMeasure };
  std::vector<Kind> kind(ncol, Kind::kMeasure);
  std::vector<int> coord_point(ncol, -1), coord_axis(ncol, -1);
  model::Observations obs;
  obs.source_name = source;
  std::map<std::string, std::array<int, 3>> point_axes;  // column of each axis, -1 if absent
  static const std::regex coord_re("^(.+)_([xyz])$");
  for (size_t c = 0; c < ncol; ++c) {
    if (c == id_col) {
      kind[c] = Kind::kId;
      continue;
    }
    std::smatch mt;
    if (std::regex_match(header[c], mt, coord_re)) {
      kind[c] = Kind::kCoord;
      const std::string point = mt[1];
      if (!point_axes.count(point)) {
        point_axes[point] = {-1, -1, -1};
        obs.point_names.push_back(point);
      }
      coord_axis[c] = mt[2].str()[0] - 'x';
      point_axes[point][static_cast<size_t>(coord_axis[c])] = static_cast<int>(c);
      continue;
    }
    // Text if named label or if the first non-empty cell is not a number.
    bool text_col = header[c] == "label";
    if (!text_col) {
      for (size_t r = 1; r < records.size(); ++r) {
        const std::string& f = records[r].fields[c];
        if (f.empty()) continue;
        double v;
        bool fin;
        text_col = !ParseNumber(f, &v, &fin);
        break;
      }
    }
    kind[c] = text_col ? Kind::kText : Kind::kMeasure;
  }
  // Dimension: 3 if any point has a z.
  obs.dim = 2;
  for (const auto& [name, ax] : point_axes)
    if (ax[2] >= 0) obs.dim = 3;
  for (const auto& [name, ax] : point_axes)
    for (int a = 0; a < obs.dim; ++a)
      if (ax[static_cast<size_t>(a)] < 0)
        throw InputError(source + ": point '" + name + "' has no column " + name + "_" +
                         std::string(1, "xyz"[a]) + " (every point needs all " +
                         std::to_string(obs.dim) + " coordinates)");
  std::map<std::string, int> point_index;
  for (size_t p = 0; p < obs.point_names.size(); ++p) point_index[obs.point_names[p]] = static_cast<int>(p);
  for (size_t c = 0; c < ncol; ++c)
    if (kind[c] == Kind::kCoord) {
      std::smatch mt;
      std::regex_match(header[c], mt, coord_re);
      coord_point[c] = point_index[mt[1]];
    }
  std::vector<size_t> measure_cols, text_cols;
  for (size_t c = 0; c < ncol; ++c) {
    if (kind[c] == Kind::kMeasure) {
      measure_cols.push_back(c);
      obs.measure_names.push_back(header[c]);
    } else if (kind[c] == Kind::kText) {
      text_cols.push_back(c);
      obs.text_columns.push_back({header[c], {}});
    }
  }

  const auto n = static_cast<Eigen::Index>(records.size() - 1);
  obs.coords.setConstant(n, static_cast<Eigen::Index>(obs.point_names.size()) * obs.dim,
                         std::numeric_limits<double>::quiet_NaN());
  obs.measures.setConstant(n, static_cast<Eigen::Index>(measure_cols.size()),
                           std::numeric_limits<double>::quiet_NaN());
  std::map<std::string, int> id_line;
  for (Eigen::Index i = 0; i < n; ++i) {
    const CsvRecord& rec = records[static_cast<size_t>(i) + 1];
    const std::string& id = rec.fields[id_col];
    if (id.empty()) throw InputError(At(source, rec.line, header[id_col]) + ": empty id");
    auto [it, fresh] = id_line.emplace(id, rec.line);
    if (!fresh)
      throw InputError(At(source, rec.line, header[id_col]) + ": id '" + id +
                       "' already used on line " + std::to_string(it->second));
    obs.ids.push_back(id);
    obs.source_lines.push_back(rec.line);
    auto number = [&](size_t c) {
      const std::string& f = rec.fields[c];
      double v = std::numeric_limits<double>::quiet_NaN();
      if (f.empty()) return v;
      bool fin = false;
      if (!ParseNumber(f, &v, &fin))
        throw InputError(At(source, rec.line, header[c]) + ": '" + f + "' is not a number");
      if (!fin)
        throw InputError(At(source, rec.line, header[c]) + ": non-finite number '" + f +
                         "' (leave the cell empty for a missing value)");
      return v;
    };
    for (size_t c = 0; c < ncol; ++c)
      if (kind[c] == Kind::kCoord) obs.coords(i, coord_point[c] * obs.dim + coord_axis[c]) = number(c);
    for (size_t k = 0; k < measure_cols.size(); ++k)
      obs.measures(i, static_cast<Eigen::Index>(k)) = number(measure_cols[k]);
    for (size_t k = 0; k < text_cols.size(); ++k) obs.text_columns[k].second.push_back(rec.fields[text_cols[k]]);
  }
  return obs;
}

model::Observations ReadObservations(const std::filesystem::path& path) {
  return ParseObservations(ReadFile(path), path.string());
}

std::string FormatObservations(const model::Observations& obs) {
  CsvWriter w;
  std::vector<std::string> head{"id"};
  for (const auto& [name, col] : obs.text_columns) head.push_back(name);
  for (const std::string& p : obs.point_names)
    for (int a = 0; a < obs.dim; ++a) head.push_back(p + "_" + std::string(1, "xyz"[a]));
  for (const std::string& m : obs.measure_names) head.push_back(m);
  w.Row(head);
  for (int i = 0; i < obs.num_observations(); ++i) {
    std::vector<std::string> row{obs.ids[static_cast<size_t>(i)]};
    for (const auto& [name, col] : obs.text_columns) row.push_back(col[static_cast<size_t>(i)]);
    for (Eigen::Index c = 0; c < obs.coords.cols(); ++c) row.push_back(FormatNumber(obs.coords(i, c)));
    for (Eigen::Index c = 0; c < obs.measures.cols(); ++c) row.push_back(FormatNumber(obs.measures(i, c)));
    w.Row(row);
  }
  return w.str();
}

std::string ReadGroupsFile(const std::filesystem::path& path, model::Observations& obs) {
  const std::string src = path.string();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadFile(path));
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(src + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw InputError(src + ": a JSON object of groups is expected");
  const bool one_based = j.value("points_are_1_based", true);
  std::string units = j.contains("units") && j["units"].is_string() ? j["units"].get<std::string>() : "";
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() == "points_are_1_based" || it.key() == "units") continue;
    std::vector<int> pts;
    auto add = [&](const nlohmann::json& e) {
      if (e.is_number_integer()) {
        const int idx = e.get<int>() - (one_based ? 1 : 0);
        if (idx < 0 || idx >= obs.num_points())
          throw InputError(src + ": group '" + it.key() + "': point index " + e.dump() +
                           " outside 1.." + std::to_string(obs.num_points()) + " of " + obs.source_name);
        pts.push_back(idx);
      } else if (e.is_string()) {
        const int idx = obs.PointIndex(e.get<std::string>());
        if (idx < 0)
          throw InputError(src + ": group '" + it.key() + "': unknown point '" + e.get<std::string>() + "'");
        pts.push_back(idx);
      } else {
        throw InputError(src + ": group '" + it.key() + "': entries must be point names or indices");
      }
    };
    if (it->is_array()) {
      for (const auto& e : *it) add(e);
    } else {
      add(*it);
    }
    obs.groups[it.key()] = pts;
  }
  return units;
}

}  // namespace artiface::formats
