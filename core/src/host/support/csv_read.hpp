// CSV as delaylab writes it (RFC 4180, csv.hpp), read back: `delaylab diff`
// compares two runs' plot data and cells.csv.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace delaylab {

// The rows of `text`, each a list of fields: quoted fields may hold commas,
// doubled quotes and line breaks; a final line break ends the last row.
// Throws ConfigError naming `what` (the file) at a quote left open.
std::vector<std::vector<std::string>> csv_rows(std::string_view text, const std::string& what);

}  // namespace delaylab
