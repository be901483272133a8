// Parameter values as delaylab writes them (format_value, params.hpp): in
// describe, plugins.md, messages and tuned.toml. The shortest digits that
// read back exactly, in the form a person writes: "10.0", never "1e+01".
#include <delaylab/params.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>

using delaylab::format_value;
using delaylab::ParamValue;

namespace {
std::string text(double v) { return format_value(ParamValue(v)); }
}  // namespace

TEST_CASE("format_value writes a number in the shortest form that reads back, fixed where a person would") {
  CHECK(text(10.0) == "10.0");
  CHECK(text(50.0) == "50.0");
  CHECK(text(0.0) == "0.0");
  CHECK(text(-1.36) == "-1.36");
  CHECK(text(14.2) == "14.2");
  CHECK(text(0.0001) == "0.0001");
  CHECK(text(123456.5) == "123456.5");
  CHECK(text(1e-5) == "1e-05");
  CHECK(text(1e20) == "1e+20");
  CHECK(text(0.1 + 0.2) == "0.30000000000000004");
  CHECK(text(std::numeric_limits<double>::infinity()) == "inf");
  for (const double v : {10.0, 1e-4, 1e-5, 0.1 + 0.2, 1.0 / 3.0, 6.02214076e23, -2.5e-300, 4503599627370497.0})
    CHECK(std::stod(text(v)) == v);
  CHECK(format_value(ParamValue(std::vector<double>{10.0, 0.5})) == "[10.0, 0.5]");
}
