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
#include "grid.hpp"
#include "margins.hpp"
#include "metrics.hpp"
#include "runner.hpp"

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

// Analyses every cell, on `jobs` threads (0: all): each linear cell's
// stability always, so that an unstable cell is known before it runs; its
// exact metrics with method = "exact" or "both"; the expected metrics with
// "both". Sets ResolvedCell::exact, without the loop's matrices.
void analyze_cells(std::vector<ResolvedCell>& cells, unsigned jobs);

// Whether a cell is analysed exactly instead of simulated: method "exact"
// and every plugin linear.
bool exact_only(const ResolvedCell& cell);

// With method "exact" or "both": adds each cell's exact metrics to its
// aggregates (value as the mean, n = 1; NaN and n = 0 where there is none).
// In every mode: a cell the analysis found unstable has its Monte Carlo
// means removed (NaN, n = 0): its runs are not averaged into a mean that
// looks normal.
void merge_exact(std::vector<std::map<std::string, Aggregate>>& aggregates, const std::vector<ResolvedCell>& cells);

// Where the loop's stability changes along a numeric grid axis: for every
// line of cells that differ only in that axis, each pair of neighbours one
// stable and one unstable is narrowed on the exact spectral radius to the
// root of ρ − 1 (regula falsi with bisection, in log space when the axis is
// positive; the cell's experiment with the axis set to each point, resolved
// and analysed), to 1e-12 relative. JSON: [{axis, where (the line's other
// coordinates), stable, unstable (the grid's neighbours), boundary,
// spectral_radius_at_boundary (at that very value), boundary_stable (the
// verdict there)}]; at most
// `limit` boundaries, the axes with the most values first.
nlohmann::json stability_boundaries(const Grid& grid, const std::vector<ResolvedCell>& cells,
                                    const PluginRegistry& registry, std::size_t limit = 32);

// With method "both": for each cell and each metric with an expected value,
// a test of whether the Monte Carlo mean estimates it (Student's t on the
// replicates; a noise-free cell must match to rounding), flagged by Holm's
// step-down procedure at a family-wise error of 5%: a correct realization
// flags nothing in at least 95% of grids, however the cells' noises depend on
// each other (common random numbers). JSON: {test: "holm", family_error,
// compared, flagged, outside_own_interval (means outside their own 95%
// interval, for information: correlated cells are outside together), cells:
// [{cell, metric, monte_carlo, ci95, expected, p_value}] (the flagged ones)}.
nlohmann::json exact_check(const std::vector<std::map<std::string, Aggregate>>& aggregates,
                           const std::vector<ResolvedCell>& cells);

// The exact metrics a grid reports, as columns: "exact_var_e", …, then the
// expected values "expected_var_e", … (docs/exact-analysis.md).
const std::vector<std::string>& exact_metric_names();
std::vector<double> exact_metric_values(const ExactAnalysis& a);

}  // namespace delaylab
