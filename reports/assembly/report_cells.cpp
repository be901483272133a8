// What the drawing code asks of a grid's cells: their experiment, the axes
// that tell them apart and their text, their metrics and why one is missing
// (draw_plots.hpp).
#include "draw_plots.hpp"

#include "exact.hpp"
#include "labels.hpp"
#include "plot_options.hpp"

#include <cmath>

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

std::string missing_value(const ReportInput& in, std::size_t c, const Aggregate* a, bool exact_metric) {
  const ExactAnalysis* x = (*in.cells)[c].exact.get();
  if (x && x->linear() && !x->stable && !x->outputs_bounded)
    return "unstable: spectral radius " + num(x->spectral_radius) + " ≥ 1";
  if (a && std::isinf(a->mean)) return "infinite";
  if (a && std::isnan(a->mean)) return "not a number";
  if (!a && !exact_metric) return "no run finished";
  return {};
}

bool is_exact_metric(const std::string& metric) { return metric.starts_with("exact_") || metric.starts_with("expected_"); }

}  // namespace delaylab::reports::assembly
