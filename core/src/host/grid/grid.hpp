// Experiment grids: the [grid] table expanded into cells.
//
//   [grid]
//   "predictor.alpha"   = [1.0, 0.8, 0.6]                 an explicit list
//   "model.gain_factor" = { linspace = [0.8, 1.2, 5] }    5 values, ends included
//   "controller.kp"     = { logspace = [-2, 0, 3] }       10^-2, 10^-1, 10^0
//   [grid.zip.tuning]                                     axes that vary together
//   "controller.kp" = [-1.0, -1.36]
//   "controller.ti" = [10.0, 14.2]
//   [[grid.predictor]]                                    an axis over plugin choices
//   label = "SP"                                          (default: the plugin name; unique)
//   plugin = "smith"                                      the section is replaced by
//   grid = { alpha = [1.0, 0.6, 0.2] }                    these keys; sub-axes per choice
//   with = { controller = { plugin = "pid", kp = 0.3 } }  other sections the choice sets
//                                                         (a scheme: a predictor and its controller)
//
// Cells are the cartesian product of the axes: plugin choices vary slowest,
// then parameter paths, then zips. Each cell has coordinates (axis → value, a
// choice axis → its label) and its own experiment; Grid::axes lists the
// coordinate names in the order the file writes their keys.
#pragma once

#include "config.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace delaylab {

struct Grid;
struct GridChange;  // grid.cpp: what one axis value sets in the document

// A cell's experiment is the grid's document with the cell's axis values
// set. A cell keeps the document it shares with every other cell and its
// own changes, and makes its document when asked (resolve_cells() makes
// each in turn and drops it): a copy of the TOML tree a cell would be
// 10 KB, a gigabyte for a 100 000-point curve.
class GridCell {
 public:
  // A cell of its own: `document` as it is.
  GridCell(std::size_t index, nlohmann::json coords, ExperimentDocument document);

  std::size_t index = 0;
  nlohmann::json coords = nlohmann::json::object();  // axis name → number or label

  // The cell's experiment: the document with its axis values set, without
  // the grid's own tables ([grid], [[plot]], [[expect]]), which are not a
  // cell's. expand_grid() has checked that every cell's changes apply.
  ExperimentDocument document() const;
  // ExperimentDocument::integer_at of document(), made only when one of
  // the cell's changes is in the section of `path`.
  std::optional<std::int64_t> integer_at(const std::string& path) const;

 private:
  friend Grid expand_grid(const ExperimentDocument&);
  GridCell(std::size_t index, nlohmann::json coords, std::shared_ptr<const ExperimentDocument> base,
           std::vector<std::shared_ptr<const GridChange>> changes);
  std::shared_ptr<const ExperimentDocument> base_;
  std::vector<std::shared_ptr<const GridChange>> changes_;  // in the order they apply
};

struct Grid {
  std::vector<std::string> axes;  // every coordinate name, in column order
  std::vector<GridCell> cells;
};

// Throws ConfigError naming the [grid] key, its line, and what is valid.
// Two choices with one label, two values of an axis that select_cells()
// cannot tell apart, and two axes over one coordinate are refused: each
// cell's coordinates name it alone.
Grid expand_grid(const ExperimentDocument& doc);

// The number of cells expand_grid() would make, from the axes' lengths alone
// (nothing is built or allocated), or nullopt when it does not fit in a
// std::size_t. A malformed axis counts as one value (expand_grid reports it).
std::optional<std::size_t> count_cells(const ExperimentDocument& doc);

// Two coordinate values are the same: numbers to 1e-12 relative, anything
// else exactly. select_cells() matches `where` with it.
bool same_coordinate(const nlohmann::json& a, const nlohmann::json& b);

}  // namespace delaylab
