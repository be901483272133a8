#include "human.hpp"

#include <cmath>
#include <cstdio>
#include <string>

namespace delaylab {

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  char b[48];
  // a value of one unit with two significant digits below 10, else whole
  auto in_unit = [&](double v, const char* unit) {
    const double one_decimal = std::round(v * 10) / 10;
    if (one_decimal < 10) std::snprintf(b, sizeof b, "%.1f %s", one_decimal, unit);
    else std::snprintf(b, sizeof b, "%.0f %s", std::round(v), unit);
    return std::string(b);
  };
  if (s == 0) return "0 s";
  if (s < 0.5e-6) return "less than 1 µs";
  if (std::round(s * 1e7) < 1e4) return in_unit(s * 1e6, "µs");  // below 999.95 µs
  if (std::round(s * 1e4) < 1e4) return in_unit(s * 1e3, "ms");
  if (std::round(s) < 60) return in_unit(s, "s");
  const long whole = std::lround(s);
  if (whole < 3600) {
    std::snprintf(b, sizeof b, "%ld min %ld s", whole / 60, whole % 60);
    return b;
  }
  const long minutes = std::lround(s / 60);
  std::snprintf(b, sizeof b, "%ld h %ld min", minutes / 60, minutes % 60);
  return b;
}

std::string format_number(double v, int significant) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  if (v == 0) return "0";
  char b[64];
  const double a = std::fabs(v);
  if (a >= 1e-4 && a < 1e6) {
    // %g switches to exponents by its own rule; %f with the digits the magnitude needs does not
    const int magnitude = static_cast<int>(std::floor(std::log10(a)));
    const int decimals = std::max(0, significant - 1 - magnitude);
    std::snprintf(b, sizeof b, "%.*f", decimals, v);
    std::string s = b;
    if (s.find('.') != std::string::npos) {
      s.erase(s.find_last_not_of('0') + 1);
      if (s.back() == '.') s.pop_back();
    }
    return s;
  }
  std::snprintf(b, sizeof b, "%.*e", std::max(0, significant - 1), v);
  std::string s = b;  // "1.500e-05"
  const auto e = s.find('e');
  std::string mantissa = s.substr(0, e), exponent = s.substr(e + 1);
  if (mantissa.find('.') != std::string::npos) {
    mantissa.erase(mantissa.find_last_not_of('0') + 1);
    if (mantissa.back() == '.') mantissa.pop_back();
  }
  const bool negative = exponent[0] == '-';
  exponent.erase(0, exponent.find_first_not_of("+-0"));
  return mantissa + "e" + (negative ? "-" : "") + exponent;
}

}  // namespace delaylab
