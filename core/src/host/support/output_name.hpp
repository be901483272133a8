// The rule for the name of an output folder (out/<name>): an experiment's
// name, a suite member's, or --out's last part.
#pragma once

#include <string>
#include <string_view>

namespace delaylab {

// Why `name` cannot be the name of an output folder (out/<name>), or "" if
// it can: a name is empty, starts with '.' (., .., hidden), holds / or \ or
// a control character, is longer than 100 bytes, or is not UTF-8.
std::string output_name_problem(std::string_view name);

}  // namespace delaylab
