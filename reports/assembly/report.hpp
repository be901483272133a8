// Report assembly: a finished grid into PNG plots (with the CSV data behind
// each), and an index.html that works opened from disk.
//
// Plot kinds ([[plot]] in the experiment file; `where` selects cells by their
// coordinates, as [[expect]] does; a list value matches any of its elements):
//   timeseries       where, replicate = 0, signals = ["y", "y_sp", "yhat"], lower = ["u"],
//                    range = [t0, t1], label_by = "<axis>"  (one series per matched cell),
//                    labels = { <signal> = "legend text" }, scale = { <signal> = factor };
//                    t in seconds (t·Ts, CSV column t_s) when the plant gives its sample time Ts
//   metric_vs_param  metric, x = "<axis>" or { <label> = "<axis>", … } per series,
//                    series_by = "<axis>", where, log_x, log_y (true, or { <axis> = true }
//                    for the subplot of that x axis), band = true (95% CI),
//                    y_range = [lo, hi], share_y = true, x_label = "…" or { <axis> = "…" }
//   tradeoff         x = "<metric>", y = "<metric>" (e.g. var(Δu) and var(e)), series_by = "<axis>",
//                    along = "<axis>" or { <series label> = "<axis>" } (the knob each line follows,
//                    its points joined in the knob's order), where, log_x, log_y, x_label, y_label
//   heatmap          metric, x = "<axis>", y = "<axis>", where, log_x, log_y
//   frequency_response  where: the predictor's G_F(e^{jω}) magnitude and phase
// A plot that cannot be drawn is an error naming the plot.
//
// Figures read without the experiment file: axes and legends write
// parameters by their declared symbols and signals as quantities
// (core/src/host/output/labels.hpp); a legend names what differs between its lines
// ("Rw/Rv = 0.01"). A metric_vs_param line joins only cells that agree on
// every axis but its x axis (one line per combination of the others, which
// its label names; more than the palette can tell apart is an error saying
// which axis to fix), and its subplots share one y range unless share_y =
// false. Over several cells, timeseries lines differ by colour and width
// (wide under narrow); dashes mark the set point and predictions only.
// A figure hides no data (plot.hpp): legends where they cover nothing,
// coincident lines both shown, a cell without a value marked on the axis
// with its reason in the caption, an exact metric drawn without an
// interval, a spectral radius against 1.
#pragma once

#include "expect.hpp"
#include "plots.hpp"
#include "runner.hpp"

#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace delaylab::reports {

// The (cell, replicate) traces the plots need; throws ConfigError naming the
// plot and its file:line when a declaration does not fit the resolved grid:
// everything that can be checked before the runs is (keys and their types,
// axes, cells, replicates, the signals of each cell's trace, ranges, log
// axes over the coordinates, the predictor's analysis), so that a run that
// starts draws every plot unless its results are not finite.
std::vector<std::pair<std::size_t, long>> check_plots(const std::vector<PlotSpec>& plots, const Grid& grid,
                                                      const std::vector<ResolvedCell>& cells);

struct ReportInput {
  std::string title;
  const ExperimentDocument* document = nullptr;
  const Grid* grid = nullptr;
  const std::vector<ResolvedCell>* cells = nullptr;
  const GridResult* result = nullptr;
  const std::vector<std::map<std::string, Aggregate>>* aggregates = nullptr;
  const std::vector<PlotSpec>* plots = nullptr;
  const std::vector<ExpectationResult>* expectations = nullptr;
  const std::map<std::pair<std::size_t, long>, Trace>* traces = nullptr;
  nlohmann::json provenance;  // summary.json's: tool, versions, git revision, seed, status
  std::filesystem::path out_dir;
  double seconds = 0.0;  // how long the runs took (timings.json)
};

// Plots that could not be drawn (each message names the plot, its file:line
// and what is wrong), and the PNGs of those that were.
class PlotsFailed : public ConfigError {
 public:
  PlotsFailed(const std::string& messages, std::vector<std::string> drawn)
      : ConfigError(messages), drawn_(std::move(drawn)) {}
  const std::vector<std::string>& drawn() const noexcept { return drawn_; }

 private:
  std::vector<std::string> drawn_;
};

// Writes DIR/<plot>.png and DIR/<plot>.csv for every plot; returns the PNG
// file names. Throws PlotsFailed when a plot cannot be drawn.
std::vector<std::string> write_plots(const ReportInput& in);

// Text for HTML: &, <, > and " escaped.
std::string html_escape(const std::string& s);
// The same, each number kept on one line (a browser breaks "1e-5" after its
// "-" and "0.1181 ≈ 0.1058" anywhere): for the claim tables' values.
std::string html_numbers(const std::string& s);

// Writes DIR/index.html: every plot, the metrics table, expectations with
// their values, failures, the experiment file, provenance.
void write_index_html(const ReportInput& in, const std::vector<std::string>& pngs);

// A figure of lines that is no grid's plot (`delaylab tune`: the criterion
// along the search, the trade-off curve): one subplot, each line with its
// legend entry; a NaN breaks a line. Writes `png`; throws ConfigError naming it.
struct LineFigure {
  struct Line {
    std::string label;
    std::vector<double> x, y;
    bool markers = false;
    bool step = false;
  };
  std::string name, title, x_label, y_label;
  bool log_x = false, log_y = false;
  std::vector<Line> lines;
};
void write_line_figure(const LineFigure& figure, const std::filesystem::path& png);

// `delaylab diff`: plot `name` of two runs of one experiment in one figure,
// the baseline's data dashed and the new solid (a heat map: each cell's
// relative change), from each run's <plot>.csv text (overlay.cpp); false,
// and nothing written, for data of no plot kind it knows. Throws PlotError
// as write_png() does.
bool write_overlay(const std::string& name, const std::string& baseline_csv, const std::string& new_csv,
                   const std::filesystem::path& png);

// The functions above, for a program that loads this library only when it
// needs them (the CLI, core/cli/report_library.hpp): the library brings
// OpenCV, FreeType and HarfBuzz with it.
struct ReportFunctions {
  decltype(&reports::check_plots) check_plots;
  decltype(&reports::write_plots) write_plots;
  decltype(&reports::write_index_html) write_index_html;
  decltype(&reports::html_escape) html_escape;
  decltype(&reports::html_numbers) html_numbers;
  decltype(&reports::write_line_figure) write_line_figure;
  decltype(&reports::write_overlay) write_overlay;
};

}  // namespace delaylab::reports

// The one symbol a loader looks up, in C linkage so that its name is plain.
extern "C" const delaylab::reports::ReportFunctions* delaylab_report_functions();
