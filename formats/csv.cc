#include "formats/csv.h"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "util/error.h"

namespace artiface::formats {

std::vector<CsvRecord> ParseCsv(std::string_view text, const std::string& source) {
  if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);
  std::vector<CsvRecord> records;
  size_t i = 0;
  int line = 1;
  const size_t n = text.size();
  while (i < n) {
    CsvRecord rec;
    rec.line = line;
    std::string field;
    bool in_quotes = false, quoted = false, record_done = false;
    while (!record_done) {
      if (i >= n) {
        if (in_quotes)
          throw InputError(source + ":" + std::to_string(rec.line) + ": unterminated quoted field");
        rec.fields.push_back(std::move(field));
        break;
      }
      const char c = text[i];
      if (in_quotes) {
        if (c == '"') {
          if (i + 1 < n && text[i + 1] == '"') {
            field += '"';
            i += 2;
          } else {
            in_quotes = false;
            ++i;
          }
        } else {
          if (c == '\n') ++line;
          field += c;
          ++i;
        }
        continue;
      }
      switch (c) {
        case ',':
          rec.fields.push_back(std::move(field));
          field.clear();
          quoted = false;
          ++i;
          break;
        case '\r':
          ++i;
          break;
        case '\n':
          rec.fields.push_back(std::move(field));
          ++line;
          ++i;
          record_done = true;
          break;
        case '"':
          if (!field.empty() || quoted)
            throw InputError(source + ":" + std::to_string(line) + ": field " +
                             std::to_string(rec.fields.size() + 1) + ": stray quote");
          in_quotes = quoted = true;
          ++i;
          break;
        default:
          if (quoted)
            throw InputError(source + ":" + std::to_string(line) + ": field " +
                             std::to_string(rec.fields.size() + 1) + ": text after a closing quote");
          field += c;
          ++i;
      }
    }
    const bool blank = rec.fields.size() == 1 && rec.fields[0].empty();
    if (!blank) records.push_back(std::move(rec));
  }
  return records;
}

std::string CsvEscape(std::string_view field) {
  if (field.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(field);
  std::string out = "\"";
  for (char c : field) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string FormatNumber(double v) {
  if (std::isnan(v)) return "";
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

bool ParseNumber(std::string_view f, double* value, bool* finite) {
  while (!f.empty() && (f.front() == ' ' || f.front() == '\t')) f.remove_prefix(1);
  while (!f.empty() && (f.back() == ' ' || f.back() == '\t')) f.remove_suffix(1);
  if (f.empty()) return false;
  if (f.front() == '+') f.remove_prefix(1);
  double v = 0;
  auto res = std::from_chars(f.data(), f.data() + f.size(), v);
  if (res.ec == std::errc::result_out_of_range) {
    *value = v;
    *finite = false;
    return true;
  }
  if (res.ec != std::errc() || res.ptr != f.data() + f.size()) return false;
  *value = v;
  *finite = std::isfinite(v);
  return true;
}

void CsvWriter::Row(const std::vector<std::string>& fields) {
  for (size_t k = 0; k < fields.size(); ++k) {
    if (k) out_ += ',';
    out_ += CsvEscape(fields[k]);
  }
  out_ += '\n';
}

}  // namespace artiface::formats
