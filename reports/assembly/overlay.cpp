// `delaylab diff`'s figures: one plot of two runs of one experiment drawn
// over each other, the baseline dashed and the new solid in the same colour,
// from the data each run wrote beside its picture (<plot>.csv, whose header
// tells the plot's kind: report.cpp writes it); a heat map's change is a
// heat map of each cell's relative change.
#include "report.hpp"

#include "csv_read.hpp"

#include <delaylab/reports/heatmap.hpp>
#include <delaylab/reports/palette.hpp>
#include <delaylab/reports/plot.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>

namespace delaylab::reports {

namespace {

using Rows = std::vector<std::vector<std::string>>;

double number(const std::string& s) {
  if (s.empty()) return std::nan("");
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() ? v : std::nan("");
}

bool finite_any(const std::vector<double>& v) {
  return std::any_of(v.begin(), v.end(), [](double y) { return std::isfinite(y); });
}

// A log x axis where the data's x are positive and span two decades or more
// (the CSV does not carry the plot's own log_x).
bool wants_log(const std::vector<double>& xs) {
  double lo = INFINITY, hi = 0;
  for (double x : xs) {
    if (!std::isfinite(x)) continue;
    if (x <= 0) return false;
    lo = std::min(lo, x), hi = std::max(hi, x);
  }
  return hi > 0 && hi / lo >= 100.0;
}

// The two runs' series of one subplot: `key` names a line, the same in both.
struct Pair {
  std::string key;
  std::vector<double> x[2], y[2];
};

void add_pairs(Axes& ax, std::vector<Pair>& pairs, bool markers) {
  std::size_t colour = 0;
  for (Pair& p : pairs) {
    const Color c = palette(colour++);
    for (int side = 0; side < 2; ++side) {
      if (!finite_any(p.y[side])) continue;
      Series s;
      s.label = (side == 0 ? "baseline: " : "new: ") + p.key;
      s.x = std::move(p.x[side]);
      s.y = std::move(p.y[side]);
      s.color = c;
      s.style = side == 0 ? LineStyle::dashed : LineStyle::solid;
      s.width = side == 0 ? 2.6 : 1.6;  // the baseline wider beneath: both stay in view where they agree
      s.markers = markers && side == 1;
      ax.series.push_back(std::move(s));
    }
  }
}

// metric_vs_param: series, x_axis, x, <other axes…>, M_mean, M_ci95[, exact]
void metric_overlay(Figure& fig, const Rows* rows[2]) {
  const auto mean_of = [](const std::vector<std::string>& h) {
    return std::size_t(std::find_if(h.begin(), h.end(), [](const std::string& c) { return c.ends_with("_mean"); }) -
                       h.begin());
  };
  const auto& newest = rows[1]->front();
  std::vector<std::string> axes;
  std::map<std::string, std::vector<Pair>> by_axis;
  for (int side = 0; side < 2; ++side)
    for (std::size_t r = 1, mean = mean_of(rows[side]->front()); r < rows[side]->size(); ++r) {
      const auto& header = rows[side]->front();
      if (mean >= header.size()) break;  // the baseline's plot was of another kind
      const auto& row = (*rows[side])[r];
      if (row.size() != header.size()) continue;
      std::string key = row[0];
      for (std::size_t k = 3; k < mean; ++k) key += (key.empty() ? "" : ", ") + header[k] + " = " + row[k];
      if (key.empty()) key = header[mean].substr(0, header[mean].size() - 5);
      auto& pairs = by_axis[row[1]];
      if (pairs.empty() && std::find(axes.begin(), axes.end(), row[1]) == axes.end()) axes.push_back(row[1]);
      auto it = std::find_if(pairs.begin(), pairs.end(), [&](const Pair& p) { return p.key == key; });
      if (it == pairs.end()) it = pairs.insert(pairs.end(), Pair{key, {}, {}});
      it->x[side].push_back(number(row[2]));
      it->y[side].push_back(number(row[mean]));
    }
  const std::size_t mean = mean_of(newest);
  for (const std::string& axis : axes) {
    Axes ax;
    ax.x_label = axis;
    ax.y_label = newest[mean].substr(0, newest[mean].size() - 5) + " (mean)";
    std::vector<double> xs;
    for (const Pair& p : by_axis[axis]) xs.insert(xs.end(), p.x[1].begin(), p.x[1].end());
    ax.log_x = wants_log(xs);
    add_pairs(ax, by_axis[axis], true);
    fig.subplots.push_back(std::move(ax));
  }
}

// timeseries: t (or t_s), then one column a signal (of a cell); u and the
// other inputs below, as the run's own figure puts them.
void timeseries_overlay(Figure& fig, const Rows* rows[2]) {
  const auto& header = rows[1]->front();
  std::vector<Pair> upper, lower;
  for (std::size_t k = 1; k < header.size(); ++k) {
    const auto at = std::find(rows[0]->front().begin(), rows[0]->front().end(), header[k]);
    if (at == rows[0]->front().end()) continue;  // a signal the baseline did not draw
    const std::size_t col[2] = {std::size_t(at - rows[0]->front().begin()), k};
    Pair p{header[k], {}, {}};
    for (int side = 0; side < 2; ++side)
      for (std::size_t r = 1; r < rows[side]->size(); ++r) {
        const auto& row = (*rows[side])[r];
        if (row.size() <= col[side]) continue;
        p.x[side].push_back(number(row[0]));
        p.y[side].push_back(number(row[col[side]]));
      }
    (header[k] == "u" || header[k].starts_with("u (") ? lower : upper).push_back(std::move(p));
  }
  fig.share_x = true;
  for (auto* group : {&upper, &lower}) {
    if (group->empty()) continue;
    Axes ax;
    ax.x_label = header[0] == "t_s" ? "t [s]" : "t [samples]";
    add_pairs(ax, *group, false);
    fig.subplots.push_back(std::move(ax));
  }
}

// frequency_response: cell, label, omega, magnitude, phase_deg
void frequency_overlay(Figure& fig, const Rows* rows[2]) {
  std::vector<Pair> magnitude, phase;
  for (int side = 0; side < 2; ++side)
    for (std::size_t r = 1; r < rows[side]->size(); ++r) {
      const auto& row = (*rows[side])[r];
      if (row.size() != 5) continue;
      for (auto* group : {&magnitude, &phase}) {
        auto it = std::find_if(group->begin(), group->end(), [&](const Pair& p) { return p.key == row[1]; });
        if (it == group->end()) it = group->insert(group->end(), Pair{row[1], {}, {}});
        it->x[side].push_back(number(row[2]));
        it->y[side].push_back(number(row[group == &magnitude ? 3 : 4]));
      }
    }
  fig.share_x = true;
  Axes mag, ph;
  mag.y_label = "|G_F(e^jω)|";
  mag.log_x = mag.log_y = true;
  ph.y_label = "phase [°]";
  ph.x_label = "ω [rad/sample]";
  ph.log_x = true;
  add_pairs(mag, magnitude, false);
  add_pairs(ph, phase, false);
  fig.subplots.push_back(std::move(mag));
  fig.subplots.push_back(std::move(ph));
}

// heatmap: X, Y, M_mean. Two heat maps cannot lie over each other: the
// picture of the change is the relative change of each cell, in per cent.
void heatmap_change(const std::string& name, const Rows* rows[2], const std::filesystem::path& png) {
  const auto& header = rows[1]->front();
  std::map<std::pair<double, double>, double> base;
  for (std::size_t r = 1; r < rows[0]->size(); ++r) {
    const auto& row = (*rows[0])[r];
    if (row.size() == 3) base[{number(row[0]), number(row[1])}] = number(row[2]);
  }
  std::vector<double> xs, ys;
  std::map<std::pair<double, double>, double> change;
  for (std::size_t r = 1; r < rows[1]->size(); ++r) {
    const auto& row = (*rows[1])[r];
    if (row.size() != 3) continue;
    const std::pair<double, double> at{number(row[0]), number(row[1])};
    const auto b = base.find(at);
    const double v = number(row[2]);
    change[at] = b == base.end() || b->second == 0 ? std::nan("") : 100.0 * (v - b->second) / std::abs(b->second);
    xs.push_back(at.first), ys.push_back(at.second);
  }
  for (auto* v : {&xs, &ys}) {
    std::sort(v->begin(), v->end());
    v->erase(std::unique(v->begin(), v->end()), v->end());
  }
  Heatmap h;
  h.name = name;
  h.title = name + ": change from the baseline";
  h.x_label = header[0];
  h.y_label = header[1];
  h.value_label = header[2].substr(0, header[2].size() - 5) + ": (new − baseline) / |baseline| [%]";
  h.x = xs;
  h.y = ys;
  h.log_x = wants_log(xs);
  h.log_y = wants_log(ys);
  h.values.assign(ys.size(), std::vector<double>(xs.size(), std::nan("")));
  for (const auto& [at, v] : change) {
    const auto ix = std::size_t(std::find(xs.begin(), xs.end(), at.first) - xs.begin());
    const auto iy = std::size_t(std::find(ys.begin(), ys.end(), at.second) - ys.begin());
    h.values[iy][ix] = v;
  }
  write_png(h, png);
}

}  // namespace

bool write_overlay(const std::string& name, const std::string& baseline_csv, const std::string& new_csv,
                   const std::filesystem::path& png) {
  const Rows baseline = csv_rows(baseline_csv, "baseline " + name + ".csv");
  const Rows now = csv_rows(new_csv, "new " + name + ".csv");
  if (baseline.empty() || now.empty()) return false;
  const Rows* rows[2] = {&baseline, &now};
  const auto& header = now.front();
  Figure fig;
  fig.name = name;
  fig.title = name + ": baseline dashed, new solid";
  const bool mean = std::any_of(header.begin(), header.end(), [](const std::string& h) { return h.ends_with("_mean"); });
  if (header.size() > 3 && header[0] == "series" && header[1] == "x_axis" && header[2] == "x" && mean)
    metric_overlay(fig, rows);
  else if (!header.empty() && (header[0] == "t" || header[0] == "t_s"))
    timeseries_overlay(fig, rows);
  else if (header == std::vector<std::string>{"cell", "label", "omega", "magnitude", "phase_deg"})
    frequency_overlay(fig, rows);
  else if (header.size() == 3 && header[2].ends_with("_mean")) {
    heatmap_change(name, rows, png);
    return true;
  } else
    return false;
  fig.subplots.erase(std::remove_if(fig.subplots.begin(), fig.subplots.end(),
                                    [](const Axes& ax) { return ax.series.empty(); }),
                     fig.subplots.end());
  if (fig.subplots.empty()) return false;
  fig.subplot_height_px = fig.subplots.size() > 1 ? 360 : 480;
  write_png(fig, png);
  return true;
}

}  // namespace delaylab::reports
