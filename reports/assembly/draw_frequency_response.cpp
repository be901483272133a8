// Drawing a frequency_response plot: the predictor's filter G_F(e^{jω})
// (Eq. 14), magnitude over phase, for every selected cell.
#include "draw_plots.hpp"

#include "analysis.hpp"
#include "csv.hpp"
#include "exact.hpp"
#include "plot_options.hpp"

#include <delaylab/reports/palette.hpp>
#include <delaylab/reports/plot.hpp>

#include <cmath>

namespace delaylab::reports::assembly {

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

}  // namespace delaylab::reports::assembly
