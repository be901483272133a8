#include "plots.hpp"

#include "document.hpp"

#include <regex>
#include <set>

namespace delaylab {

namespace {
nlohmann::json to_json(const toml::node& n) {
  if (n.is_string()) return n.as_string()->get();
  if (n.is_integer()) return n.as_integer()->get();
  if (n.is_floating_point()) return n.as_floating_point()->get();
  if (n.is_boolean()) return n.as_boolean()->get();
  if (const toml::table* t = n.as_table()) {
    nlohmann::json j = nlohmann::json::object();
    for (auto&& [k, v] : *t) j[std::string(k.str())] = to_json(v);
    return j;
  }
  if (const toml::array* a = n.as_array()) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& v : *a) j.push_back(to_json(v));
    return j;
  }
  return nullptr;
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
  static const std::set<std::string> kinds = {"timeseries", "metric_vs_param", "heatmap", "frequency_response"};
  static const std::regex name_re("[A-Za-z0-9_-]+");
  std::set<std::string> names;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const toml::table& t = *(*arr)[i].as_table();
    PlotSpec p;
    p.at = origin_of(doc, "plot[" + std::to_string(i) + "]", &t);
    const std::string path = "plot[" + std::to_string(i) + "]";
    p.name = t["name"].value<std::string>().value_or("");
    p.kind = t["kind"].value<std::string>().value_or("");
    if (!std::regex_match(p.name, name_re))
      throw ConfigError(p.at + ": " + path + ".name: a plot needs name = \"…\" of letters, digits, - and _ (its file name)");
    if (!names.insert(p.name).second) throw ConfigError(p.at + ": " + path + ".name: a second plot named '" + p.name + "'");
    if (!kinds.count(p.kind))
      throw ConfigError(p.at + ": " + path + ".kind: expected one of timeseries, metric_vs_param, heatmap, "
                                             "frequency_response");
    p.options = to_json(t);
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace delaylab
