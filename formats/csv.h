// RFC 4180 CSV: comma-separated fields, optional double quotes ("" inside quotes is a
// quote), records on one or more lines. Kept small and our own so that every error can
// name the file, line and column (see docs/formats.md for why no library is used).
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace artiface::formats {

struct CsvRecord {
  int line = 0;                      ///< 1-based line where the record starts
  std::vector<std::string> fields;
};

/// Parses CSV text. Throws InputError naming `source` and the line on an unterminated
/// quote or a stray quote. Blank lines are skipped; a UTF-8 byte-order mark is ignored.
std::vector<CsvRecord> ParseCsv(std::string_view text, const std::string& source);

/// Quotes a field if it needs it.
std::string CsvEscape(std::string_view field);

/// Formats a double so that it reads back exactly (shortest round-trip form); NaN -> "".
std::string FormatNumber(double v);

/// Parses a whole field as a number. Returns false if it is not one. `finite` is false for
/// "nan", "inf" and the like (which parse).
bool ParseNumber(std::string_view field, double* value, bool* finite);

/// Builds a CSV document row by row.
class CsvWriter {
 public:
  void Row(const std::vector<std::string>& fields);
  const std::string& str() const { return out_; }

 private:
  std::string out_;
};

}  // namespace artiface::formats
