// Drawing a tradeoff plot: one metric against another (the classic var(e)
// against var(Δu)), a line per series through its cells in the order of the
// knob it follows (`along`); a cell without the knob is a point of its own.
#include "draw_plots.hpp"

#include "csv.hpp"
#include "exact.hpp"
#include "labels.hpp"
#include "plot_lines.hpp"
#include "plot_options.hpp"

#include <delaylab/reports/palette.hpp>
#include <delaylab/reports/plot.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

namespace delaylab::reports::assembly {

namespace {

// A metric's mean in cell c, NaN where it has none.
double mean_of(const ReportInput& in, std::size_t c, const std::string& metric) {
  const Aggregate* a = find_metric(in, c, metric);
  return a ? a->mean : std::numeric_limits<double>::quiet_NaN();
}

// An axis's label: the metric's, "(mean)" on a Monte Carlo one (the points
// are means; their intervals are in the CSV of a metric_vs_param plot).
std::string metric_axis(const std::string& metric) {
  const bool exact = metric.starts_with("exact_") || metric.starts_with("expected_");
  return metric_label(metric) + (exact ? "" : " (mean)");
}

}  // namespace

void tradeoff(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv) {
  const Grid& g = *in.grid;
  const std::string mx = str(p, "x"), my = str(p, "y"), by = str(p, "series_by");
  const auto along = p.options.contains("along") ? x_axes(p, "along") : std::map<std::string, std::string>{};
  struct Point {
    double knob, x, y;
    std::size_t cell;
  };
  struct Line {
    std::string key, series, knob_axis;
    std::size_t first_cell = 0;
    std::vector<Point> pts;
  };
  std::vector<Line> lines;
  for (auto c : select_cells(g, where(p))) {
    const auto& co = g.cells[c].coords;
    const std::string key = tradeoff_series_key(co, by, along);
    const auto line_key = line_of(co, by, along);
    auto line = std::find_if(lines.begin(), lines.end(), [&](const Line& l) { return l.key == key; });
    if (line == lines.end()) {
      const std::string series = by.empty() ? "" : (co.contains(by) ? coord_text(co[by]) : "");
      line = lines.insert(lines.end(), Line{key, series, line_key ? line_key->axis : std::string(), c, {}});
    }
    const double knob = line_key ? co[line_key->axis].get<double>() : 0.0;
    line->pts.push_back({knob, mean_of(in, c, mx), mean_of(in, c, my), c});
  }
  // what tells the lines apart besides their series: the other axes that differ among them
  std::vector<std::size_t> firsts;
  for (const auto& l : lines) firsts.push_back(l.first_cell);
  std::vector<std::string> others;
  for (const auto& axis : varying_axes(g, firsts))
    if (axis != by && std::none_of(along.begin(), along.end(), [&](const auto& a) { return a.second == axis; }))
      others.push_back(axis);

  Figure fig;
  fig.name = p.name;
  fig.title = str(p, "title", metric_label(my) + " against " + metric_label(mx));
  fig.subplot_height_px = 480;
  Axes ax;
  ax.x_label = str(p, "x_label", metric_axis(mx));
  ax.y_label = str(p, "y_label", metric_axis(my));
  ax.log_x = flag(p, "log_x");
  ax.log_y = flag(p, "log_y");
  csv = csv_line({"series", "knob", "knob_value", mx, my});
  std::size_t colour = 0;
  for (auto& l : lines) {
    std::sort(l.pts.begin(), l.pts.end(), [](const Point& a, const Point& b) { return a.knob < b.knob; });
    const Experiment& e = experiment_of(in, l.first_cell);
    std::string label = by.empty() ? std::string() : l.series;
    for (const auto& o : others)
      if (g.cells[l.first_cell].coords.contains(o))
        label += (label.empty() ? "" : ", ") + coordinate_label(e, o, g.cells[l.first_cell].coords[o]);
    Series s;
    s.label = label.empty() ? metric_label(my) : label;
    s.markers = true;
    s.style = l.pts.size() > 1 ? LineStyle::solid : LineStyle::none;
    s.color = palette(colour++);
    std::vector<std::string> without;  // the cells without a value: the knob's value (if any) and why
    for (const auto& q : l.pts) {
      s.x.push_back(q.x);
      s.y.push_back(q.y);
      if (!std::isfinite(q.x) || !std::isfinite(q.y)) {
        const std::string& metric = std::isfinite(q.x) ? my : mx;
        const std::string why = missing_value(in, q.cell, find_metric(in, q.cell, metric), is_exact_metric(metric));
        const std::string at =
            l.knob_axis.empty() ? std::string() : coordinate_label(e, l.knob_axis, g.cells[q.cell].coords[l.knob_axis]);
        without.push_back(why.empty() ? at : at.empty() ? "(" + why + ")" : at + " (" + why + ")");
      }
      csv += csv_line({l.series, l.knob_axis, l.knob_axis.empty() ? std::string() : num(q.knob), num(q.x), num(q.y)});
    }
    const bool drawn = std::any_of(l.pts.begin(), l.pts.end(),
                                   [](const Point& q) { return std::isfinite(q.x) && std::isfinite(q.y); });
    // a point without both values has no place in the plane: the caption says which
    if (!without.empty()) {
      std::string at;
      for (const auto& w : without) at += (at.empty() ? "" : ", ") + w;
      const bool a_point = at.empty() || at.front() == '(';  // a cell of its own: no knob value to name
      fig.notes.push_back("'" + s.label + "' has no finite " + metric_label(mx) + " or " + metric_label(my) +
                          (at.empty() ? "" : a_point ? " " : " at ") + at + (drawn ? "" : ": it is not drawn") + ".");
    }
    if (l.pts.size() > 1 && drawn)  // where the knob starts and ends, for reading the line's direction
      fig.notes.push_back("'" + s.label + "' runs from " +
                          coordinate_label(e, l.knob_axis, g.cells[l.pts.front().cell].coords[l.knob_axis]) + " to " +
                          coordinate_label(e, l.knob_axis, g.cells[l.pts.back().cell].coords[l.knob_axis]) +
                          " (the first point is the larger marker).");
    if (drawn) {
      if (l.pts.size() > 1 && std::isfinite(l.pts.front().x) && std::isfinite(l.pts.front().y)) {  // the knob's first value
        Series start;
        start.x = {l.pts.front().x};
        start.y = {l.pts.front().y};
        start.color = s.color;
        start.style = LineStyle::none;
        start.markers = true;
        start.width = 3.5;
        ax.series.push_back(std::move(start));
      }
      ax.series.push_back(std::move(s));
    }
  }
  if (ax.series.empty())
    throw PlotError(p.name, "no selected cell has finite values of both '" + mx + "' and '" + my + "'");
  // x is a metric, not a grid axis: padded as y is, so that no point sits on the frame
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& s : ax.series)
    for (std::size_t j = 0; j < s.x.size(); ++j)
      if (std::isfinite(s.x[j]) && std::isfinite(s.y[j]) && (!ax.log_x || s.x[j] > 0)) {
        lo = std::min(lo, s.x[j]);
        hi = std::max(hi, s.x[j]);
      }
  if (std::isfinite(lo) && hi > lo) {
    if (ax.log_x) {
      const double pad = 0.05 * (std::log10(hi) - std::log10(lo));
      ax.x_range = Range{lo / std::pow(10.0, pad), hi * std::pow(10.0, pad)};
    } else {
      ax.x_range = Range{lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)};
    }
  }
  fig.subplots.push_back(std::move(ax));
  write_png(fig, png);
}

}  // namespace delaylab::reports::assembly
