#include "calib/json_fields.h"

#include <algorithm>
#include <cmath>

#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::calib::internal {

nlohmann::json ParseJson(const std::string& text, const std::filesystem::path& file) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    const size_t byte = std::min<size_t>(e.byte > 0 ? e.byte - 1 : 0, text.size());
    const size_t line =
        1 + static_cast<size_t>(std::count(text.begin(), text.begin() + byte, '\n'));
    const size_t last_nl = text.rfind('\n', byte == 0 ? 0 : byte - 1);
    const size_t column = last_nl == std::string::npos ? byte + 1 : byte - last_nl;
    throw InputError(file.string() + ":" + std::to_string(line) + ":" + std::to_string(column) +
                     ": malformed JSON (" + e.what() + ")");
  }
}

nlohmann::json ReadJsonFile(const std::filesystem::path& file) {
  return ParseJson(ReadFile(file), file);
}

void Fields::Fail(const std::string& path, const std::string& what) const {
  throw InputError(file_.string() + ": field '" + path + "': " + what);
}

const nlohmann::json& Fields::Object(const nlohmann::json& parent, const std::string& key,
                                     const std::string& path) const {
  if (!parent.contains(key)) Fail(path, "missing");
  const nlohmann::json& v = parent.at(key);
  if (!v.is_object()) Fail(path, "expected an object");
  return v;
}

double Fields::Number(const nlohmann::json& parent, const std::string& key,
                      const std::string& path) const {
  if (!parent.contains(key)) Fail(path, "missing");
  const nlohmann::json& v = parent.at(key);
  if (!v.is_number()) Fail(path, "expected a number, found " + v.dump());
  const double x = v.get<double>();
  if (!std::isfinite(x)) Fail(path, "not finite");
  return x;
}

int Fields::Integer(const nlohmann::json& parent, const std::string& key,
                    const std::string& path) const {
  if (!parent.contains(key)) Fail(path, "missing");
  const nlohmann::json& v = parent.at(key);
  if (!v.is_number_integer()) Fail(path, "expected an integer, found " + v.dump());
  return v.get<int>();
}

std::string Fields::String(const nlohmann::json& parent, const std::string& key,
                           const std::string& path) const {
  if (!parent.contains(key)) Fail(path, "missing");
  const nlohmann::json& v = parent.at(key);
  if (!v.is_string()) Fail(path, "expected a string, found " + v.dump());
  return v.get<std::string>();
}

std::vector<double> Fields::Numbers(const nlohmann::json& parent, const std::string& key,
                                    const std::string& path, int n) const {
  if (!parent.contains(key)) Fail(path, "missing");
  const nlohmann::json& v = parent.at(key);
  if (!v.is_array()) Fail(path, "expected an array of numbers");
  if (n >= 0 && static_cast<int>(v.size()) != n) {
    Fail(path, "expected " + std::to_string(n) + " numbers, found " + std::to_string(v.size()));
  }
  std::vector<double> out;
  for (const auto& x : v) {
    if (!x.is_number()) Fail(path, "expected numbers, found " + x.dump());
    out.push_back(x.get<double>());
    if (!std::isfinite(out.back())) Fail(path, "not finite");
  }
  return out;
}

}  // namespace artiface::calib::internal
