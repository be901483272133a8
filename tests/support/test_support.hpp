// Helpers shared by the tests: the build's plugins and in-memory experiments.
#pragma once

#include "config.hpp"
#include "engine.hpp"
#include "loader.hpp"

#include <string>
#include <vector>

namespace delaylab::test {

// The plugins of this build (loaded once per test executable).
inline const PluginRegistry& registry() {
  static const PluginRegistry reg = PluginRegistry::discover({DELAYLAB_PLUGIN_DIR});
  return reg;
}

inline Experiment resolve(const std::string& toml, const std::vector<std::string>& sets = {}) {
  ExperimentDocument doc = ExperimentDocument::parse_string(toml, "test.toml");
  for (const auto& s : sets) doc.set(s);
  return doc.resolve(registry());
}

inline RunResult run(const Experiment& e, std::uint64_t replicate = 0) {
  const Engine engine(e);
  return engine.run(engine.run_key(0, replicate));
}

// An in-memory experiment: a [plant] section, then [predictor], [controller]
// bodies, and any further sections.
inline std::string experiment(const std::string& plant, const std::string& predictor, const std::string& controller,
                              const std::string& rest = "", long samples = 300) {
  return "[experiment]\nname = \"t\"\nsamples = " + std::to_string(samples) + "\n" + plant + "\n[predictor]\n" +
         predictor + "\n[controller]\n" + controller + "\n" + rest;
}

// Sections used across the loop tests: the paper's PI (Kp = −1.36, τ_I = 14.2
// samples), a unit set-point step at t = 10, and the first-order plant's load step.
inline const std::string pi_controller = "plugin = \"pid\"\nkp = -1.36\nti = 14.2\n";
inline const std::string setpoint_step = "[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n";

// The paper's plants ("Simulation Results and Discussion"), d = 3, noise-free.
inline const char* first_order_plant =
    "[plant]\nplugin = \"arx\"\na = [-0.9321]\nb = [-0.1717]\ndelay = 3\ndisturbance_gain = 0.9329\n";
inline const char* second_order_plant =
    "[plant]\nplugin = \"arx\"\na = [-1.8954, 0.8981]\nb = [0.7975, -0.7758]\ndelay = 3\n";

}  // namespace delaylab::test
