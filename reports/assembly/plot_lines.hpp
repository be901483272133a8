// How a metric_vs_param plot joins its cells into lines: one line per series
// and combination of the other axes' values, so that a line never runs
// across another axis. check_plots() counts the lines from the grid with
// these, and the drawing code joins them with the same ones.
#pragma once

#include "grid.hpp"

#include <delaylab/reports/palette.hpp>

#include <nlohmann/json.hpp>

#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace delaylab::reports::assembly {

// Beyond the palette, colours repeat and a legend cannot tell lines apart:
// metric_vs_param() refuses more lines over one x axis, and check_plots()
// counts them from the grid so that validate refuses them too.
constexpr std::size_t most_lines = palette_size;

// The axes whose values differ among the lines of one series ({series, the
// line's fixed coordinates} each): each line's label says its values.
std::vector<std::string> varying_axes(const Grid& g, const std::vector<std::pair<std::string, nlohmann::json>>& lines);

// The line of a metric_vs_param plot a cell belongs to: its series, its x
// axis and the coordinates it shares with that line's other cells (all but x
// and series_by); none where the cell has no number on its series' x axis.
struct LineKey {
  std::string series, axis;
  nlohmann::json fixed;
};
std::optional<LineKey> line_of(const nlohmann::json& co, const std::string& by,
                               const std::map<std::string, std::string>& xs);

// The line of a tradeoff plot a cell belongs to, as a key: its series and
// every coordinate but the knob it follows (`along`, per series label).
std::string tradeoff_series_key(const nlohmann::json& co, const std::string& by,
                                const std::map<std::string, std::string>& along);

// The message for more lines over one x axis than most_lines.
std::string too_many_lines(std::size_t n, const std::string& axis, const std::vector<std::string>& others);

}  // namespace delaylab::reports::assembly
