// How a metric_vs_param plot joins its cells into lines: see plot_lines.hpp.
#include "plot_lines.hpp"

#include "plot_options.hpp"

#include <algorithm>
#include <set>

namespace delaylab::reports::assembly {

std::vector<std::string> varying_axes(const Grid& g, const std::vector<std::pair<std::string, nlohmann::json>>& lines) {
  std::vector<std::string> others;
  for (const auto& axis : g.axes) {
    std::map<std::string, std::set<std::string>> values;  // series → values
    for (const auto& [series, fixed] : lines) values[series].insert(fixed.contains(axis) ? fixed[axis].dump() : "");
    if (std::any_of(values.begin(), values.end(), [](const auto& v) { return v.second.size() > 1; }))
      others.push_back(axis);
  }
  return others;
}

std::optional<LineKey> line_of(const nlohmann::json& co, const std::string& by,
                               const std::map<std::string, std::string>& xs) {
  std::string series = by.empty() ? "" : (co.contains(by) ? coord_text(co[by]) : "");
  const auto it = xs.count(series) ? xs.find(series) : xs.find("");
  if (it == xs.end() || !co.contains(it->second) || !co[it->second].is_number()) return std::nullopt;
  nlohmann::json fixed = co;
  fixed.erase(it->second);
  if (!by.empty()) fixed.erase(by);
  return LineKey{std::move(series), it->second, std::move(fixed)};
}

std::string tradeoff_series_key(const nlohmann::json& co, const std::string& by,
                                const std::map<std::string, std::string>& along) {
  if (const auto line = line_of(co, by, along)) return nlohmann::json{line->series, line->fixed}.dump();
  nlohmann::json fixed = co;  // a cell without the knob (a controller that has none) is a line of one point
  std::string series = by.empty() ? "" : (co.contains(by) ? coord_text(co[by]) : "");
  if (!by.empty()) fixed.erase(by);
  return nlohmann::json{series, fixed}.dump();
}

std::string too_many_lines(std::size_t n, const std::string& axis, const std::vector<std::string>& others) {
  std::string which;
  for (const auto& o : others) which += (which.empty() ? "" : ", ") + o;
  const std::string first = others.empty() ? std::string("axis") : others.front();
  return std::to_string(n) + " lines over x = " + axis + ", one for each combination of " +
         (which.empty() ? std::string("the other axes") : which) + " (at most " + std::to_string(most_lines) +
         " are told apart); fix " + (others.empty() ? std::string("an axis") : first) + " with where = { \"" + first +
         "\" = … }, or draw one plot per value of it";
}

}  // namespace delaylab::reports::assembly
