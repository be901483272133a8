// `delaylab plugins` and `delaylab describe NAME`, both from the declarations.
#include "common.hpp"

#include <nlohmann/json.hpp>

#include <iomanip>
#include <iostream>

namespace delaylab::cli {

namespace {
nlohmann::json param_json(const ParamDecl& d) {
  nlohmann::json j{{"name", d.name}, {"type", std::string(to_string(d.type))}, {"required", d.required()},
                   {"valid", d.valid_description()}, {"unit", d.unit}, {"doc", d.doc}};
  if (d.default_value) j["default"] = format_value(*d.default_value);
  if (!d.choices.empty()) j["choices"] = d.choices;
  if (d.min) j["min"] = *d.min;
  if (d.max) j["max"] = *d.max;
  return j;
}
}  // namespace

int command_plugins(bool json, const CommonOptions& common) {
  const PluginRegistry reg = load_registry(common);
  const PluginKind kinds[] = {PluginKind::plant, PluginKind::disturbance, PluginKind::predictor,
                              PluginKind::controller};
  if (json) {
    nlohmann::json out = nlohmann::json::array();
    for (PluginKind k : kinds)
      for (const PluginEntry* e : reg.of_kind(k)) {
        nlohmann::json params = nlohmann::json::array();
        for (const auto& p : e->params) params.push_back(param_json(p));
        out.push_back({{"kind", std::string(to_string(k))}, {"name", e->name}, {"version", e->version},
                       {"summary", e->summary}, {"file", e->file.string()}, {"parameters", params}});
      }
    std::cout << out.dump(2) << '\n';
    return exit_ok;
  }
  for (PluginKind k : kinds) {
    const auto list = reg.of_kind(k);
    std::cout << to_string(k) << "s:\n";
    if (list.empty()) std::cout << "  (none)\n";
    for (const PluginEntry* e : list)
      std::cout << "  " << std::left << std::setw(24) << e->name << std::setw(8) << e->version << e->summary << '\n';
  }
  return exit_ok;
}

int command_describe(const std::string& name, const CommonOptions& common) {
  const PluginRegistry reg = load_registry(common);
  const PluginEntry* e = reg.find_any(name);
  if (!e) {
    std::string all;
    for (const auto& x : reg.entries()) all += (all.empty() ? "" : ", ") + x->name;
    std::vector<std::string> names;
    for (const auto& x : reg.entries()) names.push_back(x->name);
    const std::string near = did_you_mean(name, names);
    throw UnknownPluginError("unknown plugin '" + name + "'" + (near.empty() ? "" : "; did you mean '" + near + "'?") +
                             " (available: " + all + ")");
  }
  std::cout << e->name << " " << e->version << " (" << to_string(e->kind) << ")\n  " << e->summary << "\n  file: "
            << e->file.string() << "\n\nparameters:\n";
  if (e->params.empty()) std::cout << "  (none)\n";
  for (const auto& p : e->params) {
    std::cout << "  " << p.name << " (" << to_string(p.type) << (p.unit.empty() ? "" : ", " + p.unit) << ")"
              << (p.default_value ? " = " + format_value(*p.default_value) : std::string(" [required]")) << "\n"
              << "      " << p.doc << "\n      valid: " << p.valid_description() << '\n';
  }
  return exit_ok;
}

}  // namespace delaylab::cli
