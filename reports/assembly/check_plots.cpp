// Which figures a grid gets: every [[plot]] checked against the resolved grid
// before the runs (report.hpp), and the (cell, replicate) traces they need.
#include "report.hpp"

#include "analysis.hpp"
#include "exact.hpp"
#include "plot_lines.hpp"
#include "plot_options.hpp"
#include "sizes.hpp"

#include <algorithm>
#include <cmath>
#include <set>

namespace delaylab::reports {

using namespace assembly;

std::vector<std::pair<std::size_t, long>> check_plots(const std::vector<PlotSpec>& plots, const Grid& grid,
                                                      const std::vector<ResolvedCell>& resolved) {
  std::vector<std::pair<std::size_t, long>> traces;
  const long replicates = resolved.empty() ? 1 : resolved.front().experiment->replicates;
  for (const auto& p : plots) {
    if (p.options.contains("title")) str(p, "title");
    if (p.kind == "timeseries") {
      check_keys(p, {"where", "replicate", "signals", "lower", "range", "label_by", "y_label", "lower_label", "labels",
                     "scale"});
      signal_texts(p, "labels");
      signal_scales(p);
      const auto cells = select_cells(grid, where(p));
      if (cells.empty()) bad(p, "where", "matches no grid cell: " + where(p).dump());
      const long rep = replicate_of(p);
      if (rep >= replicates)
        bad(p, "replicate", std::to_string(rep) + " is beyond the experiment's " + std::to_string(replicates) +
                                " replicate(s): expected 0 … " + std::to_string(replicates - 1));
      for (auto c : cells) traces.emplace_back(c, rep);
      if (p.options.contains("label_by")) need_axis(p, grid, "label_by", str(p, "label_by"));
      if (strings(p, "signals", {"y"}).empty()) bad(p, "signals", "expected at least one signal for the upper plot");
      for (const std::string key : {"signals", "lower"})
        for (const auto& sig : strings(p, key, {}))
          for (auto c : cells) {
            const auto& have = resolved[c].experiment->signals;
            if (std::find(have.begin(), have.end(), sig) != have.end()) continue;
            std::string list;
            for (const auto& n : have) list += (list.empty() ? "" : ", ") + n;
            const std::string near = did_you_mean(sig, have);
            bad(p, key, "'" + sig + "' is not a signal of cell " + std::to_string(c) + "'s trace" +
                            (near.empty() ? "" : "; did you mean '" + near + "'?") + " (signals: " + list + ")");
          }
      need_range(p, "range", false);
      need_label(p, "y_label", false);
      need_label(p, "lower_label", false);
    } else if (p.kind == "metric_vs_param") {
      check_keys(p, {"metric", "x", "series_by", "where", "log_x", "log_y", "band", "x_label", "y_label", "y_range",
                     "share_y"});
      flag(p, "share_y");
      need_metric(p);
      const auto xs = x_axes(p);
      for (const auto& [label, axis] : xs) need_axis(p, grid, "x", axis);
      std::string by;
      if (p.options.contains("series_by")) need_axis(p, grid, "series_by", by = str(p, "series_by"));
      const auto cells = select_cells(grid, where(p));
      if (cells.empty()) bad(p, "where", "matches no grid cell");
      need_log(p, "log_x", true);
      need_log(p, "log_y", true);
      flag(p, "band");
      need_label(p, "x_label", true);
      need_label(p, "y_label", false);
      // the points each series will have, as metric_vs_param() draws them
      bool any = false;
      for (auto c : cells) {
        const auto& co = grid.cells[c].coords;
        const std::string label = by.empty() ? str(p, "metric") : (co.contains(by) ? coord_text(co[by]) : "");
        const auto it = xs.count(label) ? xs.find(label) : xs.find("");
        if (it == xs.end() || !co.contains(it->second)) continue;
        need_numeric(p, grid, {c}, "x", it->second, log_for(p, "log_x", it->second));
        any = true;
      }
      if (!any) bad(p, "x", "no selected cell has a value on the x axis (or a series for its label)");
      // the lines metric_vs_param() will join, as it joins them: cells of one
      // series that agree on every axis but x (of the cells that can have the
      // metric at all: an exact one only where the loop is linear)
      const std::string metric = str(p, "metric");
      const bool exact_metric = metric.starts_with("exact_") || metric.starts_with("expected_");
      std::map<std::string, std::vector<std::pair<std::string, nlohmann::json>>> lines;  // x axis → lines
      for (auto c : cells) {
        const auto line = line_of(grid.cells[c].coords, by, xs);
        if (!line || (exact_metric && !(resolved[c].exact && resolved[c].exact->linear()))) continue;
        auto& on_axis = lines[line->axis];
        const std::pair<std::string, nlohmann::json> key{line->series, line->fixed};
        if (std::find(on_axis.begin(), on_axis.end(), key) == on_axis.end()) on_axis.push_back(key);
      }
      std::vector<std::pair<std::string, nlohmann::json>> all;
      for (const auto& [axis, on_axis] : lines) all.insert(all.end(), on_axis.begin(), on_axis.end());
      for (const auto& [axis, on_axis] : lines)
        if (on_axis.size() > most_lines) bad(p, "x", too_many_lines(on_axis.size(), axis, varying_axes(grid, all)));
      bool log_y_any = false;
      for (const auto& [label, axis] : xs) log_y_any = log_y_any || log_for(p, "log_y", axis);
      need_range(p, "y_range", log_y_any);
    } else if (p.kind == "tradeoff") {
      check_keys(p, {"x", "y", "series_by", "along", "where", "log_x", "log_y", "x_label", "y_label"});
      need_metric(p, "x");
      need_metric(p, "y");
      std::string by;
      if (p.options.contains("series_by")) need_axis(p, grid, "series_by", by = str(p, "series_by"));
      const auto along = p.options.contains("along") ? x_axes(p, "along") : std::map<std::string, std::string>{};
      for (const auto& [label, axis] : along) need_axis(p, grid, "along", axis);
      const auto cells = select_cells(grid, where(p));
      if (cells.empty()) bad(p, "where", "matches no grid cell: " + where(p).dump());
      for (auto c : cells)
        if (const auto line = line_of(grid.cells[c].coords, by, along))
          need_numeric(p, grid, {c}, "along", line->axis, false);
      need_log(p, "log_x", false);
      need_log(p, "log_y", false);
      need_label(p, "x_label", false);
      need_label(p, "y_label", false);
      // a line per series, as tradeoff() draws them: no more than the palette tells apart
      std::set<std::string> series;
      for (auto c : cells) series.insert(tradeoff_series_key(grid.cells[c].coords, by, along));
      if (series.size() > most_lines)
        bad(p, "series_by", std::to_string(series.size()) + " lines (at most " + std::to_string(most_lines) +
                                " are told apart); select fewer cells with where = { … }");
    } else if (p.kind == "heatmap") {
      check_keys(p, {"metric", "x", "y", "where", "log_x", "log_y", "x_label", "y_label"});
      need_metric(p);
      const std::string xa = str(p, "x"), ya = str(p, "y");
      need_axis(p, grid, "x", xa);
      need_axis(p, grid, "y", ya);
      const auto cells = select_cells(grid, where(p));
      if (cells.empty()) bad(p, "where", "matches no grid cell");
      need_log(p, "log_x", false);
      need_log(p, "log_y", false);
      need_numeric(p, grid, cells, "x", xa, flag(p, "log_x"));
      need_numeric(p, grid, cells, "y", ya, flag(p, "log_y"));
      if (std::none_of(cells.begin(), cells.end(), [&](std::size_t c) {
            return grid.cells[c].coords.contains(xa) && grid.cells[c].coords.contains(ya);
          }))
        bad(p, "where", "no selected cell has values on both '" + xa + "' and '" + ya + "'");
      need_label(p, "x_label", false);
      need_label(p, "y_label", false);
    } else if (p.kind == "frequency_response") {
      check_keys(p, {"where", "label_by", "points", "log_y"});
      const auto cells = select_cells(grid, where(p));
      if (cells.empty()) bad(p, "where", "matches no grid cell: " + where(p).dump());
      if (p.options.contains("label_by")) need_axis(p, grid, "label_by", str(p, "label_by"));
      if (p.options.contains("points")) {
        const auto& n = p.options["points"];
        if (!n.is_number_integer() || n.get<std::int64_t>() < 2 || n.get<std::int64_t>() > max_plot_points)
          bad(p, "points", "expected an integer in [2, " + std::to_string(max_plot_points) + "]");
      }
      need_log(p, "log_y", false);
      // the plot needs no run: what it draws is known now (the predictor has an innovation form, and
      // on a log axis its |G_F| is positive)
      const bool log_y = flag(p, "log_y", true);
      for (auto c : cells) {
        nlohmann::json a;
        try {
          a = analyze_predictor(*resolved[c].experiment);
        } catch (const Error& e) {
          bad(p, "where", "cell " + std::to_string(c) + ": " + e.what());
        }
        const FilterTransferFunction tf = filter_of(a);
        for (double w : frequencies(p))
          if (const double m = std::abs(tf.frequency_response(w)); log_y && !(m > 0))
            bad(p, "log_y", "|G_F(e^jω)| = " + num(m) + " at ω = " + num(w) + " in cell " + std::to_string(c) +
                                ": a log axis needs positive values (log_y = false draws it)");
      }
    }
  }
  return traces;
}

}  // namespace delaylab::reports
