// Drawing a heatmap plot: a metric over two grid axes, one cell per pixel block.
#include "draw_plots.hpp"

#include "csv.hpp"
#include "labels.hpp"
#include "plot_options.hpp"

#include <delaylab/reports/heatmap.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

namespace delaylab::reports::assembly {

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
  const bool exact_metric = is_exact_metric(metric);
  std::vector<std::string> missing_at;  // the grey cells, and why (the caption)
  std::set<std::string> reasons;
  for (auto c : cells) {
    const auto& co = g.cells[c].coords;
    if (!(co.contains(xa) && co[xa].is_number() && co.contains(ya) && co[ya].is_number())) continue;
    const auto ix = std::distance(h.x.begin(), std::find(h.x.begin(), h.x.end(), co[xa].get<double>()));
    const auto iy = std::distance(h.y.begin(), std::find(h.y.begin(), h.y.end(), co[ya].get<double>()));
    const Aggregate* a = find_metric(in, c, metric);
    const double v = a ? a->mean : std::numeric_limits<double>::quiet_NaN();
    h.values[static_cast<std::size_t>(iy)][static_cast<std::size_t>(ix)] = v;
    if (!std::isfinite(v)) {
      missing_at.push_back("(" + num(co[xa].get<double>()) + ", " + num(co[ya].get<double>()) + ")");
      // one reason a kind: the spectral radius differs from cell to cell
      if (const std::string why = missing_value(in, c, a, exact_metric); !why.empty())
        reasons.insert(why.starts_with("unstable") ? "unstable: spectral radius ≥ 1" : why);
    }
    csv += csv_line({num(co[xa].get<double>()), num(co[ya].get<double>()), num(v)});
  }
  if (!missing_at.empty()) {
    std::string at, why;
    for (std::size_t j = 0; j < missing_at.size() && j < 6; ++j) at += (j ? ", " : "") + missing_at[j];
    if (missing_at.size() > 6) at += " and " + std::to_string(missing_at.size() - 6) + " more";
    for (const auto& r : reasons) why += (why.empty() ? "" : "; ") + r;
    h.notes.push_back("Grey (NaN): no value of " + metric + " at (" + h.x_label + ", " + h.y_label + ") = " + at + " (" +
                      (why.empty() ? std::string("NaN or infinite") : why) + ").");
  }
  write_png(h, png);
}

}  // namespace delaylab::reports::assembly
