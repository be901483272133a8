// Durations and numbers as a person writes them (human.hpp).
#include "human.hpp"

#include <catch2/catch.hpp>

#include <cmath>

using delaylab::format_duration;
using delaylab::format_number;

TEST_CASE("human: durations in the unit that reads best", "[human]") {
  CHECK(format_duration(3.3865e-06) == "3.4 µs");
  CHECK(format_duration(0.0047) == "4.7 ms");
  CHECK(format_duration(0.0384) == "38 ms");
  CHECK(format_duration(0.99996) == "1.0 s");  // rounds up into the next unit, not "1000 ms"
  CHECK(format_duration(1.76138) == "1.8 s");
  CHECK(format_duration(12.4) == "12 s");
  CHECK(format_duration(59.6) == "1 min 0 s");
  CHECK(format_duration(125.2) == "2 min 5 s");
  CHECK(format_duration(3780) == "1 h 3 min");
  CHECK(format_duration(1e-9) == "less than 1 µs");
  CHECK(format_duration(0) == "0 s");
  CHECK(format_duration(std::nan("")) == "?");
}

TEST_CASE("human: numbers without float noise or needless exponents", "[human]") {
  CHECK(format_number(10) == "10");
  CHECK(format_number(0.01) == "0.01");
  CHECK(format_number(1e-4) == "0.0001");
  CHECK(format_number(1e-5) == "1e-5");
  CHECK(format_number(3.1622776601683795e-4) == "0.0003162");
  CHECK(format_number(-1.36) == "-1.36");
  CHECK(format_number(14.2) == "14.2");
  CHECK(format_number(0.1 + 0.2) == "0.3");
  CHECK(format_number(2.5e6) == "2.5e6");
  CHECK(format_number(1.76138) == "1.761");
  CHECK(format_number(0.1181, 4) == "0.1181");
  CHECK(format_number(0) == "0");
  CHECK(format_number(-INFINITY) == "-inf");
}
