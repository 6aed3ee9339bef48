// Internal helpers of calib/ for reading JSON files with messages that name the file, the
// line and the field at fault. Not part of the public API of the module.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace artiface::calib::internal {

/// Parses `text` as JSON; throws InputError naming `file`, line and column on a syntax error.
nlohmann::json ParseJson(const std::string& text, const std::filesystem::path& file);

/// Reads and parses a JSON file (InputError if unreadable or malformed).
nlohmann::json ReadJsonFile(const std::filesystem::path& file);

/// Field access that throws InputError "<file>: field <path>: <what is wrong>".
class Fields {
 public:
  explicit Fields(std::filesystem::path file) : file_(std::move(file)) {}

  const nlohmann::json& Object(const nlohmann::json& parent, const std::string& key,
                               const std::string& path) const;
  double Number(const nlohmann::json& parent, const std::string& key,
                const std::string& path) const;
  int Integer(const nlohmann::json& parent, const std::string& key, const std::string& path) const;
  std::string String(const nlohmann::json& parent, const std::string& key,
                     const std::string& path) const;
  /// An array of exactly `n` numbers (n < 0: any length).
  std::vector<double> Numbers(const nlohmann::json& parent, const std::string& key,
                              const std::string& path, int n) const;
  [[noreturn]] void Fail(const std::string& path, const std::string& what) const;

 private:
  std::filesystem::path file_;
};

}  // namespace artiface::calib::internal
