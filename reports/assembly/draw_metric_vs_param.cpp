// Drawing a metric_vs_param plot: a metric over a swept axis, one line per
// series and combination of the other axes (plot_lines.hpp), with its 95%
// band and the exact curve beside it where there is one.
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
#include <optional>
#include <set>

namespace delaylab::reports::assembly {

namespace {

// The exact counterpart drawn beside a Monte Carlo metric: the expected value
// of its estimator over the window (method = "both"), or, where there are no
// Monte Carlo values (method = "exact"), the stationary value.
struct ExactCurve {
  std::string metric, label;
};
std::optional<ExactCurve> exact_curve(const ReportInput& in, const std::vector<std::size_t>& cells, const std::string& metric) {
  auto any = [&](const std::string& m) {
    return std::any_of(cells.begin(), cells.end(), [&](std::size_t c) { return find_metric(in, c, m) != nullptr; });
  };
  if (any("expected_" + metric)) return ExactCurve{"expected_" + metric, "exact (expected over the window)"};
  if (!any(metric) && any("exact_" + metric)) return ExactCurve{"exact_" + metric, "exact (stationary)"};
  return std::nullopt;
}

// A point of a line: x, the metric's mean and 95% half-width, its exact
// counterpart, and why the cell has no value where it has none.
struct Point {
  double x, mean, ci95, exact;
  std::string missing;
};

}  // namespace

void metric_vs_param(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv) {
  const Grid& g = *in.grid;
  const std::string metric = str(p, "metric"), by = str(p, "series_by");
  const auto xs = x_axes(p);
  const auto selected = select_cells(g, where(p));
  const auto exact = exact_curve(in, selected, metric);
  const bool exact_metric = is_exact_metric(metric);
  constexpr double none = std::numeric_limits<double>::quiet_NaN();
  // A line joins the cells of one series that agree on every axis but its
  // x axis: a line never runs across another axis (five gain factors drawn
  // as one saw-tooth). A cell that could have a value but has none (an
  // unstable loop, a failed run) is a point too, marked on the axis.
  struct Line {
    std::string series, axis;
    nlohmann::json fixed;  // the cells' other coordinates
    std::size_t first_cell = 0;
    std::vector<Point> pts;
  };
  std::vector<Line> lines;
  for (auto c : selected) {
    const auto& co = g.cells[c].coords;
    const auto key = line_of(co, by, xs);
    if (!key) continue;  // no x axis declared for its series, or no number on it
    const Aggregate* a = find_metric(in, c, metric);
    const Aggregate* x = exact ? find_metric(in, c, exact->metric) : nullptr;
    std::string missing = missing_value(in, c, a, exact_metric);
    if (!a && !x && missing.empty()) continue;
    auto line = std::find_if(lines.begin(), lines.end(), [&](const Line& l) {
      return l.series == key->series && l.axis == key->axis && l.fixed == key->fixed;
    });
    if (line == lines.end()) line = lines.insert(lines.end(), Line{key->series, key->axis, key->fixed, c, {}});
    line->pts.push_back(
        {co[key->axis].get<double>(), a ? a->mean : none, a ? a->ci95 : none, x ? x->mean : none, std::move(missing)});
  }
  const bool any_value = std::any_of(lines.begin(), lines.end(), [](const Line& l) {
    return std::any_of(l.pts.begin(), l.pts.end(), [](const Point& q) { return std::isfinite(q.mean) || std::isfinite(q.exact); });
  });
  if (!any_value)
    throw PlotError(p.name, "no cell has a value of '" + metric + "' and a numeric value on the x axis" +
                                (metric.starts_with("exact_") || metric.starts_with("expected_")
                                     ? " (exact metrics need [experiment] method = \"exact\" or \"both\")"
                                     : ""));
  std::vector<std::pair<std::string, nlohmann::json>> keys;
  for (const auto& l : lines) keys.emplace_back(l.series, l.fixed);
  const std::vector<std::string> others = varying_axes(g, keys);
  // one subplot per distinct x axis
  std::vector<std::string> axes_used;
  for (const auto& l : lines)
    if (std::find(axes_used.begin(), axes_used.end(), l.axis) == axes_used.end()) axes_used.push_back(l.axis);
  for (const auto& axis : axes_used) {
    const auto n = std::count_if(lines.begin(), lines.end(), [&](const Line& l) { return l.axis == axis; });
    if (static_cast<std::size_t>(n) > most_lines) throw PlotError(p.name, too_many_lines(std::size_t(n), axis, others));
  }
  // 95% bands by default while they stay apart: over more than two lines of a subplot they overlap into one
  std::size_t most_in_a_subplot = 0;
  for (const auto& axis : axes_used)
    most_in_a_subplot = std::max<std::size_t>(
        most_in_a_subplot, std::count_if(lines.begin(), lines.end(), [&](const Line& l) { return l.axis == axis; }));
  const bool band = flag(p, "band", !exact_metric && most_in_a_subplot <= 2);
  // a line's colour follows the values of the other axes, so that "gain factor = 0.8" has one colour in every subplot
  std::map<std::string, std::size_t> colour_of;
  auto colour_key = [&](const Line& l) {
    if (others.empty()) return l.series;
    nlohmann::json k = nlohmann::json::object();
    for (const auto& o : others)
      if (l.fixed.contains(o)) k[o] = l.fixed[o];
    return k.dump();
  };
  for (const auto& l : lines) colour_of.emplace(colour_key(l), colour_of.size());
  auto label_of = [&](const Line& l) {
    const Experiment& e = experiment_of(in, l.first_cell);
    std::string s;
    if (!by.empty()) s = coordinate_label(e, by, g.cells[l.first_cell].coords.contains(by) ? g.cells[l.first_cell].coords[by] : nlohmann::json(""));
    for (const auto& o : others)
      if (l.fixed.contains(o)) s += (s.empty() ? "" : ", ") + coordinate_label(e, o, l.fixed[o]);
    return s.empty() ? metric_label(metric) : s;
  };
  Figure fig;
  fig.name = p.name;
  fig.title = str(p, "title", metric_label(metric));
  fig.subplot_height_px = axes_used.size() > 1 ? 360 : 480;
  // panels of one metric are there to be compared: one y range, unless told otherwise
  bool same_log = true;
  for (const auto& axis : axes_used) same_log = same_log && log_for(p, "log_y", axis) == log_for(p, "log_y", axes_used.front());
  fig.share_y = axes_used.size() > 1 && same_log && flag(p, "share_y", true);
  std::vector<std::string> header = {"series", "x_axis", "x"};
  header.insert(header.end(), others.begin(), others.end());
  header.push_back(metric + "_mean");
  header.push_back(metric + "_ci95");
  if (exact) header.push_back(exact->metric);
  csv = csv_line(header);
  std::size_t colour = 0;
  for (const auto& axis : axes_used) {
    const Line& lead = *std::find_if(lines.begin(), lines.end(), [&](const Line& l) { return l.axis == axis; });
    Axes ax;
    ax.log_x = log_for(p, "log_x", axis);
    ax.x_label = axis_label(experiment_of(in, lead.first_cell), axis, true);
    if (p.options.contains("x_label")) {  // a string, or { <axis> = "label" } per subplot
      const auto& xl = p.options["x_label"];
      if (xl.is_string() && axes_used.size() == 1) ax.x_label = xl.get<std::string>();
      if (xl.is_object() && xl.contains(axis) && xl[axis].is_string()) ax.x_label = xl[axis].get<std::string>();
    }
    ax.y_label = str(p, "y_label", metric_label(metric) + (exact_metric ? "" : band ? " (mean, 95% CI)" : " (mean)"));
    ax.log_y = log_for(p, "log_y", axis);
    if (p.options.contains("y_range")) {  // one y range for every subplot, to compare across x axes
      const auto& r = p.options["y_range"];
      if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number())
        throw PlotError(p.name, "y_range must be [lo, hi]");
      ax.y_range = Range{r[0].get<double>(), r[1].get<double>()};
    }
    double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo;  // the subplot's x extent
    for (const auto& l : lines) {
      if (l.axis != axis) continue;
      auto v = l.pts;
      std::sort(v.begin(), v.end(), [](const Point& a, const Point& b) { return a.x < b.x; });
      const std::string label = label_of(l);
      Series s;
      s.label = label;
      s.markers = true;
      s.color = palette(others.empty() ? colour++ : colour_of.at(colour_key(l)));
      Series ex;  // the exact curve, in the series' colour, dashed
      ex.label = label + ": " + (exact ? exact->label : std::string());
      ex.color = s.color;
      ex.style = LineStyle::dashed;
      ex.width = 1.5;
      bool has_mc = false;
      std::set<std::string> why;  // the reasons of the points without a value
      std::vector<std::string> fixed;  // the other axes' values on this line, one field each
      for (const auto& o : others) fixed.push_back(l.fixed.contains(o) ? csv_coord(l.fixed[o]) : std::string());
      for (const auto& q : v) {
        s.x.push_back(q.x);
        s.y.push_back(q.mean);
        has_mc = has_mc || std::isfinite(q.mean);
        if (band) {
          s.band_lo.push_back(q.mean - q.ci95);
          s.band_hi.push_back(q.mean + q.ci95);
        }
        ex.x.push_back(q.x);
        ex.y.push_back(q.exact);
        if (!q.missing.empty()) why.insert(q.missing);
        x_lo = std::min(x_lo, q.x);
        x_hi = std::max(x_hi, q.x);
        std::vector<std::string> row = {l.series, axis, num(q.x)};
        row.insert(row.end(), fixed.begin(), fixed.end());
        row.push_back(num(q.mean));
        row.push_back(num(q.ci95));
        if (exact) row.push_back(num(q.exact));
        csv += csv_line(row);
      }
      std::string reasons;
      for (const auto& w : why) reasons += (reasons.empty() ? "" : "; ") + w;
      const bool has_exact = exact && std::any_of(ex.y.begin(), ex.y.end(), [](double y) { return std::isfinite(y); });
      // the points without a value are marked on the line that is drawn: the Monte Carlo one, else the exact one
      (has_mc ? s : ex).mark_missing = !why.empty();
      (has_mc ? s : ex).missing_reason = reasons;
      if (has_mc) ax.series.push_back(std::move(s));
      if (has_exact) ax.series.push_back(std::move(ex));
      if (!has_mc && !has_exact)
        fig.notes.push_back("'" + label + "' has no finite value at any point" +
                            (reasons.empty() ? std::string() : " (" + reasons + ")") + ": it is not drawn.");
    }
    // a spectral radius is read against 1, where the loop becomes unstable
    if (metric.ends_with("spectral_radius") && std::isfinite(x_lo) && !ax.series.empty()) {
      Series limit;
      limit.label = "1: the stability limit";
      limit.x = {x_lo, x_hi};
      limit.y = {1.0, 1.0};
      limit.color = Color{0x55, 0x55, 0x55};
      limit.style = LineStyle::dashed;
      limit.width = 1.2;
      ax.series.push_back(std::move(limit));
    }
    if (ax.series.empty())
      throw PlotError(p.name, "no cell over x = " + axis + " has a finite value of '" + metric + "'");
    fig.subplots.push_back(std::move(ax));
  }
  write_png(fig, png);
}

}  // namespace delaylab::reports::assembly
