// The Monte Carlo means of one experiment's metrics, run through the grid
// runner as a one-cell grid: what the tests compare the exact analysis with.
#pragma once

#include "grid.hpp"
#include "runner.hpp"

#include <map>
#include <memory>
#include <string>

namespace delaylab::test {

// One experiment as a grid of one cell, its engine built: what run_grid and
// analyze_cells take. Held by pointer, since the cell points into the grid.
struct OneCellGrid {
  Grid grid;
  std::vector<ResolvedCell> cells;
};
inline std::unique_ptr<OneCellGrid> one_cell_grid(const Experiment& e) {
  auto g = std::make_unique<OneCellGrid>();
  g->grid.cells.push_back(GridCell{0, nlohmann::json::object(), ExperimentDocument::parse_string("", "unused")});
  g->cells.resize(1);
  g->cells[0].cell = &g->grid.cells[0];
  g->cells[0].experiment = std::make_unique<Experiment>(e);
  g->cells[0].engine = std::make_unique<Engine>(*g->cells[0].experiment);
  return g;
}

// Monte Carlo means and 95% half-widths of the metrics over `replicates` runs.
inline std::map<std::string, Aggregate> monte_carlo(const Experiment& e, long replicates) {
  return aggregate(run_grid(one_cell_grid(e)->cells, replicates, RunnerOptions{}), 1)[0];
}

}  // namespace delaylab::test
