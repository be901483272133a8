// Numbers and durations as a person writes them, for everything delaylab
// prints or draws: "4.7 ms", "1.8 s", "2 min 5 s"; "10", "0.01", "1e-5",
// never "1e+01" or "1.76138".
#pragma once

#include <string>

namespace delaylab {

// Two significant digits below 10 of the unit, whole units above: "0.8 µs",
// "4.7 ms", "38 ms", "1.8 s", "12 s", "2 min 5 s", "1 h 3 min".
std::string format_duration(double seconds);

// At most `significant` digits, trailing zeros dropped; exponents only far
// from 1 (below 1e-4 or from 1e6 on), without '+' or leading zeros: "10",
// "0.01", "3.162", "1e-5", "2.5e6"; "inf", "-inf", "nan" as TOML writes them.
std::string format_number(double value, int significant = 4);

}  // namespace delaylab
