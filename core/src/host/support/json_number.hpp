// A number in delaylab's JSON (summary.json, --json): JSON has no NaN or
// infinity, so a value that is not finite is null.
#pragma once

#include <nlohmann/json.hpp>

#include <cmath>

namespace delaylab {

inline nlohmann::json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

}  // namespace delaylab
