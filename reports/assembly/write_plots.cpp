// The data files of a report: every plot's PNG and the CSV of what it draws,
// one kind at a time (draw_plots.hpp); and the library's table of functions
// for the CLI, which loads it at run time (report.hpp).
#include "report.hpp"

#include "atomic_file.hpp"
#include "draw_plots.hpp"
#include "parallel.hpp"

#include <delaylab/reports/plot.hpp>

namespace delaylab::reports {

using namespace assembly;

std::vector<std::string> write_plots(const ReportInput& in) {
  // Each plot reads the results and writes files of its own (its PNG and
  // CSV; the fonts are per thread, text.cpp), so the plots are drawn in
  // parallel: encoding a PNG is most of a report's time. What comes out is
  // put in the declarations' order, as one plot after the other gives it.
  const std::vector<PlotSpec>& plots = *in.plots;
  std::vector<std::string> failure(plots.size());  // the plot's error, if it failed
  std::vector<char> failed(plots.size(), 0);
  parallel_for_each(std::size_t{0}, plots.size(), [&](std::size_t i) {
    const PlotSpec& p = plots[i];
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
      failure[i] = p.at + ": " + e.what();
      failed[i] = 1;
      return;
    }
    write_file_atomically(in.out_dir / (p.name + ".csv"), csv);
  });
  std::vector<std::string> pngs;
  std::string errors;
  for (std::size_t i = 0; i < plots.size(); ++i) {
    if (failed[i])
      errors += (errors.empty() ? "" : "\n") + failure[i];
    else
      pngs.push_back(plots[i].name + ".png");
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
