#include "report.hpp"

#include "analysis.hpp"
#include "atomic_file.hpp"
#include "outputs.hpp"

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

std::string coord_text(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number()) {
    char b[32];
    std::snprintf(b, sizeof b, "%.4g", v.get<double>());
    return b;
  }
  return v.dump();
}
std::string cell_label(const Grid& g, std::size_t c, const std::string& by) {
  const auto& co = g.cells[c].coords;
  if (!by.empty() && co.contains(by)) return coord_text(co[by]);
  std::string s;
  for (auto it = co.begin(); it != co.end(); ++it) s += (s.empty() ? "" : ", ") + it.key() + " = " + coord_text(it.value());
  return s;
}

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

}  // namespace

std::vector<std::pair<std::size_t, long>> check_plots(const std::vector<PlotSpec>& plots, const Grid& grid) {
  std::vector<std::pair<std::size_t, long>> traces;
  for (const auto& p : plots) {
    if (p.kind == "timeseries") {
      check_keys(p, {"where", "replicate", "signals", "lower", "range", "label_by", "y_label", "lower_label"});
      const auto cells = select_cells(grid, where(p));
      if (cells.empty()) bad(p, "where", "matches no grid cell: " + where(p).dump());
      const long rep = replicate_of(p);
      for (auto c : cells) traces.emplace_back(c, rep);
      if (p.options.contains("label_by")) need_axis(p, grid, "label_by", str(p, "label_by"));
      strings(p, "signals", {});
      strings(p, "lower", {});
    } else if (p.kind == "metric_vs_param") {
      check_keys(p, {"metric", "x", "series_by", "where", "log_x", "log_y", "band", "x_label", "y_label", "y_range"});
      need_metric(p);
      for (const auto& [label, axis] : x_axes(p)) need_axis(p, grid, "x", axis);
      if (p.options.contains("series_by")) need_axis(p, grid, "series_by", str(p, "series_by"));
      if (select_cells(grid, where(p)).empty()) bad(p, "where", "matches no grid cell");
      log_for(p, "log_x", ""), log_for(p, "log_y", ""), flag(p, "band");
    } else if (p.kind == "heatmap") {
      check_keys(p, {"metric", "x", "y", "where", "log_x", "log_y", "x_label", "y_label"});
      need_metric(p);
      need_axis(p, grid, "x", str(p, "x"));
      need_axis(p, grid, "y", str(p, "y"));
      if (select_cells(grid, where(p)).empty()) bad(p, "where", "matches no grid cell");
    } else if (p.kind == "frequency_response") {
      check_keys(p, {"where", "label_by", "points", "log_y"});
      if (select_cells(grid, where(p)).empty()) bad(p, "where", "matches no grid cell: " + where(p).dump());
      if (p.options.contains("label_by")) need_axis(p, grid, "label_by", str(p, "label_by"));
    }
  }
  return traces;
}

namespace {

void timeseries(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv) {
  const Grid& g = *in.grid;
  const auto cells = select_cells(g, where(p));
  const long rep = replicate_of(p);
  const auto upper = strings(p, "signals", {"y_sp", "y", "yhat"});
  const auto lower = strings(p, "lower", {"u"});
  const std::string by = str(p, "label_by");
  Figure fig;
  fig.name = p.name;
  fig.title = str(p, "title", p.name);
  fig.share_x = true;
  Axes top, bottom;
  top.y_label = str(p, "y_label", "output");
  bottom.y_label = str(p, "lower_label", "u");
  // a plant with a sample time Ts: the time axis in seconds, t·Ts
  const double ts = cells.empty() || !in.cells ? 0.0 : (*in.cells)[cells.front()].experiment->sample_time_s;
  const std::string t_label = ts > 0.0 ? "t [s]" : "t [samples]";
  bottom.x_label = t_label;
  if (lower.empty()) top.x_label = t_label;
  std::vector<std::pair<std::string, const std::vector<double>*>> columns;
  const std::vector<double>* t_col = nullptr;
  std::vector<double> t_seconds;
  // Several cells: one colour per cell, the signals told apart by line style;
  // one cell: one colour per signal. Black is the set point's alone.
  std::size_t colour = 0;
  auto next_colour = [&] {
    Color c = palette(colour++);
    if (c.r == 0 && c.g == 0 && c.b == 0) c = palette(colour++);
    return c;
  };
  const LineStyle styles[] = {LineStyle::solid, LineStyle::dashed, LineStyle::dotted};
  for (std::size_t ci = 0; ci < cells.size(); ++ci) {
    const Color cell_colour = cells.size() > 1 ? next_colour() : Color{};
    std::size_t signal_index = 0;
    const auto it = in.traces->find({cells[ci], rep});
    if (it == in.traces->end())
      throw PlotError(p.name, "no trace of cell " + std::to_string(cells[ci]) + " replicate " + std::to_string(rep) +
                                  " (replicate beyond the experiment's replicates?)");
    const Trace& tr = it->second;
    t_col = &tr.column("t");
    if (ts > 0.0) {
      t_seconds.assign(t_col->begin(), t_col->end());
      for (double& t : t_seconds) t *= ts;
      t_col = &t_seconds;
    }
    const std::string suffix = cells.size() > 1 ? " (" + cell_label(g, cells[ci], by) + ")" : "";
    auto add = [&](Axes& ax, const std::string& sig) {
      const auto* col = tr.find(sig);
      if (!col) {
        std::string have;
        for (const auto& n : tr.names) have += (have.empty() ? "" : ", ") + n;
        throw PlotError(p.name, "signal '" + sig + "' is not in the trace (signals: " + have + ")");
      }
      Series s;
      s.label = sig + suffix;
      s.x = *t_col;
      s.y = *col;
      s.step = sig == "u";
      if (sig == "y_sp") {
        if (ci > 0) return;  // one set point is enough
        s.style = LineStyle::dashed;
        s.color = Color{0, 0, 0};
        s.label = "y* (set point)";
      } else if (cells.size() > 1) {
        s.color = cell_colour;
        s.style = styles[signal_index++ % 3];
      } else {
        s.color = next_colour();
      }
      if (sig == "y" && cells.size() == 1) s.width = 1.5;
      ax.series.push_back(std::move(s));
      columns.emplace_back(sig + suffix, col);
    };
    for (const auto& sig : upper) add(top, sig);
    for (const auto& sig : lower) add(bottom, sig);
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
  csv = ts > 0.0 ? "t_s" : "t";
  for (const auto& c : columns) csv += ",\"" + c.first + "\"";
  csv += '\n';
  for (std::size_t i = 0; t_col && i < t_col->size(); ++i) {
    csv += num((*t_col)[i]);
    for (const auto& c : columns) csv += "," + (i < c.second->size() ? num((*c.second)[i]) : std::string());
    csv += '\n';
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
  const bool band = flag(p, "band", true);
  const auto exact = exact_curve(in, select_cells(g, where(p)), metric);
  constexpr double none = std::numeric_limits<double>::quiet_NaN();
  // series label → points (x, mean, ci95, exact), and the x axis each series uses
  std::map<std::string, std::vector<std::array<double, 4>>> pts;
  std::vector<std::string> order;
  std::map<std::string, std::string> axis_of;
  for (auto c : select_cells(g, where(p))) {
    const auto& co = g.cells[c].coords;
    const std::string label = by.empty() ? metric : (co.contains(by) ? coord_text(co[by]) : "");
    const auto it = xs.count(label) ? xs.find(label) : xs.find("");
    if (it == xs.end()) continue;  // this series has no x axis declared
    if (!co.contains(it->second) || !co[it->second].is_number()) continue;
    const Aggregate* a = find_metric(in, c, metric);
    const Aggregate* x = exact ? find_metric(in, c, exact->metric) : nullptr;
    if (!a && !x) continue;
    if (!pts.count(label)) order.push_back(label);
    pts[label].push_back({co[it->second].get<double>(), a ? a->mean : none, a ? a->ci95 : none, x ? x->mean : none});
    axis_of[label] = it->second;
  }
  if (pts.empty())
    throw PlotError(p.name, "no cell has a value of '" + metric + "' and a numeric value on the x axis" +
                                (metric.starts_with("exact_") || metric.starts_with("expected_")
                                     ? " (exact metrics need [experiment] method = \"exact\" or \"both\")"
                                     : ""));
  // one subplot per distinct x axis
  std::vector<std::string> axes_used;
  for (const auto& l : order)
    if (std::find(axes_used.begin(), axes_used.end(), axis_of[l]) == axes_used.end()) axes_used.push_back(axis_of[l]);
  Figure fig;
  fig.name = p.name;
  fig.title = str(p, "title", metric);
  fig.subplot_height_px = axes_used.size() > 1 ? 360 : 480;
  csv = "series,x_axis,x," + metric + "_mean," + metric + "_ci95" + (exact ? "," + exact->metric : std::string()) + "\n";
  std::size_t colour = 0;
  for (const auto& axis : axes_used) {
    Axes ax;
    ax.log_x = log_for(p, "log_x", axis);
    ax.x_label = axis;
    if (p.options.contains("x_label")) {  // a string, or { <axis> = "label" } per subplot
      const auto& xl = p.options["x_label"];
      if (xl.is_string() && axes_used.size() == 1) ax.x_label = xl.get<std::string>();
      if (xl.is_object() && xl.contains(axis) && xl[axis].is_string()) ax.x_label = xl[axis].get<std::string>();
    }
    ax.y_label = str(p, "y_label", metric + " (mean, 95% CI)");
    ax.log_y = log_for(p, "log_y", axis);
    if (p.options.contains("y_range")) {  // one y range for every subplot, to compare across x axes
      const auto& r = p.options["y_range"];
      if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number())
        throw PlotError(p.name, "y_range must be [lo, hi]");
      ax.y_range = Range{r[0].get<double>(), r[1].get<double>()};
    }
    for (const auto& l : order) {
      if (axis_of[l] != axis) continue;
      auto v = pts[l];
      std::sort(v.begin(), v.end());
      Series s;
      s.label = l;
      s.markers = true;
      s.color = palette(colour++);
      Series ex;  // the exact curve, in the series' colour, dashed
      ex.label = l + ": " + (exact ? exact->label : std::string());
      ex.color = s.color;
      ex.style = LineStyle::dashed;
      ex.width = 1.5;
      bool has_mc = false;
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
        csv += "\"" + l + "\"," + axis + "," + num(q[0]) + "," + num(q[1]) + "," + num(q[2]) +
               (exact ? "," + num(q[3]) : std::string()) + "\n";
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
  h.x_label = str(p, "x_label", xa);
  h.y_label = str(p, "y_label", ya);
  h.value_label = metric;
  h.log_x = flag(p, "log_x");
  h.log_y = flag(p, "log_y");
  h.x.assign(xs.begin(), xs.end());
  h.y.assign(ys.begin(), ys.end());
  h.values.assign(h.y.size(), std::vector<double>(h.x.size(), std::nan("")));
  csv = xa + "," + ya + "," + metric + "_mean\n";
  for (auto c : cells) {
    const auto& co = g.cells[c].coords;
    if (!(co.contains(xa) && co[xa].is_number() && co.contains(ya) && co[ya].is_number())) continue;
    const auto ix = std::distance(h.x.begin(), std::find(h.x.begin(), h.x.end(), co[xa].get<double>()));
    const auto iy = std::distance(h.y.begin(), std::find(h.y.begin(), h.y.end(), co[ya].get<double>()));
    const Aggregate* a = find_metric(in, c, metric);
    const double v = a ? a->mean : std::numeric_limits<double>::quiet_NaN();
    h.values[static_cast<std::size_t>(iy)][static_cast<std::size_t>(ix)] = v;
    csv += num(co[xa].get<double>()) + "," + num(co[ya].get<double>()) + "," + num(v) + "\n";
  }
  write_png(h, png);
}

// |G_F(e^{jω})| and its phase for every selected cell's predictor (Eq. 14).
void frequency_response(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv) {
  const Grid& g = *in.grid;
  const std::string by = str(p, "label_by");
  const int points = p.options.value("points", 400);
  std::vector<double> omega;
  for (int i = 0; i < points; ++i) omega.push_back(std::pow(10.0, -3.0 + (std::log10(M_PI) + 3.0) * i / (points - 1)));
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
  csv = "cell,label,omega,magnitude,phase_deg\n";
  std::size_t colour = 0;
  for (auto c : select_cells(g, where(p))) {
    nlohmann::json a;
    try {
      a = analyze_predictor(*(*in.cells)[c].experiment);
    } catch (const std::exception& e) {
      throw PlotError(p.name, std::string("cell ") + std::to_string(c) + ": " + e.what());
    }
    FilterTransferFunction tf;
    tf.num = a["gf"]["num"].get<std::vector<double>>();
    tf.den = a["gf"]["den"].get<std::vector<double>>();
    Series sm, sp;
    sm.label = sp.label = cell_label(g, c, by);
    sm.color = sp.color = palette(colour++);
    for (double w : omega) {
      const auto z = tf.frequency_response(w);
      sm.x.push_back(w);
      sm.y.push_back(std::abs(z));
      sp.x.push_back(w);
      sp.y.push_back(std::arg(z) * 180.0 / M_PI);
      csv += std::to_string(c) + ",\"" + sm.label + "\"," + num(w) + "," + num(std::abs(z)) + "," +
             num(std::arg(z) * 180.0 / M_PI) + "\n";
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
       "solid #ddd;margin:.5em 0}pre{background:#f7f7f7;padding:1em;overflow:auto;font-size:.85em}</style></head>"
       "<body>\n";
  h << "<h1>" << html_escape(in.title) << "</h1>\n";
  const auto& prov = in.provenance;
  h << "<p>" << g.cells.size() << " cell(s) × " << prov.value("replicates", 1) << " replicate(s); "
    << prov["status"]["failed"].get<std::size_t>() << " failed run(s); " << prov["timings"]["seconds"].get<double>()
    << " s.</p>\n";
  if (!in.expectations->empty()) {
    h << "<h2>Expectations</h2>\n<table><tr><th class=l>claim</th><th>verdict</th><th class=l>values</th></tr>\n";
    for (const auto& v : *in.expectations) {
      const bool dev = v.json.contains("deviation");
      const std::string cls = v.pass ? "pass" : (dev ? "dev" : "fail");
      const std::string word = v.pass ? "PASS" : (dev ? "DEVIATION" : "FAIL");
      h << "<tr><td class=l><b>" << html_escape(v.json["name"].get<std::string>()) << "</b><br>"
        << html_escape(v.json["claim"].get<std::string>()) << "</td><td class=" << cls << ">" << word
        << "</td><td class=l>" << html_escape(v.detail);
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
  for (const auto& a : g.axes) h << "<th class=l>" << html_escape(a) << "</th>";
  std::vector<std::string> shown = {"var_e", "var_e_true", "offset", "var_u", "var_du", "var_pred", "iae"};
  if (prov.contains("exact") && prov["exact"]["method"] != "monte-carlo")
    for (const char* m : {"exact_stable", "exact_var_e", "exact_var_u", "exact_offset_load", "exact_gain_margin",
                          "exact_phase_margin", "exact_delay_margin"})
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
      << " unstable, " << x["not_linear_cells"] << " not linear (simulated only).</p>\n";
    std::ostringstream rows;
    for (std::size_t c = 0; c < prov["cells"].size(); ++c) {
      const auto& ce = prov["cells"][c]["exact"];
      if (ce["linear"].get<bool>() && ce["stable"].get<bool>()) continue;
      rows << "<tr><td>" << c << "</td><td class=l>" << html_escape(g.cells[c].coords.dump()) << "</td><td class=l>"
           << (ce["linear"].get<bool>() ? "unstable (spectral radius " + num(ce["spectral_radius"].get<double>()) + ")"
                                        : html_escape(ce["not_linear"][0].get<std::string>()))
           << "</td></tr>\n";
    }
    if (!rows.str().empty())
      h << "<table><tr><th>cell</th><th class=l>axes</th><th class=l>not analysed, or unstable</th></tr>\n"
        << rows.str() << "</table>\n";
    if (x.contains("boundaries") && !x["boundaries"].empty()) {
      h << "<p>Where stability changes along a grid axis (bisected on the exact spectral radius):</p>\n"
           "<table><tr><th class=l>axis</th><th class=l>other coordinates</th><th>stable at</th><th>unstable at</th>"
           "<th>boundary</th></tr>\n";
      for (const auto& b : x["boundaries"])
        h << "<tr><td class=l>" << html_escape(b["axis"].get<std::string>()) << "</td><td class=l>"
          << html_escape(b["where"].dump()) << "</td><td>" << num(b["stable"].get<double>()) << "</td><td>"
          << num(b["unstable"].get<double>()) << "</td><td>"
          << (b.contains("boundary") ? num(b["boundary"].get<double>()) : std::string("—")) << "</td></tr>\n";
      h << "</table>\n";
    }
    if (x.contains("check")) {
      const auto& ck = x["check"];
      h << "<p>Monte Carlo against exact: " << ck["outside"] << " of " << ck["compared"]
        << " cell means lie outside their 95% interval around the exact expected value of the same estimator "
           "(about 5% would by chance).</p>\n";
      if (!ck["cells"].empty()) {
        h << "<table><tr><th>cell</th><th class=l>axes</th><th class=l>metric</th><th>Monte Carlo</th><th>±95%</th>"
             "<th>exact</th></tr>\n";
        for (const auto& f : ck["cells"])
          h << "<tr><td>" << f["cell"] << "</td><td class=l>" << html_escape(g.cells[f["cell"].get<std::size_t>()].coords.dump())
            << "</td><td class=l>" << html_escape(f["metric"].get<std::string>()) << "</td><td>"
            << num(f["monte_carlo"].get<double>()) << "</td><td>" << num(f["ci95"].get<double>()) << "</td><td>"
            << num(f["expected"].get<double>()) << "</td></tr>\n";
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
  static constexpr ReportFunctions functions{&check_plots, &write_plots, &write_index_html, &html_escape};
  return &functions;
}
