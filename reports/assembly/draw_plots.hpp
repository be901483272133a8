// Drawing each kind of plot: one function per kind (draw_timeseries.cpp,
// draw_metric_vs_param.cpp, draw_tradeoff.cpp, draw_heatmap.cpp, draw_frequency_response.cpp),
// each writing its PNG and returning the data behind it as CSV text, and the
// cell lookups they share. write_plots() (write_plots.cpp) picks the kind.
#pragma once

#include "report.hpp"

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace delaylab::reports::assembly {

// The plot `p` of `in` into `png`; `csv` receives the data drawn. Throw PlotError.
void timeseries(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv);
void metric_vs_param(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv);
// One metric against another, a line per series as its knob sweeps.
void tradeoff(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv);
void heatmap(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv);
// |G_F(e^{jω})| and its phase for every selected cell's predictor (Eq. 14).
void frequency_response(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv);

const Experiment& experiment_of(const ReportInput& in, std::size_t c);
// The axes whose values differ among `cells`: what a legend must say.
std::vector<std::string> varying_axes(const Grid& g, const std::vector<std::size_t>& cells);
// "Rw/Rv = 0.01, K_p = −1" for cell c over `axes` (those it has).
std::string cell_text(const ReportInput& in, std::size_t c, const std::vector<std::string>& axes);
// The aggregate of `metric` in cell c, or none (an exact metric of a cell the
// exact analysis did not cover).
const Aggregate* find_metric(const ReportInput& in, std::size_t c, const std::string& metric);
// Why cell c has no finite value of a metric where it could have one ("unstable:
// spectral radius 1.02 ≥ 1", "infinite", "no run finished"); empty where it has
// one, or could not (an exact metric of a loop that is not linear).
std::string missing_value(const ReportInput& in, std::size_t c, const Aggregate* a, bool exact_metric);
// An exact metric (exact_*, expected_*) is a value, not an estimate: it has no interval.
bool is_exact_metric(const std::string& metric);

}  // namespace delaylab::reports::assembly
