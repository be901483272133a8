// Exact analysis of an experiment's closed loop, where every plugin is
// linear (closed_loop.hpp): what `delaylab analyze` prints and what a grid
// reports with `[experiment] method = "exact"` or `"both"`.
//
//   poles, spectral radius, stable      eigenvalues of the loop (the
//                                       disturbances' own modes excluded)
//   stationary variances                of e = y* − y, e_true, u, Δu and the
//                                       d-step prediction error under the
//                                       noises: P = A P Aᵀ + Bn Bnᵀ
//                                       (lyapunov.hpp), var z = C P Cᵀ + Dn Dnᵀ
//   offsets                             e(∞) after a unit step of y* and after
//                                       a unit step of ξ (Eqs. 26 and 30 at
//                                       work: the KFP's G_F(1) ≠ 1 leaves an
//                                       offset after a load, the MKFP's none)
//   ISE                                 Σ e(t)², t ≥ 0, of the noise-free
//                                       response to a unit step of y* and of
//                                       ξ from rest: x_sᵀ W x_s with x_s the
//                                       loop's steady state and W its
//                                       observability Gramian of e (a
//                                       Lyapunov sum); infinite with an offset
//   margins                             margins.hpp
//   expected metrics                    the expected value of each Monte Carlo
//                                       metric (metrics.hpp) over the
//                                       experiment's own window, set point and
//                                       disturbances, from rest: what the
//                                       Monte Carlo mean estimates, so that a
//                                       Monte Carlo cell can be checked
//                                       against it (docs/exact-analysis.md)
//
// The expected values are exact for Gaussian noises (every plugin of ours):
// the output of a linear loop at each sample is normal with the mean of the
// noise-free response and the variance of the noises' response, which gives
// E|e| and E e² per sample, and the windowed variance estimator
// V = (1/n) Σ (z − z̄)² has E V = (1/n) Σ (m_t − m̄)² + (1/n) Σ var z_t − var z̄.
// Overshoot and settling time are not linear in the data and have none.
#pragma once

#include "closed_loop.hpp"
#include "margins.hpp"
#include "compensated_sum.hpp"
#include "metric_set.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <complex>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace delaylab {

struct ExactAnalysis {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::string> not_linear;  // one line a plugin without a realization
  bool linear() const noexcept { return not_linear.empty(); }
  // The composed loop, and the part of it its outputs see (below). A grid's
  // cells (analyze_cells) keep the numbers only: the matrices of a
  // 10 000-point curve would be 60 MB.
  std::optional<ClosedLoop> loop;
  bool noise_driven = false;  // a noise drives the loop (ClosedLoop::Bn ≠ 0)

  std::vector<std::complex<double>> poles;
  double spectral_radius = nan;
  // every pole strictly inside the unit circle; a pole on it to rounding is
  // marginal (closed_loop.hpp: mode_side), never stable
  bool stable = false;
  // The exogenous modes, apart from the loop's: each disturbance's own
  // (a step's 1, a sine's e^{±jω}), by origin. The set point enters as the
  // trajectory the file gives and has none. A marginal or unstable one is a
  // load that persists or grows, not a loop that does.
  struct ExogenousModes {
    std::string origin;  // "disturbance[0] 'step'"
    std::vector<std::complex<double>> poles;
    ModeSide side = ModeSide::inside;  // of the outermost
  };
  std::vector<ExogenousModes> exogenous;
  // Not stable, but no output sees the modes on or outside the unit circle
  // (closed_loop.hpp: observed_part): e, u, ŷ stay bounded, the cell's runs
  // are averaged, and the variances, offsets and expected metrics below are
  // those of `observed`, the loop as its outputs see it. No margins: they
  // describe a loop that is stable to begin with.
  bool outputs_bounded = false;
  std::optional<ClosedLoop> observed;
  double observed_spectral_radius = nan;
  // indexed by ClosedLoop::Output; NaN where no stationary variance exists:
  // an output has one when it sees no mode on or outside the unit circle,
  // even where a noise-driven load has one (a random walk the loop rejects)
  std::array<double, ClosedLoop::output_count> variance;
  std::string not_stationary;  // why, for each reported output that has none
  double offset_setpoint = nan, offset_load = nan;
  // Σ e² of the noise-free unit-step responses (∞ with an offset): what
  // `delaylab tune` minimises for a load or a set-point change
  double ise_setpoint = nan, ise_load = nan;
  Margins margins;
  std::string margins_note;     // why margins are missing
  double sample_time_s = 0.0;   // the plant's Ts (Experiment::sample_time_s): the delay margin in seconds
  std::optional<Metrics> expected;  // with_expected and a stable loop

  ExactAnalysis() { variance.fill(nan); }
};

// How far to go: stability only (poles), the exact metrics too, or also the
// expected values of the windowed metrics (a pass over the horizon; the rest
// does not depend on it).
enum class ExactDepth { stability, exact, expected };
ExactAnalysis analyze_exactly(const Experiment& e, ExactDepth depth = ExactDepth::expected);

// The exact metrics a grid reports, as columns: "exact_var_e", …, then the
// expected values "expected_var_e", … (docs/exact-analysis.md).
const std::vector<std::string>& exact_metric_names();
// The Monte Carlo metrics (metric_set.hpp) that have an expected value.
const std::vector<std::string>& metrics_with_expected_value();
std::vector<double> exact_metric_values(const ExactAnalysis& a);

}  // namespace delaylab
