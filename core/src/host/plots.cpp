#include "plots.hpp"

#include "document.hpp"

#include <regex>
#include <set>

namespace delaylab {

std::vector<PlotSpec> parse_plots(const ExperimentDocument& document) {
  const ExperimentDocument::Impl& doc = *document.impl_;
  std::vector<PlotSpec> out;
  const toml::node* node = doc.root.get("plot");
  if (!node) return out;
  const toml::array* arr = node->as_array();
  if (!arr || !arr->is_array_of_tables())
    throw ConfigError(origin_of(doc, "plot", node) + ": plot: expected [[plot]] entries");
  static const std::set<std::string> kinds = {"timeseries", "metric_vs_param", "heatmap", "frequency_response"};
  static const std::regex name_re("[A-Za-z0-9_-]{1,100}");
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
    if (!std::regex_match(p.name, name_re))
      throw ConfigError(p.at + ": " + path + ".name: a plot needs name = \"…\" of letters, digits, - and _, at most 100 "
                                             "(its file name)");
    if (reserved.count(p.name))
      throw ConfigError(p.at + ": " + path + ".name: '" + p.name + "' is taken: " + p.name +
                        ".csv is the run's own file; name the plot otherwise");
    if (!names.insert(p.name).second) throw ConfigError(p.at + ": " + path + ".name: a second plot named '" + p.name + "'");
    if (!kinds.count(p.kind))
      throw ConfigError(p.at + ": " + path + ".kind: expected one of timeseries, metric_vs_param, heatmap, "
                                             "frequency_response");
    p.options = toml_to_json(t);
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace delaylab
