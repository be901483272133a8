#include "csv_read.hpp"

#include <delaylab/errors.hpp>

namespace delaylab {

std::vector<std::vector<std::string>> csv_rows(std::string_view text, const std::string& what) {
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> row;
  std::string field;
  bool quoted = false, any = false;  // `any`: the row has begun
  std::size_t line = 1;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') field += '"', ++i;
      else if (c == '"') quoted = false;
      else field += c, line += c == '\n';
      continue;
    }
    any = true;
    if (c == '"') quoted = true;
    else if (c == ',') row.push_back(std::move(field)), field.clear();
    else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      row.push_back(std::move(field)), field.clear();
      rows.push_back(std::move(row)), row.clear();
      any = false;
      ++line;
    } else field += c;
  }
  if (quoted) throw ConfigError(what + ": line " + std::to_string(line) + ": a quoted field is not closed");
  if (any) row.push_back(std::move(field)), rows.push_back(std::move(row));
  return rows;
}

}  // namespace delaylab
