// Stability margins of the loop broken at the plant input (closed_loop.hpp,
// OpenLoop): L(e^{jω}) = −(C (e^{jω} I − A)⁻¹ B + D), the closed loop being
// 1 + L = 0. For a loop that is stable as it stands:
//
//   gain margin    1/|L| at the phase crossovers (L real and negative), the
//                  smallest above 1: how much the loop gain may grow;
//   phase margin   180° + ∠L at the gain crossovers (|L| = 1), the smallest;
//   delay margin   min over gain crossovers of PM/ω, in samples: the extra
//                  dead time the loop survives. A closed-loop pole reaches the
//                  unit circle only where |L| = 1, so the loop stays stable
//                  for every extra delay below it, and `delay_margin_samples`
//                  (the largest whole number below it) is how many extra
//                  samples of plant delay it survives.
// No crossover of a kind leaves that margin infinite.
#pragma once

#include "closed_loop.hpp"

#include <limits>

namespace delaylab {

struct Margins {
  static constexpr double inf = std::numeric_limits<double>::infinity();
  double gain_margin = inf;              // factor (> 1)
  double phase_crossover = std::numeric_limits<double>::quiet_NaN();  // ω, rad/sample
  double phase_margin_deg = inf;
  double gain_crossover = std::numeric_limits<double>::quiet_NaN();   // ω, rad/sample
  double delay_margin = inf;             // samples (real)
  double delay_margin_samples = inf;     // whole samples survived
};

// Throws Error when the open loop has no finite frequency response on the
// unit circle (a pole on it other than an integrator at ω = 0).
Margins loop_margins(const OpenLoop& open);

}  // namespace delaylab
