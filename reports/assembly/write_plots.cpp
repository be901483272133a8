// The data files of a report: every plot's PNG and the CSV of what it draws,
// one kind at a time (draw_plots.hpp); and the library's table of functions
// for the CLI, which loads it at run time (report.hpp).
#include "report.hpp"

#include "atomic_file.hpp"
#include "draw_plots.hpp"

#include <delaylab/reports/plot.hpp>

namespace delaylab::reports {

using namespace assembly;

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
      else if (p.kind == "tradeoff")
        tradeoff(in, p, png, csv);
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

}  // namespace delaylab::reports

extern "C" const delaylab::reports::ReportFunctions* delaylab_report_functions() {
  using namespace delaylab::reports;
  static constexpr ReportFunctions functions{&check_plots,  &write_plots,       &write_index_html, &html_escape,
                                             &html_numbers, &write_line_figure, &write_overlay};
  return &functions;
}
