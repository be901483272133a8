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
//   lower gain     1/|L| at the phase crossovers where |L| > 1, the largest
//   margin         below 1: how far the loop gain may be cut before a
//                  conditionally stable loop goes unstable (0: no limit), as
//                  MATLAB's allmargin lists it beside the upper one;
//   Ms, Mt         max |S| and max |T| over 0 ≤ ω ≤ π, ends included, with
//                  S = 1/(1 + L) and T = L/(1 + L) (1/Ms is the distance of
//                  the Nyquist curve from −1): the local maxima of the
//                  frequency grid refined by golden section on the
//                  polynomials, then by a parabola on the realization
//                  (the polynomials lose digits where poles cluster at 1).
// Every value comes from the realization instead of the polynomials where
// these are found wrong, on a sample of the grid, by more than 1e-6: many
// poles near z = 1 made them wrong outright (Ms = 0.01 on a loop whose Ms is 1.15).
// No crossover of a kind leaves that margin infinite; a loop with no gain
// crossover at all says why its delay margin is (`delay_margin_note`).
#pragma once

#include "closed_loop.hpp"

#include <limits>
#include <string>

namespace delaylab {

struct Margins {
  static constexpr double inf = std::numeric_limits<double>::infinity();
  double gain_margin = inf;              // factor (> 1)
  double phase_crossover = std::numeric_limits<double>::quiet_NaN();  // ω, rad/sample
  double phase_margin_deg = inf;
  double gain_crossover = std::numeric_limits<double>::quiet_NaN();   // ω, rad/sample
  double delay_margin = inf;             // samples (real)
  double delay_margin_samples = inf;     // whole samples survived
  std::string delay_margin_note;         // why it is infinite, when it is
  double gain_margin_lower = 0.0;        // factor (< 1); 0: the gain may be cut without limit
  double gain_margin_lower_crossover = std::numeric_limits<double>::quiet_NaN();  // ω, rad/sample
  double ms = std::numeric_limits<double>::quiet_NaN();        // max |S|
  double ms_omega = std::numeric_limits<double>::quiet_NaN();  // where, rad/sample
  double mt = std::numeric_limits<double>::quiet_NaN();        // max |T|
  double mt_omega = std::numeric_limits<double>::quiet_NaN();
};

// Throws Error when the open loop has no finite frequency response on the
// unit circle (a pole on it other than an integrator at ω = 0).
Margins loop_margins(const OpenLoop& open);

}  // namespace delaylab
