#include "report.hpp"

#include "analysis.hpp"
#include "atomic_file.hpp"
#include "human.hpp"
#include "labels.hpp"
#include "csv.hpp"
#include "exact.hpp"
#include "outputs.hpp"
#include "sizes.hpp"

#include <delaylab/reports/heatmap.hpp>
#include <delaylab/reports/palette.hpp>
#include <delaylab/reports/plot.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

namespace delaylab::reports {

namespace {

[[noreturn]] void bad(const PlotSpec& p, const std::string& key, const std::string& msg) {
  throw ConfigError(p.at + ": plot '" + p.name + "'" + (key.empty() ? "" : "." + key) + ": " + msg);
}

void check_keys(const PlotSpec& p, const std::vector<std::string>& allowed) {
  std::vector<std::string> all = {"name", "kind", "title"};
  all.insert(all.end(), allowed.begin(), allowed.end());
  for (auto it = p.options.begin(); it != p.options.end(); ++it)
    if (std::find(all.begin(), all.end(), it.key()) == all.end()) {
      const std::string near = did_you_mean(it.key(), all);
      std::string valid;
      for (const auto& a : all) valid += (valid.empty() ? "" : ", ") + a;
      bad(p, it.key(), "unknown key for a " + p.kind + " plot" + (near.empty() ? "" : "; did you mean '" + near + "'?") +
                           " (valid: " + valid + ")");
    }
}

std::string str(const PlotSpec& p, const std::string& key, const std::string& def = "") {
  if (!p.options.contains(key)) return def;
  if (!p.options[key].is_string()) bad(p, key, "expected a string");
  return p.options[key].get<std::string>();
}
bool flag(const PlotSpec& p, const std::string& key, bool def = false) {
  if (!p.options.contains(key)) return def;
  if (!p.options[key].is_boolean()) bad(p, key, "expected true or false");
  return p.options[key].get<bool>();
}
nlohmann::json where(const PlotSpec& p) {
  if (!p.options.contains("where")) return nlohmann::json::object();
  if (!p.options["where"].is_object()) bad(p, "where", "expected a table of axis = value");
  return p.options["where"];
}
void need_axis(const PlotSpec& p, const Grid& g, const std::string& key, const std::string& axis) {
  if (std::find(g.axes.begin(), g.axes.end(), axis) == g.axes.end()) {
    std::string valid;
    for (const auto& a : g.axes) valid += (valid.empty() ? "" : ", ") + a;
    bad(p, key, "'" + axis + "' is not a grid axis (axes: " + (valid.empty() ? "none" : valid) + ")");
  }
}
void need_metric(const PlotSpec& p) {
  const std::string m = str(p, "metric");
  const auto& names = expectation_metrics();  // the Monte Carlo metrics and the exact ones
  if (std::find(names.begin(), names.end(), m) == names.end()) {
    const std::string near = did_you_mean(m, names);
    bad(p, "metric", "unknown metric '" + m + "'" + (near.empty() ? "" : "; did you mean '" + near + "'?"));
  }
}
// log_x = true (every subplot) or { <axis> = true } (the subplots of those x axes)
bool log_for(const PlotSpec& p, const std::string& key, const std::string& axis) {
  if (!p.options.contains(key)) return false;
  const auto& v = p.options[key];
  if (v.is_boolean()) return v.get<bool>();
  if (v.is_object()) return v.contains(axis) && v[axis].is_boolean() && v[axis].get<bool>();
  bad(p, key, "expected true or false, or { <axis> = true }");
}
std::vector<std::string> strings(const PlotSpec& p, const std::string& key, std::vector<std::string> def) {
  if (!p.options.contains(key)) return def;
  std::vector<std::string> out;
  if (!p.options[key].is_array()) bad(p, key, "expected a list of signal names");
  for (const auto& v : p.options[key]) {
    if (!v.is_string()) bad(p, key, "expected a list of signal names");
    out.push_back(v.get<std::string>());
  }
  return out;
}
long replicate_of(const PlotSpec& p) {
  if (!p.options.contains("replicate")) return 0;
  if (!p.options["replicate"].is_number_integer() || p.options["replicate"].get<long>() < 0)
    bad(p, "replicate", "expected an integer ≥ 0");
  return p.options["replicate"].get<long>();
}
// x axis per series label: a string applies to all
std::map<std::string, std::string> x_axes(const PlotSpec& p) {
  std::map<std::string, std::string> out;
  if (!p.options.contains("x")) bad(p, "x", "missing: the swept axis, e.g. x = \"predictor.alpha\"");
  const auto& x = p.options["x"];
  if (x.is_string()) {
    out[""] = x.get<std::string>();
  } else if (x.is_object()) {
    for (auto it = x.begin(); it != x.end(); ++it) {
      if (!it.value().is_string()) bad(p, "x." + it.key(), "expected an axis name");
      out[it.key()] = it.value().get<std::string>();
    }
  } else {
    bad(p, "x", "expected an axis name or { <series label> = \"<axis>\", … }");
  }
  return out;
}

// A coordinate as a person writes it (labels.hpp); also the key of x = { <label> = … }.
std::string coord_text(const nlohmann::json& v) { return coordinate_text(v); }

// A coordinate as one CSV field (csv_line quotes it where needed), numbers to full precision.
std::string csv_coord(const nlohmann::json& v);

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

std::string csv_coord(const nlohmann::json& v) {  // one field, for csv_line (csv.hpp) to quote as needed
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number()) return num(v.get<double>());
  return v.dump();
}

// { <signal> = "…" } and { <signal> = <number> } tables of a timeseries plot.
std::map<std::string, std::string> signal_texts(const PlotSpec& p, const std::string& key) {
  std::map<std::string, std::string> out;
  if (!p.options.contains(key)) return out;
  if (!p.options[key].is_object()) bad(p, key, "expected a table of <signal> = \"legend text\"");
  for (auto it = p.options[key].begin(); it != p.options[key].end(); ++it) {
    if (!it.value().is_string()) bad(p, key + "." + it.key(), "expected a string");
    out[it.key()] = it.value().get<std::string>();
  }
  return out;
}
std::map<std::string, double> signal_scales(const PlotSpec& p) {
  std::map<std::string, double> out;
  if (!p.options.contains("scale")) return out;
  if (!p.options["scale"].is_object()) bad(p, "scale", "expected a table of <signal> = <factor>");
  for (auto it = p.options["scale"].begin(); it != p.options["scale"].end(); ++it) {
    if (!it.value().is_number() || !std::isfinite(it.value().get<double>()) || it.value().get<double>() == 0)
      bad(p, "scale." + it.key(), "expected a finite number other than 0");
    out[it.key()] = it.value().get<double>();
  }
  return out;
}

// frequency_response: the plot's ω from 10^-3 to π, and a predictor's G_F from its analysis (Eq. 14).
std::vector<double> frequencies(const PlotSpec& p) {
  const int points = p.options.value("points", 400);
  std::vector<double> omega;
  for (int i = 0; i < points; ++i) omega.push_back(std::pow(10.0, -3.0 + (std::log10(M_PI) + 3.0) * i / (points - 1)));
  return omega;
}
FilterTransferFunction filter_of(const nlohmann::json& analysis) {
  FilterTransferFunction tf;
  tf.num = analysis["gf"]["num"].get<std::vector<double>>();
  tf.den = analysis["gf"]["den"].get<std::vector<double>>();
  return tf;
}

}  // namespace

namespace {

// Beyond the palette, colours repeat and a legend cannot tell lines apart:
// metric_vs_param() refuses more lines over one x axis, and check_plots()
// counts them from the grid so that validate refuses them too.
constexpr std::size_t most_lines = palette_size;

// The axes whose values differ among the lines of one series ({series, the
// line's fixed coordinates} each): each line's label says its values.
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

// The line of a metric_vs_param plot a cell belongs to: its series, its x
// axis and the coordinates it shares with that line's other cells (all but x
// and series_by); none where the cell has no number on its series' x axis.
struct LineKey {
  std::string series, axis;
  nlohmann::json fixed;
};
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

std::string too_many_lines(std::size_t n, const std::string& axis, const std::vector<std::string>& others) {
  std::string which;
  for (const auto& o : others) which += (which.empty() ? "" : ", ") + o;
  const std::string first = others.empty() ? std::string("axis") : others.front();
  return std::to_string(n) + " lines over x = " + axis + ", one for each combination of " +
         (which.empty() ? std::string("the other axes") : which) + " (at most " + std::to_string(most_lines) +
         " are told apart); fix " + (others.empty() ? std::string("an axis") : first) + " with where = { \"" + first +
         "\" = … }, or draw one plot per value of it";
}

// [lo, hi], finite and increasing (and positive on a log axis), as `key` = [lo, hi].
void need_range(const PlotSpec& p, const std::string& key, bool log) {
  if (!p.options.contains(key)) return;
  const auto& r = p.options[key];
  if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number())
    bad(p, key, "expected [from, to], two numbers");
  const double lo = r[0].get<double>(), hi = r[1].get<double>();
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi))
    bad(p, key, "[" + num(lo) + ", " + num(hi) + "] must be finite and increasing (from < to)");
  if (log && !(lo > 0)) bad(p, key, "a log axis needs positive limits, got [" + num(lo) + ", " + num(hi) + "]");
}

// A string, or { <axis> = "…" } per subplot.
void need_label(const PlotSpec& p, const std::string& key, bool per_axis) {
  if (!p.options.contains(key)) return;
  const auto& v = p.options[key];
  if (v.is_string()) return;
  if (per_axis && v.is_object() &&
      std::all_of(v.begin(), v.end(), [](const nlohmann::json& e) { return e.is_string(); }))
    return;
  bad(p, key, per_axis ? "expected a string, or { <axis> = \"…\" }" : "expected a string");
}

// log_x / log_y: true or false, or { <axis> = true } for metric_vs_param's subplots.
void need_log(const PlotSpec& p, const std::string& key, bool per_axis) {
  if (!p.options.contains(key)) return;
  const auto& v = p.options[key];
  if (v.is_boolean()) return;
  if (per_axis && v.is_object() &&
      std::all_of(v.begin(), v.end(), [](const nlohmann::json& e) { return e.is_boolean(); }))
    return;
  bad(p, key, per_axis ? "expected true or false, or { <axis> = true }" : "expected true or false");
}

// Every selected cell's coordinate on `axis` is a finite number (positive on a log axis).
void need_numeric(const PlotSpec& p, const Grid& g, const std::vector<std::size_t>& cells, const std::string& key,
                  const std::string& axis, bool log) {
  for (auto c : cells) {
    const auto& co = g.cells[c].coords;
    if (!co.contains(axis)) continue;
    if (!co[axis].is_number() || !std::isfinite(co[axis].get<double>()))
      bad(p, key, "'" + axis + "' has the value " + co[axis].dump() + " in cell " + std::to_string(c) +
                      ": an axis of a plot needs finite numbers");
    if (log && !(co[axis].get<double>() > 0))
      bad(p, key, "a log " + key.substr(0, 1) + " axis needs positive values, got " + num(co[axis].get<double>()) +
                      " ('" + axis + "' in cell " + std::to_string(c) + ")");
  }
}

}  // namespace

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

namespace {

const Experiment& experiment_of(const ReportInput& in, std::size_t c) { return *(*in.cells)[c].experiment; }

// The axes whose values differ among `cells`: what a legend must say.
std::vector<std::string> varying_axes(const Grid& g, const std::vector<std::size_t>& cells) {
  std::vector<std::string> out;
  for (const auto& axis : g.axes) {
    std::set<std::string> values;
    for (auto c : cells) values.insert(g.cells[c].coords.contains(axis) ? g.cells[c].coords[axis].dump() : "");
    if (values.size() > 1) out.push_back(axis);
  }
  return out;
}

// "Rw/Rv = 0.01, K_p = −1" for cell c over `axes` (those it has).
std::string cell_text(const ReportInput& in, std::size_t c, const std::vector<std::string>& axes) {
  const auto& co = in.grid->cells[c].coords;
  std::string s;
  for (const auto& a : axes)
    if (co.contains(a)) s += (s.empty() ? "" : ", ") + coordinate_label(experiment_of(in, c), a, co[a]);
  return s.empty() ? "cell " + std::to_string(c) : s;
}

void timeseries(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv) {
  const Grid& g = *in.grid;
  const auto cells = select_cells(g, where(p));
  const long rep = replicate_of(p);
  const auto upper = strings(p, "signals", {"y_sp", "y", "yhat"});
  const auto lower = strings(p, "lower", {"u"});
  const std::string by = str(p, "label_by");
  const auto texts = signal_texts(p, "labels");
  const auto scales = signal_scales(p);
  const bool several = cells.size() > 1;
  // what tells the cells apart in the legend: the label_by axis, or every axis that differs among them
  const std::vector<std::string> told_by = by.empty() ? varying_axes(g, cells) : std::vector<std::string>{by};
  const Experiment& first = experiment_of(in, cells.front());
  auto quantity = [&](const std::string& sig) {  // "ŷ(t+d|t)", "2·x̂_p(t)", or the plot's own text
    if (texts.count(sig)) return texts.at(sig);
    const std::string label = signal_label(first, sig);
    return scales.count(sig) ? format_number(scales.at(sig)) + "·" + label : label;
  };
  auto axis_text = [&](const std::vector<std::string>& sigs) {
    std::string s;
    for (const auto& sig : sigs) s += (s.empty() ? "" : ", ") + (scales.count(sig) ? format_number(scales.at(sig)) + "·" + signal_label(first, sig) : signal_label(first, sig));
    return s;
  };
  Figure fig;
  fig.name = p.name;
  fig.title = str(p, "title", p.name);
  fig.share_x = true;
  Axes top, bottom;
  top.y_label = str(p, "y_label", axis_text(upper));
  bottom.y_label = str(p, "lower_label", axis_text(lower));
  // a plant with a sample time Ts: the time axis in seconds, t·Ts
  const double ts = first.sample_time_s;
  const std::string t_label = ts > 0.0 ? "t [s]" : "t [samples]";
  bottom.x_label = t_label;
  if (lower.empty()) top.x_label = t_label;
  std::vector<std::pair<std::string, std::vector<double>>> columns;
  const std::vector<double>* t_col = nullptr;
  std::vector<double> t_seconds;
  // One cell: a colour per signal. Several: a colour per cell, and the
  // cells drawn from wide to narrow, so that a line drawn over another
  // leaves its edges in view; a dash pattern only where it means something
  // (the set point, a prediction). Black is the set point's alone.
  std::size_t colour = 0;
  auto next_colour = [&] {
    Color c = palette(colour++);
    if (c.r == 0 && c.g == 0 && c.b == 0) c = palette(colour++);
    return c;
  };
  for (std::size_t ci = 0; ci < cells.size(); ++ci) {
    const Color cell_colour = several ? next_colour() : Color{};
    const double cell_width = several ? 3.2 - 1.8 * double(ci) / double(cells.size() - 1) : 2.0;
    const auto it = in.traces->find({cells[ci], rep});
    if (it == in.traces->end())
      throw PlotError(p.name, "no trace of cell " + std::to_string(cells[ci]) + " replicate " + std::to_string(rep) +
                                  " (replicate beyond the experiment's replicates?)");
    const Trace& tr = it->second;
    // a run that failed before its first sample (a plugin that could not be built) has no columns
    t_col = tr.find("t");
    if (!t_col)
      throw PlotError(p.name, "the run of cell " + std::to_string(cells[ci]) + " replicate " + std::to_string(rep) +
                                  " failed before its first sample: there is no trace to draw");
    if (ts > 0.0) {
      t_seconds.assign(t_col->begin(), t_col->end());
      for (double& t : t_seconds) t *= ts;
      t_col = &t_seconds;
    }
    const std::string who = several ? cell_text(in, cells[ci], told_by) : "";
    auto add = [&](Axes& ax, const std::string& sig, const std::vector<std::string>& shown) {
      const auto* col = tr.find(sig);
      if (!col) {
        std::string have;
        for (const auto& n : tr.names) have += (have.empty() ? "" : ", ") + n;
        throw PlotError(p.name, "signal '" + sig + "' is not in the trace (signals: " + have + ")");
      }
      const std::size_t others = std::count_if(shown.begin(), shown.end(), [](const auto& s) { return s != "y_sp"; });
      Series s;
      s.label = !several ? quantity(sig) : others > 1 ? quantity(sig) + ", " + who : who;
      s.x = *t_col;
      s.y = *col;
      if (scales.count(sig))
        for (double& v : s.y) v *= scales.at(sig);
      s.step = sig == "u";
      if (sig == "y_sp") {
        if (ci > 0) return;  // one set point is enough
        s.style = LineStyle::dashed;
        s.color = Color{0, 0, 0};
        s.label = texts.count(sig) ? texts.at(sig) : "y*(t), set point";
      } else if (several) {
        s.color = cell_colour;
        s.width = cell_width;
        const auto lead = std::find_if(shown.begin(), shown.end(), [](const auto& x) { return x != "y_sp"; });
        if (sig == "yhat") s.style = LineStyle::dashed;  // a prediction
        else if (sig != *lead) s.style = LineStyle::dotted;
      } else {
        s.color = next_colour();
        if (sig == "y") s.width = 1.5;
      }
      columns.emplace_back(sig + (several ? " (" + who + ")" : ""), s.y);
      ax.series.push_back(std::move(s));
    };
    for (const auto& sig : upper) add(top, sig, upper);
    for (const auto& sig : lower) add(bottom, sig, lower);
  }
  fig.subplots.push_back(std::move(top));
  if (!lower.empty()) fig.subplots.push_back(std::move(bottom));
  if (p.options.contains("range")) {
    const auto& r = p.options["range"];
    if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number())
      throw PlotError(p.name, "range must be [t0, t1]");
    for (auto& ax : fig.subplots) ax.x_range = Range{r[0].get<double>(), r[1].get<double>()};
  }
  write_png(fig, png);
  std::vector<std::string> fields = {ts > 0.0 ? "t_s" : "t"};
  for (const auto& c : columns) fields.push_back(c.first);
  csv = csv_line(fields);
  for (std::size_t i = 0; t_col && i < t_col->size(); ++i) {
    fields = {num((*t_col)[i])};
    for (const auto& c : columns) fields.push_back(i < c.second.size() ? num(c.second[i]) : std::string());
    csv += csv_line(fields);
  }
}

// The aggregate of `metric` in cell c, or none (an exact metric of a cell the
// exact analysis did not cover).
const Aggregate* find_metric(const ReportInput& in, std::size_t c, const std::string& metric) {
  const auto& m = (*in.aggregates)[c];
  const auto it = m.find(metric);
  return it == m.end() || it->second.n == 0 ? nullptr : &it->second;
}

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

void metric_vs_param(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv) {
  const Grid& g = *in.grid;
  const std::string metric = str(p, "metric"), by = str(p, "series_by");
  const auto xs = x_axes(p);
  const auto selected = select_cells(g, where(p));
  const auto exact = exact_curve(in, selected, metric);
  constexpr double none = std::numeric_limits<double>::quiet_NaN();
  // A line joins the cells of one series that agree on every axis but its
  // x axis: a line never runs across another axis (five gain factors drawn
  // as one saw-tooth). Points are (x, mean, ci95, exact).
  struct Line {
    std::string series, axis;
    nlohmann::json fixed;  // the cells' other coordinates
    std::size_t first_cell = 0;
    std::vector<std::array<double, 4>> pts;
  };
  std::vector<Line> lines;
  for (auto c : selected) {
    const auto& co = g.cells[c].coords;
    const auto key = line_of(co, by, xs);
    if (!key) continue;  // no x axis declared for its series, or no number on it
    const Aggregate* a = find_metric(in, c, metric);
    const Aggregate* x = exact ? find_metric(in, c, exact->metric) : nullptr;
    if (!a && !x) continue;
    auto line = std::find_if(lines.begin(), lines.end(), [&](const Line& l) {
      return l.series == key->series && l.axis == key->axis && l.fixed == key->fixed;
    });
    if (line == lines.end()) line = lines.insert(lines.end(), Line{key->series, key->axis, key->fixed, c, {}});
    line->pts.push_back({co[key->axis].get<double>(), a ? a->mean : none, a ? a->ci95 : none, x ? x->mean : none});
  }
  if (lines.empty())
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
  const bool band = flag(p, "band", most_in_a_subplot <= 2);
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
    ax.y_label = str(p, "y_label", metric_label(metric) + (band ? " (mean, 95% CI)" : " (mean)"));
    ax.log_y = log_for(p, "log_y", axis);
    if (p.options.contains("y_range")) {  // one y range for every subplot, to compare across x axes
      const auto& r = p.options["y_range"];
      if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number())
        throw PlotError(p.name, "y_range must be [lo, hi]");
      ax.y_range = Range{r[0].get<double>(), r[1].get<double>()};
    }
    for (const auto& l : lines) {
      if (l.axis != axis) continue;
      auto v = l.pts;
      std::sort(v.begin(), v.end());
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
      std::vector<std::string> fixed;  // the other axes' values on this line, one field each
      for (const auto& o : others) fixed.push_back(l.fixed.contains(o) ? csv_coord(l.fixed[o]) : std::string());
      for (const auto& q : v) {
        s.x.push_back(q[0]);
        s.y.push_back(q[1]);
        has_mc = has_mc || std::isfinite(q[1]);
        if (band) {
          s.band_lo.push_back(q[1] - q[2]);
          s.band_hi.push_back(q[1] + q[2]);
        }
        ex.x.push_back(q[0]);
        ex.y.push_back(q[3]);
        std::vector<std::string> row = {l.series, axis, num(q[0])};
        row.insert(row.end(), fixed.begin(), fixed.end());
        row.push_back(num(q[1]));
        row.push_back(num(q[2]));
        if (exact) row.push_back(num(q[3]));
        csv += csv_line(row);
      }
      if (has_mc) ax.series.push_back(std::move(s));
      if (exact && std::any_of(ex.y.begin(), ex.y.end(), [](double y) { return std::isfinite(y); }))
        ax.series.push_back(std::move(ex));
    }
    fig.subplots.push_back(std::move(ax));
  }
  write_png(fig, png);
}

void heatmap(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv) {
  const Grid& g = *in.grid;
  const std::string metric = str(p, "metric"), xa = str(p, "x"), ya = str(p, "y");
  std::set<double> xs, ys;
  const auto cells = select_cells(g, where(p));
  for (auto c : cells) {
    const auto& co = g.cells[c].coords;
    if (co.contains(xa) && co[xa].is_number() && co.contains(ya) && co[ya].is_number()) {
      xs.insert(co[xa].get<double>());
      ys.insert(co[ya].get<double>());
    }
  }
  Heatmap h;
  h.name = p.name;
  h.title = str(p, "title", metric);
  const Experiment& e = experiment_of(in, cells.front());
  h.x_label = str(p, "x_label", axis_label(e, xa, true));
  h.y_label = str(p, "y_label", axis_label(e, ya, true));
  h.value_label = metric_label(metric);
  h.log_x = flag(p, "log_x");
  h.log_y = flag(p, "log_y");
  h.x.assign(xs.begin(), xs.end());
  h.y.assign(ys.begin(), ys.end());
  h.values.assign(h.y.size(), std::vector<double>(h.x.size(), std::nan("")));
  csv = csv_line({xa, ya, metric + "_mean"});
  for (auto c : cells) {
    const auto& co = g.cells[c].coords;
    if (!(co.contains(xa) && co[xa].is_number() && co.contains(ya) && co[ya].is_number())) continue;
    const auto ix = std::distance(h.x.begin(), std::find(h.x.begin(), h.x.end(), co[xa].get<double>()));
    const auto iy = std::distance(h.y.begin(), std::find(h.y.begin(), h.y.end(), co[ya].get<double>()));
    const Aggregate* a = find_metric(in, c, metric);
    const double v = a ? a->mean : std::numeric_limits<double>::quiet_NaN();
    h.values[static_cast<std::size_t>(iy)][static_cast<std::size_t>(ix)] = v;
    csv += csv_line({num(co[xa].get<double>()), num(co[ya].get<double>()), num(v)});
  }
  write_png(h, png);
}

// |G_F(e^{jω})| and its phase for every selected cell's predictor (Eq. 14).
void frequency_response(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv) {
  const Grid& g = *in.grid;
  const std::string by = str(p, "label_by");
  const std::vector<double> omega = frequencies(p);
  Figure fig;
  fig.name = p.name;
  fig.title = str(p, "title", "Frequency response of the predictor's filter G_F");
  fig.share_x = true;
  Axes mag, phase;
  mag.y_label = "|G_F(e^jω)|";
  mag.log_x = phase.log_x = true;
  mag.log_y = flag(p, "log_y", true);
  phase.y_label = "phase [deg]";
  phase.x_label = "ω [rad/sample]";
  csv = csv_line({"cell", "label", "omega", "magnitude", "phase_deg"});
  std::size_t colour = 0;
  const auto cells = select_cells(g, where(p));
  const std::vector<std::string> told_by = by.empty() ? varying_axes(g, cells) : std::vector<std::string>{by};
  for (auto c : cells) {
    nlohmann::json a;
    try {
      a = analyze_predictor(*(*in.cells)[c].experiment);
    } catch (const std::exception& e) {
      throw PlotError(p.name, std::string("cell ") + std::to_string(c) + ": " + e.what());
    }
    const FilterTransferFunction tf = filter_of(a);
    Series sm, sp;
    sm.label = sp.label = cells.size() == 1 ? "G_F of predictor '" + experiment_of(in, c).predictor.entry->name + "'"
                                            : cell_text(in, c, told_by);
    sm.color = sp.color = palette(colour++);
    for (double w : omega) {
      const auto z = tf.frequency_response(w);
      sm.x.push_back(w);
      sm.y.push_back(std::abs(z));
      sp.x.push_back(w);
      sp.y.push_back(std::arg(z) * 180.0 / M_PI);
      csv += csv_line({std::to_string(c), sm.label, num(w), num(std::abs(z)), num(std::arg(z) * 180.0 / M_PI)});
    }
    mag.series.push_back(std::move(sm));
    phase.series.push_back(std::move(sp));
  }
  phase.legend = LegendPos::none;
  fig.subplots.push_back(std::move(mag));
  fig.subplots.push_back(std::move(phase));
  write_png(fig, png);
}


}  // namespace

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

namespace {

bool is_digit(const std::string& s, std::size_t i) { return i < s.size() && s[i] >= '0' && s[i] <= '9'; }

// The length of the number that starts at s[i], 0 if none does: digits with
// an optional sign (+, -, − or ±), decimal part and exponent, as
// [sign]\d+(\.\d+)?(e[-+]?\d+)?
std::size_t number_at(const std::string& s, std::size_t i) {
  std::size_t j = i;
  if (s[j] == '+' || s[j] == '-')
    j += 1;
  else if (s.compare(j, 3, "\xE2\x88\x92") == 0)  // −
    j += 3;
  else if (s.compare(j, 2, "\xC2\xB1") == 0)  // ±
    j += 2;
  if (!is_digit(s, j)) return 0;
  while (is_digit(s, j)) ++j;
  if (j < s.size() && s[j] == '.' && is_digit(s, j + 1)) {
    j += 1;
    while (is_digit(s, j)) ++j;
  }
  if (j < s.size() && s[j] == 'e') {
    std::size_t k = j + 1;
    if (k < s.size() && (s[k] == '+' || s[k] == '-')) ++k;
    if (is_digit(s, k)) {
      j = k;
      while (is_digit(s, j)) ++j;
    }
  }
  return j - i;
}

}  // namespace

std::string html_numbers(const std::string& s) {
  std::string out;
  std::size_t at = 0;  // the text before the next number starts here
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = number_at(s, i);
    if (n == 0) {
      ++i;
      continue;
    }
    out += html_escape(s.substr(at, i - at)) + "<span class=n>" + html_escape(s.substr(i, n)) + "</span>";
    i += n;
    at = i;
  }
  return out + html_escape(s.substr(at));
}

std::vector<std::string> write_plots(const ReportInput& in) {
  std::vector<std::string> pngs;
  std::string errors;
  for (const auto& p : *in.plots) {
    const std::filesystem::path png = in.out_dir / (p.name + ".png");
    std::string csv;
    try {
      if (p.kind == "timeseries")
        timeseries(in, p, png, csv);
      else if (p.kind == "metric_vs_param")
        metric_vs_param(in, p, png, csv);
      else if (p.kind == "heatmap")
        heatmap(in, p, png, csv);
      else if (p.kind == "frequency_response")
        frequency_response(in, p, png, csv);
    } catch (const PlotError& e) {  // the other plots are still drawn
      errors += (errors.empty() ? "" : "\n") + p.at + ": " + e.what();
      continue;
    }
    write_file_atomically(in.out_dir / (p.name + ".csv"), csv);
    pngs.push_back(p.name + ".png");
  }
  if (!errors.empty()) throw PlotsFailed(errors, pngs);
  return pngs;
}

void write_index_html(const ReportInput& in, const std::vector<std::string>& pngs) {
  const Grid& g = *in.grid;
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" << html_escape(in.title)
    << " — delaylab</title>\n<style>body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1250px;"
       "margin:2em auto;color:#222;padding:0 1em}h1{font-size:1.6em}h2{margin-top:1.6em;border-bottom:1px solid "
       "#ccc}table{border-collapse:collapse;font-size:.9em}td,th{border:1px solid #ccc;padding:.25em .5em;"
       "text-align:right}th{background:#f3f3f3}td.l,th.l{text-align:left}.pass{color:#0a6b2e;font-weight:bold}"
       ".fail{color:#b00020;font-weight:bold}.dev{color:#a05a00;font-weight:bold}img{max-width:100%;border:1px "
       "solid #ddd;margin:.5em 0}.n{white-space:nowrap}pre{background:#f7f7f7;padding:1em;overflow:auto;font-size:.85em}</style></head>"
       "<body>\n";
  h << "<h1>" << html_escape(in.title) << "</h1>\n";
  const auto& prov = in.provenance;
  h << "<p>" << g.cells.size() << " cell(s) × " << prov.value("replicates", 1) << " replicate(s); "
    << prov["status"]["failed"].get<std::size_t>() << " failed run(s); the runs took "
    << format_duration(prov["timings"]["seconds"].get<double>()) << ".</p>\n";
  if (!in.expectations->empty()) {
    h << "<h2>Expectations</h2>\n<table><tr><th class=l>claim</th><th>verdict</th><th class=l>values</th></tr>\n";
    for (const auto& v : *in.expectations) {
      const bool dev = v.json.contains("deviation");
      const std::string cls = v.pass ? "pass" : (dev ? "dev" : "fail");
      const std::string word = v.pass ? "PASS" : (dev ? "DEVIATION" : "FAIL");
      h << "<tr><td class=l><b>" << html_escape(v.json["name"].get<std::string>()) << "</b><br>"
        << html_escape(v.json["claim"].get<std::string>()) << "</td><td class=" << cls << ">" << word
        << "</td><td class=l>" << html_numbers(v.detail);
      if (dev) h << "<br><i>Deviation: " << html_escape(v.json["deviation"].get<std::string>()) << "</i>";
      h << "</td></tr>\n";
    }
    h << "</table>\n";
  }
  if (!pngs.empty()) {
    h << "<h2>Plots</h2>\n";
    for (const auto& p : pngs) {
      const std::string stem = p.substr(0, p.size() - 4);
      h << "<figure><img src=\"" << html_escape(p) << "\" alt=\"" << html_escape(stem)
        << "\"><figcaption>" << html_escape(stem) << " — data: <a href=\"" << html_escape(stem) << ".csv\">"
        << html_escape(stem) << ".csv</a></figcaption></figure>\n";
    }
  }
  h << "<h2>Metrics (mean ± 95% CI over replicates)</h2>\n<table><tr><th>cell</th>";
  for (const auto& a : g.axes) {  // as plots write it, and the path [[expect]] and `where` use
    std::size_t c = 0;  // a cell that has the axis (a choice's sub-axis is in its cells only)
    while (c + 1 < g.cells.size() && !g.cells[c].coords.contains(a)) ++c;
    const std::string label = axis_label(*(*in.cells)[c].experiment, a);
    h << "<th class=l>" << html_escape(label) << (label == a ? "" : "<br><small>" + html_escape(a) + "</small>") << "</th>";
  }
  std::vector<std::string> shown = {"var_e", "var_e_true", "offset", "var_u", "var_du", "var_pred", "iae"};
  if (prov.contains("exact") && prov["exact"]["method"] != "monte-carlo")
    for (const char* m : {"exact_stable", "exact_var_e", "exact_var_u", "exact_offset_load", "exact_gain_margin",
                          "exact_gain_margin_lower", "exact_phase_margin", "exact_delay_margin", "exact_ms"})
      shown.push_back(m);
  for (const auto& m : shown) h << "<th>" << m << "</th>";
  h << "</tr>\n";
  for (const auto& c : g.cells) {
    h << "<tr><td>" << c.index << "</td>";
    for (const auto& a : g.axes) h << "<td class=l>" << (c.coords.contains(a) ? html_escape(coord_text(c.coords[a])) : "") << "</td>";
    for (const auto& m : shown) {
      const Aggregate* ag = find_metric(in, c.index, m);
      char b[64] = "";
      if (ag) std::snprintf(b, sizeof b, ag->n > 1 ? "%.4g ± %.2g" : "%.4g", ag->mean, ag->ci95);
      h << "<td>" << b << "</td>";
    }
    h << "</tr>\n";
  }
  h << "</table>\n<p>All runs: <a href=\"cells.csv\">cells.csv</a>; machine-readable summary: <a "
       "href=\"summary.json\">summary.json</a>.</p>\n";
  if (prov.contains("exact")) {  // what the exact analysis found (exact.hpp)
    const auto& x = prov["exact"];
    h << "<h2>Exact analysis</h2>\n<p>method = " << html_escape(x["method"].get<std::string>()) << ": "
      << x["analysed_cells"] << " cell(s) analysed instead of simulated, " << x["unstable_cells"]
      << " unstable, " << x.value("hidden_unstable_cells", 0)
      << " not internally stable with bounded outputs, " << x["not_linear_cells"] << " not linear (simulated only).</p>\n";
    std::ostringstream rows;
    for (std::size_t c = 0; c < in.cells->size(); ++c) {
      const ExactAnalysis* ce = (*in.cells)[c].exact.get();
      if (!ce || (ce->linear() && ce->stable)) continue;
      rows << "<tr><td>" << c << "</td><td class=l>" << html_escape(g.cells[c].coords.dump()) << "</td><td class=l>"
           << (!ce->linear() ? html_escape(ce->not_linear.front())
               : ce->outputs_bounded
                   ? "not internally stable (spectral radius " + num(ce->spectral_radius) +
                         "), but no output sees the unstable modes: as the outputs see it " +
                         num(ce->observed_spectral_radius) + "; its runs are averaged"
                   : "unstable (spectral radius " + num(ce->spectral_radius) + ")")
           << "</td></tr>\n";
    }
    if (!rows.str().empty())
      h << "<table><tr><th>cell</th><th class=l>axes</th><th class=l>not analysed, or unstable</th></tr>\n"
        << rows.str() << "</table>\n";
    if (x.contains("boundaries") && !x["boundaries"].empty()) {
      h << "<p>Where stability changes along a grid axis (the root of the exact spectral radius − 1, to 1e-12):</p>\n"
           "<table><tr><th class=l>axis</th><th class=l>other coordinates</th><th>stable at</th><th>unstable at</th>"
           "<th>boundary</th><th>spectral radius there</th></tr>\n";
      for (const auto& b : x["boundaries"]) {
        char radius[32] = "—";  // computed at the boundary as given (exact.hpp), to the digits that hold
        if (b.contains("spectral_radius_at_boundary"))
          std::snprintf(radius, sizeof radius, "%.13g", b["spectral_radius_at_boundary"].get<double>());
        h << "<tr><td class=l>" << html_escape(b["axis"].get<std::string>()) << "</td><td class=l>"
          << html_escape(b["where"].dump()) << "</td><td>" << num(b["stable"].get<double>()) << "</td><td>"
          << num(b["unstable"].get<double>()) << "</td><td>"
          << (b.contains("boundary") ? num(b["boundary"].get<double>()) : std::string("—")) << "</td><td>" << radius
          << "</td></tr>\n";
      }
      h << "</table>\n";
    }
    if (x.contains("check")) {
      const auto& ck = x["check"];
      h << "<p>Monte Carlo against exact: " << ck["flagged"] << " of " << ck["compared"]
        << " cell means differ from the exact expected value of the same estimator, by Student's t on each "
           "cell's replicates with Holm's step-down procedure at a family-wise error of 5%: a correct "
           "realization flags none in at least 95% of grids, however its cells' noises depend on each other "
           "(common random numbers). "
        << ck["outside_own_interval"] << " lie outside their own 95% interval, which correlated cells can do "
           "together.</p>\n";
      if (!ck["cells"].empty()) {
        h << "<table><tr><th>cell</th><th class=l>axes</th><th class=l>metric</th><th>Monte Carlo</th><th>±95%</th>"
             "<th>exact</th><th>p</th></tr>\n";
        for (const auto& f : ck["cells"])
          h << "<tr><td>" << f["cell"] << "</td><td class=l>" << html_escape(g.cells[f["cell"].get<std::size_t>()].coords.dump())
            << "</td><td class=l>" << html_escape(f["metric"].get<std::string>()) << "</td><td>"
            << num(f["monte_carlo"].get<double>()) << "</td><td>" << num(f["ci95"].get<double>()) << "</td><td>"
            << num(f["expected"].get<double>()) << "</td><td>"
            << (f["p_value"].is_null() ? std::string("noise-free") : num(f["p_value"].get<double>())) << "</td></tr>\n";
        h << "</table>\n";
      }
    }
  }
  if (!prov["failures"].empty()) {
    h << "<h2>Failed runs</h2>\n<ul>\n";
    for (const auto& f : prov["failures"])
      h << "<li>cell " << f["cell"] << " " << html_escape(f["axes"].dump()) << ", replicate " << f["replicate"]
        << ": " << html_escape(f["message"].get<std::string>()) << "</li>\n";
    h << "</ul>\n";
  }
  h << "<h2>Provenance</h2>\n<table>";
  h << "<tr><th class=l>delaylab</th><td class=l>" << html_escape(prov["tool"]["version"].get<std::string>())
    << " (plugin ABI " << prov["tool"]["plugin_abi"] << ")</td></tr>";
  if (prov.contains("git_revision"))
    h << "<tr><th class=l>git revision</th><td class=l>" << html_escape(prov["git_revision"].get<std::string>()) << "</td></tr>";
  h << "<tr><th class=l>experiment file</th><td class=l>" << html_escape(prov["experiment_file"].get<std::string>())
    << "</td></tr><tr><th class=l>seed</th><td class=l>" << prov["seed"] << "</td></tr>";
  for (const auto& p : prov["plugins"])
    h << "<tr><th class=l>" << html_escape(p["kind"].get<std::string>()) << "</th><td class=l>"
      << html_escape(p["name"].get<std::string>()) << " " << html_escape(p["version"].get<std::string>()) << "</td></tr>";
  for (const auto& o : prov["overrides"]) h << "<tr><th class=l>--set</th><td class=l>" << html_escape(o.get<std::string>()) << "</td></tr>";
  h << "</table>\n<h2>Experiment file</h2>\n<pre>" << html_escape(in.document->source_text()) << "</pre>\n</body></html>\n";
  write_file_atomically(in.out_dir / "index.html", h.str());
}

}  // namespace delaylab::reports

extern "C" const delaylab::reports::ReportFunctions* delaylab_report_functions() {
  using namespace delaylab::reports;
  static constexpr ReportFunctions functions{&check_plots, &write_plots, &write_index_html, &html_escape, &html_numbers,
                                              &write_overlay};
  return &functions;
}
