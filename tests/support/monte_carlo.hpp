// The Monte Carlo means of one experiment's metrics, run through the grid
// runner as a one-cell grid: what the tests compare the exact analysis with.
#pragma once

#include "grid.hpp"
#include "runner.hpp"

#include <map>
#include <memory>
#include <string>

namespace delaylab::test {

// Monte Carlo means and 95% half-widths of the metrics over `replicates` runs.
inline std::map<std::string, Aggregate> monte_carlo(const Experiment& e, long replicates) {
  Grid grid;
  grid.cells.push_back(GridCell{0, nlohmann::json::object(), ExperimentDocument::parse_string("", "unused")});
  std::vector<ResolvedCell> cells(1);
  cells[0].cell = &grid.cells[0];
  cells[0].experiment = std::make_unique<Experiment>(e);
  cells[0].engine = std::make_unique<Engine>(*cells[0].experiment);
  return aggregate(run_grid(cells, replicates, RunnerOptions{}), 1)[0];
}

}  // namespace delaylab::test
