#include "delaylab/reports/palette.hpp"

#include <array>
#include <cmath>

namespace delaylab::reports {

namespace {

// Okabe–Ito, ordered for lines on white: blue, vermillion, bluish green,
// reddish purple, orange, sky blue, black, yellow.
constexpr std::array<Color, palette_size> okabe_ito{{
    {0x00, 0x72, 0xB2},
    {0xD5, 0x5E, 0x00},
    {0x00, 0x9E, 0x73},
    {0xCC, 0x79, 0xA7},
    {0xE6, 0x9F, 0x00},
    {0x56, 0xB4, 0xE9},
    {0x00, 0x00, 0x00},
    {0xF0, 0xE4, 0x42},
}};

// viridis sampled at t = 0, 0.1, ..., 1 (the published 11-step map).
constexpr std::array<Color, 11> viridis_samples{{
    {0x44, 0x01, 0x54},
    {0x48, 0x25, 0x76},
    {0x41, 0x44, 0x87},
    {0x35, 0x60, 0x8D},
    {0x2A, 0x78, 0x8E},
    {0x21, 0x90, 0x8C},
    {0x22, 0xA8, 0x84},
    {0x43, 0xBF, 0x71},
    {0x7A, 0xD1, 0x51},
    {0xBB, 0xDF, 0x27},
    {0xFD, 0xE7, 0x25},
}};

std::uint8_t mix(std::uint8_t a, std::uint8_t b, double f) {
  return static_cast<std::uint8_t>(std::lround(a + (b - a) * f));
}

}  // namespace

Color palette(std::size_t i) { return okabe_ito[i % palette_size]; }

Color viridis(double t) {
  if (!(t > 0.0)) return viridis_samples.front();  // also NaN
  if (t >= 1.0) return viridis_samples.back();
  const double pos = t * static_cast<double>(viridis_samples.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  const Color& a = viridis_samples[i];
  const Color& b = viridis_samples[i + 1];
  return {mix(a.r, b.r, f), mix(a.g, b.g, f), mix(a.b, b.b, f)};
}

}  // namespace delaylab::reports
