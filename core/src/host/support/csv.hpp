// CSV as RFC 4180 writes it, for every CSV file delaylab writes (cells.csv,
// the data behind each plot, traces): a field that holds a comma, a double
// quote or a line break is quoted, and its quotes are doubled; lines end in
// "\n". A reader (Python's csv, pandas, a spreadsheet) then finds the
// header's number of columns in every row, whatever a label or a coordinate
// (a list-valued axis: "[0.5, 0.2]") holds.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace delaylab {

// `field`, quoted when it needs to be.
std::string csv_field(std::string_view field);
// The same, appended to `out`.
void append_csv_field(std::string& out, std::string_view field);

// The fields joined by commas, each quoted when it needs to be, and "\n".
std::string csv_line(const std::vector<std::string>& fields);

}  // namespace delaylab
