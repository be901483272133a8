// The exact analysis over a grid (analysis/exact.hpp does one experiment):
// which cells it answers instead of Monte Carlo, their exact metrics merged
// into the grid's aggregates, where stability changes along an axis, and
// the check of Monte Carlo means against their expected values.
#pragma once

#include "exact.hpp"
#include "grid.hpp"
#include "runner.hpp"

#include <nlohmann/json.hpp>

#include <map>
#include <string>
#include <vector>

namespace delaylab {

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

}  // namespace delaylab
