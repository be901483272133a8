#include "labels.hpp"

#include "human.hpp"

#include <delaylab/continuous.hpp>

#include <algorithm>

namespace delaylab {

namespace {

// "disturbance[0].size" → the spec of disturbance[0] and "size"
const PluginSpec* plugin_section(const Experiment& e, const std::string& section) {
  if (section == "plant") return &e.plant;
  if (section == "predictor") return &e.predictor;
  if (section == "controller") return &e.controller;
  for (const auto& d : e.disturbances)
    if (d.section == section) return &d;
  return nullptr;
}

// The keys of `[model] from = "<form>"` (gain, tau, theta, …), written as the
// model's: "model θ", so that a mismatch axis is not read as the plant's.
const std::vector<ParamDecl>& model_form_declarations() {
  static const std::vector<ParamDecl> decls = [] {
    std::vector<ParamDecl> all;
    for (const auto& form : continuous_forms())
      for (ParamDecl d : continuous_form_parameters(form)) {
        if (std::any_of(all.begin(), all.end(), [&](const ParamDecl& x) { return x.name == d.name; })) continue;
        d.symbol = "model " + d.display();
        all.push_back(std::move(d));
      }
    return all;
  }();
  return decls;
}

}  // namespace

const ParamDecl* declaration_of(const Experiment& e, const std::string& path) {
  const auto dot = path.find('.');
  if (dot == std::string::npos) return nullptr;
  const std::string section = path.substr(0, dot), key = path.substr(dot + 1);
  if (const PluginSpec* spec = plugin_section(e, section)) return spec->entry ? spec->entry->param(key) : nullptr;
  static const std::vector<SectionDecl> sections = section_declarations();
  for (const auto& s : sections)
    if (s.name == section)
      for (const auto& d : s.keys)
        if (d.name == key) return &d;
  if (section == "model")
    for (const auto& d : model_form_declarations())
      if (d.name == key) return &d;
  return nullptr;
}

std::string axis_label(const Experiment& e, const std::string& axis, bool with_unit) {
  const ParamDecl* d = declaration_of(e, axis);
  if (!d) return axis;
  return d->display() + (with_unit && !d->unit.empty() ? " [" + d->unit + "]" : "");
}

std::string coordinate_text(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number()) return format_number(v.get<double>());
  if (v.is_array()) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + coordinate_text(v[i]);
    return s + "]";
  }
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  return v.dump();
}

std::string coordinate_label(const Experiment& e, const std::string& axis, const nlohmann::json& value) {
  const ParamDecl* d = declaration_of(e, axis);
  if (!d) return value.is_string() ? value.get<std::string>() : axis + " = " + coordinate_text(value);
  return d->display() + " = " + coordinate_text(value) + (d->unit.empty() ? "" : " " + d->unit);
}

std::string signal_label(const Experiment& e, const std::string& signal) {
  static const std::pair<const char*, const char*> fixed[] = {
      {"t", "t"},       {"y", "y(t)"}, {"y_true", "y(t) noise-free"}, {"y_sp", "y*(t)"},
      {"u", "u(t)"},    {"xi", "ξ(t)"}, {"yhat", "ŷ(t+d|t)"}};
  for (const auto& [name, label] : fixed)
    if (signal == name) return label;
  const auto& names = e.predictor.extra_signals;
  const auto it = std::find(names.begin(), names.end(), signal);
  if (it != names.end()) {
    const auto i = static_cast<std::size_t>(it - names.begin());
    if (i < e.predictor.extra_labels.size()) return e.predictor.extra_labels[i];
  }
  return signal;
}

std::string metric_label(const std::string& metric) {
  static const std::pair<const char*, const char*> names[] = {
      {"var_e", "var(y − y*)"},
      {"var_e_true", "var(y − y*), noise-free y"},
      {"iae", "Σ |y − y*|"},
      {"ise", "Σ (y − y*)²"},
      {"offset", "offset: mean of y* − y"},
      {"var_u", "var(u)"},
      {"var_du", "var(Δu)"},
      {"var_pred", "var(y(t+d) − ŷ(t+d|t))"},
      {"mean_pred", "mean of y(t+d) − ŷ(t+d|t)"},
      {"overshoot", "overshoot (fraction of the step)"},
      {"settling_time", "settling time [samples]"},
      {"stable", "stable (1) or not (0)"},
      {"spectral_radius", "spectral radius of the loop"},
      {"offset_setpoint", "offset after a unit y* step"},
      {"offset_load", "offset after a unit load step"},
      {"ise_setpoint", "Σ e² after a unit y* step (noise-free)"},
      {"ise_load", "Σ e² after a unit load step (noise-free)"},
      {"gain_margin", "gain margin"},
      {"phase_margin", "phase margin [°]"},
      {"delay_margin", "delay margin [samples]"},
      {"delay_margin_samples", "extra delay survived [samples]"},
      {"delay_margin_s", "delay margin [s]"},
      {"gain_margin_lower", "lower gain margin"},
      {"ms", "Ms = max |S|"},
      {"ms_omega", "ω of Ms [rad/sample]"},
      {"mt", "Mt = max |T|"},
      {"mt_omega", "ω of Mt [rad/sample]"}};
  auto plain = [&](const std::string& m) -> std::string {
    for (const auto& [name, label] : names)
      if (m == name) return label;
    return m;
  };
  if (metric.rfind("exact_", 0) == 0) return plain(metric.substr(6)) + ", exact stationary";
  if (metric.rfind("expected_", 0) == 0) return plain(metric.substr(9)) + ", exact expected";
  return plain(metric);
}

}  // namespace delaylab
