// What the drawing code asks of a grid's cells: their experiment, the axes
// that tell them apart and their text, their metrics (draw_plots.hpp).
#include "draw_plots.hpp"

#include "labels.hpp"

#include <set>

namespace delaylab::reports::assembly {

const Experiment& experiment_of(const ReportInput& in, std::size_t c) { return *(*in.cells)[c].experiment; }

std::vector<std::string> varying_axes(const Grid& g, const std::vector<std::size_t>& cells) {
  std::vector<std::string> out;
  for (const auto& axis : g.axes) {
    std::set<std::string> values;
    for (auto c : cells) values.insert(g.cells[c].coords.contains(axis) ? g.cells[c].coords[axis].dump() : "");
    if (values.size() > 1) out.push_back(axis);
  }
  return out;
}

std::string cell_text(const ReportInput& in, std::size_t c, const std::vector<std::string>& axes) {
  const auto& co = in.grid->cells[c].coords;
  std::string s;
  for (const auto& a : axes)
    if (co.contains(a)) s += (s.empty() ? "" : ", ") + coordinate_label(experiment_of(in, c), a, co[a]);
  return s.empty() ? "cell " + std::to_string(c) : s;
}

const Aggregate* find_metric(const ReportInput& in, std::size_t c, const std::string& metric) {
  const auto& m = (*in.aggregates)[c];
  const auto it = m.find(metric);
  return it == m.end() || it->second.n == 0 ? nullptr : &it->second;
}

}  // namespace delaylab::reports::assembly
