// `delaylab run` and `delaylab validate`.
#include "common.hpp"

#include "atomic_file.hpp"
#include "engine.hpp"
#include "metrics.hpp"

#include <delaylab/version.hpp>

#include <nlohmann/json.hpp>

#include <cmath>
#include <iostream>

namespace delaylab::cli {

namespace {
nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json plugins_json(const Experiment& e) {
  nlohmann::json j = nlohmann::json::array();
  auto add = [&](const PluginSpec& s) {
    j.push_back({{"kind", std::string(to_string(s.entry->kind))}, {"name", s.entry->name},
                 {"version", s.entry->version}, {"file", s.entry->file.string()}});
  };
  add(e.plant);
  add(e.predictor);
  add(e.controller);
  for (const auto& d : e.disturbances) add(d);
  return j;
}
}  // namespace

int command_validate(const RunOptions& opt, const CommonOptions& common) {
  const PluginRegistry reg = load_registry(common);
  const Experiment e = load_document(opt).resolve(reg);
  std::cout << opt.file.string() << ": ok (" << e.name << ": " << e.samples << " samples, plant '"
            << e.plant.entry->name << "', predictor '" << e.predictor.entry->name << "', controller '"
            << e.controller.entry->name << "')\n";
  return exit_ok;
}

int command_run(const RunOptions& opt, const CommonOptions& common) {
  const PluginRegistry reg = load_registry(common);
  const ExperimentDocument doc = load_document(opt);
  const Experiment e = doc.resolve(reg);
  const std::filesystem::path dir = opt.out.empty() ? std::filesystem::path("out") / e.name : opt.out;

  const Engine engine(e);
  const RunResult r = engine.run(engine.run_key(0, 0));
  const Metrics m = compute_metrics(r.trace, metrics_window(e));

  nlohmann::json summary;
  summary["tool"] = {{"name", "delaylab"}, {"version", version_string}, {"plugin_abi", plugin_abi_version}};
  summary["experiment"] = e.to_json();
  summary["plugins"] = plugins_json(e);
  summary["status"] = {{"ok", r.status.ok()}, {"message", r.status.message}, {"sample", r.status.sample}};
  nlohmann::json metrics = nlohmann::json::object();
  for (const auto& name : metric_names()) metrics[name] = number_or_null(m.at(name));
  summary["metrics"] = metrics;

  write_trace_csv(r.trace, dir / "trace.csv");
  write_file_atomically(dir / "summary.json", summary.dump(2) + "\n");
  if (!opt.quiet) {
    std::cout << e.name << ": " << r.trace.samples << " samples -> " << (dir / "trace.csv").string() << ", "
              << (dir / "summary.json").string() << '\n';
    std::cout << "  var_e = " << m.at("var_e") << ", offset = " << m.at("offset") << ", iae = " << m.at("iae") << '\n';
  }
  if (!r.status.ok()) {
    std::cerr << "delaylab: run failed: " << r.status.message << '\n';
    return exit_run_failed;
  }
  return exit_ok;
}

}  // namespace delaylab::cli
