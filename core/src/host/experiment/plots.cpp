#include "plots.hpp"

#include "document.hpp"

#include <algorithm>
#include <set>

namespace delaylab {
namespace {

// letters, digits, - and _, at most 100 (a plot's name is its file name)
bool is_plot_name(const std::string& name) {
  return !name.empty() && name.size() <= 100 && std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
  });
}

}  // namespace

std::vector<PlotSpec> parse_plots(const ExperimentDocument& document) {
  const ExperimentDocument::Impl& doc = *document.impl_;
  std::vector<PlotSpec> out;
  const toml::node* node = doc.root.get("plot");
  if (!node) return out;
  const toml::array* arr = node->as_array();
  if (!arr || !arr->is_array_of_tables())
    throw ConfigError(origin_of(doc, "plot", node) + ": plot: expected [[plot]] entries");
  static const std::set<std::string> kinds = {"timeseries", "metric_vs_param", "tradeoff", "heatmap",
                                                 "frequency_response"};
  // <name>.csv and <name>.png sit beside the run's own files
  static const std::set<std::string> reserved = {"cells", "trace"};
  std::set<std::string> names;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const toml::table& t = *(*arr)[i].as_table();
    PlotSpec p;
    p.at = origin_of(doc, "plot[" + std::to_string(i) + "]", &t);
    const std::string path = "plot[" + std::to_string(i) + "]";
    p.name = t["name"].value<std::string>().value_or("");
    p.kind = t["kind"].value<std::string>().value_or("");
    if (!is_plot_name(p.name))
      throw ConfigError(p.at + ": " + path + ".name: a plot needs name = \"…\" of letters, digits, - and _, at most 100 "
                                             "(its file name)");
    if (reserved.count(p.name))
      throw ConfigError(p.at + ": " + path + ".name: '" + p.name + "' is taken: " + p.name +
                        ".csv is the run's own file; name the plot otherwise");
    if (!names.insert(p.name).second) throw ConfigError(p.at + ": " + path + ".name: a second plot named '" + p.name + "'");
    if (!kinds.count(p.kind))
      throw ConfigError(p.at + ": " + path + ".kind: expected one of timeseries, metric_vs_param, tradeoff, "
                                             "heatmap, frequency_response");
    p.options = toml_to_json(t);
    out.push_back(std::move(p));
  }
  return out;
}

PlotSpec default_response_plot(const Experiment& e) {
  PlotSpec p;
  p.name = "response";
  p.kind = "timeseries";
  p.at = (e.file.empty() ? e.name : e.file.string()) + " (no [[plot]]: the default response figure)";
  const std::string title = e.name + ": predictor '" + e.predictor.entry->name + "', controller '" +
                            e.controller.entry->name + "'" + (e.replicates > 1 ? ", replicate 0" : "");
  p.options = {{"name", p.name}, {"kind", p.kind}, {"title", title},
               {"signals", {"y_sp", "y", "yhat"}}, {"lower", {"u"}}};
  return p;
}

}  // namespace delaylab
