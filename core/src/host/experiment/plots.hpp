// [[plot]] declarations of an experiment file, read into a toml-free form
// that the report assembly (reports/) validates against the grid and draws.
//
//   [[plot]]
//   name = "fig4"                      file name of the PNG (letters, digits, - and _)
//   kind = "timeseries" | "metric_vs_param" | "tradeoff" | "heatmap" | "frequency_response"
//   title = "…"                         and the kind's own keys (see reports/report.hpp)
#pragma once

#include "config.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace delaylab {

struct PlotSpec {
  std::string name, kind;
  nlohmann::json options;  // every key of the table, name and kind included
  std::string at;          // file:line:column
};

std::vector<PlotSpec> parse_plots(const ExperimentDocument& doc);

// The figure a one-cell experiment without [[plot]] gets, so that every
// first run draws a picture: y(t), y*(t) and ŷ(t+d|t) over u(t), replicate 0,
// named "response" (response.png beside trace.csv).
PlotSpec default_response_plot(const Experiment& e);

}  // namespace delaylab
