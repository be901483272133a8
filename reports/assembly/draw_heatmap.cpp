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

}  // namespace delaylab::reports::assembly
