// delaylab::reports — colours.
//
// Series colours come from the Okabe–Ito palette (Okabe & Ito, "Color
// Universal Design", 2008), which stays distinguishable under the common
// forms of colour blindness. The order puts the colours with the most
// contrast on white first; yellow, which is hard to see on white, is last.
//
// Heat maps use viridis (van der Walt & Smith, matplotlib 2.0), a perceptually
// uniform sequential map that is also readable in grey scale. It is
// interpolated linearly between 11 published samples of the map.
#pragma once

#include <cstddef>
#include <cstdint>

namespace delaylab::reports {

/// An 8-bit sRGB colour (red, green, blue — not OpenCV's BGR order).
struct Color {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Color&, const Color&) = default;
};

/// Number of colours in the series palette before it repeats.
inline constexpr std::size_t palette_size = 8;

/// The i-th series colour (Okabe–Ito, reordered for white backgrounds);
/// wraps around after palette_size colours.
Color palette(std::size_t i);

/// viridis(t) for t in [0, 1] (clamped; NaN gives the first colour).
Color viridis(double t);

}  // namespace delaylab::reports
