// Reading one [[plot]] table (PlotSpec, plots.hpp): its keys, their types and
// the grid axes, metrics and ranges they name. A declaration that does not fit
// throws ConfigError naming the plot, its file:line and the key; check_plots()
// calls these before the runs and the drawing code again to read the values.
#pragma once

#include "config.hpp"
#include "grid.hpp"
#include "plots.hpp"

#include <delaylab/innovation.hpp>

#include <nlohmann/json.hpp>

#include <cstddef>
#include <map>
#include <string>
#include <vector>

namespace delaylab::reports::assembly {

[[noreturn]] void bad(const PlotSpec& p, const std::string& key, const std::string& msg);
// Every key of the table is "name", "kind", "title" or one of `allowed` (else: did you mean, and the valid ones).
void check_keys(const PlotSpec& p, const std::vector<std::string>& allowed);

std::string str(const PlotSpec& p, const std::string& key, const std::string& def = "");
bool flag(const PlotSpec& p, const std::string& key, bool def = false);
nlohmann::json where(const PlotSpec& p);
void need_axis(const PlotSpec& p, const Grid& g, const std::string& key, const std::string& axis);
void need_metric(const PlotSpec& p, const std::string& key = "metric");
// log_x = true (every subplot) or { <axis> = true } (the subplots of those x axes)
bool log_for(const PlotSpec& p, const std::string& key, const std::string& axis);
std::vector<std::string> strings(const PlotSpec& p, const std::string& key, std::vector<std::string> def);
long replicate_of(const PlotSpec& p);
// x axis per series label: a string applies to all (key "")
std::map<std::string, std::string> x_axes(const PlotSpec& p, const std::string& key = "x");

// A coordinate as a person writes it (labels.hpp); also the key of x = { <label> = … }.
std::string coord_text(const nlohmann::json& v);
// A number as the CSV files and messages write it: %.10g.
std::string num(double v);
// A coordinate as one CSV field (csv_line quotes it where needed), numbers to full precision.
std::string csv_coord(const nlohmann::json& v);

// { <signal> = "…" } and { <signal> = <number> } tables of a timeseries plot.
std::map<std::string, std::string> signal_texts(const PlotSpec& p, const std::string& key);
std::map<std::string, double> signal_scales(const PlotSpec& p);

// frequency_response: the plot's ω from 10^-3 to π, and a predictor's G_F from its analysis (Eq. 14).
std::vector<double> frequencies(const PlotSpec& p);
FilterTransferFunction filter_of(const nlohmann::json& analysis);

// [lo, hi], finite and increasing (and positive on a log axis), as `key` = [lo, hi].
void need_range(const PlotSpec& p, const std::string& key, bool log);
// A string, or { <axis> = "…" } per subplot.
void need_label(const PlotSpec& p, const std::string& key, bool per_axis);
// log_x / log_y: true or false, or { <axis> = true } for metric_vs_param's subplots.
void need_log(const PlotSpec& p, const std::string& key, bool per_axis);
// Every selected cell's coordinate on `axis` is a finite number (positive on a log axis).
void need_numeric(const PlotSpec& p, const Grid& g, const std::vector<std::size_t>& cells, const std::string& key,
                  const std::string& axis, bool log);

}  // namespace delaylab::reports::assembly
