// Reading one [[plot]] table: see plot_options.hpp.
#include "plot_options.hpp"

#include "expect.hpp"
#include "human.hpp"
#include "labels.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace delaylab::reports::assembly {

[[noreturn]] void bad(const PlotSpec& p, const std::string& key, const std::string& msg) {
  throw ConfigError(p.at + ": plot '" + p.name + "'" + (key.empty() ? "" : "." + key) + ": " + msg);
}

void check_keys(const PlotSpec& p, const std::vector<std::string>& allowed) {
  std::vector<std::string> all = {"name", "kind", "title"};
  all.insert(all.end(), allowed.begin(), allowed.end());
  for (auto it = p.options.begin(); it != p.options.end(); ++it)
    if (std::find(all.begin(), all.end(), it.key()) == all.end()) {
      const std::string near = did_you_mean(it.key(), all);
      std::string valid;
      for (const auto& a : all) valid += (valid.empty() ? "" : ", ") + a;
      bad(p, it.key(), "unknown key for a " + p.kind + " plot" + (near.empty() ? "" : "; did you mean '" + near + "'?") +
                           " (valid: " + valid + ")");
    }
}

std::string str(const PlotSpec& p, const std::string& key, const std::string& def) {
  if (!p.options.contains(key)) return def;
  if (!p.options[key].is_string()) bad(p, key, "expected a string");
  return p.options[key].get<std::string>();
}
bool flag(const PlotSpec& p, const std::string& key, bool def) {
  if (!p.options.contains(key)) return def;
  if (!p.options[key].is_boolean()) bad(p, key, "expected true or false");
  return p.options[key].get<bool>();
}
nlohmann::json where(const PlotSpec& p) {
  if (!p.options.contains("where")) return nlohmann::json::object();
  if (!p.options["where"].is_object()) bad(p, "where", "expected a table of axis = value");
  return p.options["where"];
}
void need_axis(const PlotSpec& p, const Grid& g, const std::string& key, const std::string& axis) {
  if (std::find(g.axes.begin(), g.axes.end(), axis) == g.axes.end()) {
    std::string valid;
    for (const auto& a : g.axes) valid += (valid.empty() ? "" : ", ") + a;
    bad(p, key, "'" + axis + "' is not a grid axis (axes: " + (valid.empty() ? "none" : valid) + ")");
  }
}
void need_metric(const PlotSpec& p, const std::string& key) {
  if (!p.options.contains(key)) bad(p, key, "missing: a metric, e.g. " + key + " = \"var_e\"");
  const std::string m = str(p, key);
  const auto& names = expectation_metrics();  // the Monte Carlo metrics and the exact ones
  if (std::find(names.begin(), names.end(), m) == names.end()) {
    const std::string near = did_you_mean(m, names);
    bad(p, key, "unknown metric '" + m + "'" + (near.empty() ? "" : "; did you mean '" + near + "'?"));
  }
}
// log_x = true (every subplot) or { <axis> = true } (the subplots of those x axes)
bool log_for(const PlotSpec& p, const std::string& key, const std::string& axis) {
  if (!p.options.contains(key)) return false;
  const auto& v = p.options[key];
  if (v.is_boolean()) return v.get<bool>();
  if (v.is_object()) return v.contains(axis) && v[axis].is_boolean() && v[axis].get<bool>();
  bad(p, key, "expected true or false, or { <axis> = true }");
}
std::vector<std::string> strings(const PlotSpec& p, const std::string& key, std::vector<std::string> def) {
  if (!p.options.contains(key)) return def;
  std::vector<std::string> out;
  if (!p.options[key].is_array()) bad(p, key, "expected a list of signal names");
  for (const auto& v : p.options[key]) {
    if (!v.is_string()) bad(p, key, "expected a list of signal names");
    out.push_back(v.get<std::string>());
  }
  return out;
}
long replicate_of(const PlotSpec& p) {
  if (!p.options.contains("replicate")) return 0;
  if (!p.options["replicate"].is_number_integer() || p.options["replicate"].get<long>() < 0)
    bad(p, "replicate", "expected an integer ≥ 0");
  return p.options["replicate"].get<long>();
}
// x axis per series label: a string applies to all
std::map<std::string, std::string> x_axes(const PlotSpec& p, const std::string& key) {
  std::map<std::string, std::string> out;
  if (!p.options.contains(key)) bad(p, key, "missing: the swept axis, e.g. " + key + " = \"predictor.alpha\"");
  const auto& x = p.options[key];
  if (x.is_string()) {
    out[""] = x.get<std::string>();
  } else if (x.is_object()) {
    for (auto it = x.begin(); it != x.end(); ++it) {
      if (!it.value().is_string()) bad(p, key + "." + it.key(), "expected an axis name");
      out[it.key()] = it.value().get<std::string>();
    }
  } else {
    bad(p, key, "expected an axis name or { <series label> = \"<axis>\", … }");
  }
  return out;
}

// A coordinate as a person writes it (labels.hpp); also the key of x = { <label> = … }.
std::string coord_text(const nlohmann::json& v) { return coordinate_text(v); }

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

std::string csv_coord(const nlohmann::json& v) {  // one field, for csv_line (csv.hpp) to quote as needed
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number()) return num(v.get<double>());
  return v.dump();
}

// { <signal> = "…" } and { <signal> = <number> } tables of a timeseries plot.
std::map<std::string, std::string> signal_texts(const PlotSpec& p, const std::string& key) {
  std::map<std::string, std::string> out;
  if (!p.options.contains(key)) return out;
  if (!p.options[key].is_object()) bad(p, key, "expected a table of <signal> = \"legend text\"");
  for (auto it = p.options[key].begin(); it != p.options[key].end(); ++it) {
    if (!it.value().is_string()) bad(p, key + "." + it.key(), "expected a string");
    out[it.key()] = it.value().get<std::string>();
  }
  return out;
}
std::map<std::string, double> signal_scales(const PlotSpec& p) {
  std::map<std::string, double> out;
  if (!p.options.contains("scale")) return out;
  if (!p.options["scale"].is_object()) bad(p, "scale", "expected a table of <signal> = <factor>");
  for (auto it = p.options["scale"].begin(); it != p.options["scale"].end(); ++it) {
    if (!it.value().is_number() || !std::isfinite(it.value().get<double>()) || it.value().get<double>() == 0)
      bad(p, "scale." + it.key(), "expected a finite number other than 0");
    out[it.key()] = it.value().get<double>();
  }
  return out;
}

// frequency_response: the plot's ω from 10^-3 to π, and a predictor's G_F from its analysis (Eq. 14).
std::vector<double> frequencies(const PlotSpec& p) {
  const int points = p.options.value("points", 400);
  std::vector<double> omega;
  for (int i = 0; i < points; ++i) omega.push_back(std::pow(10.0, -3.0 + (std::log10(M_PI) + 3.0) * i / (points - 1)));
  return omega;
}
FilterTransferFunction filter_of(const nlohmann::json& analysis) {
  FilterTransferFunction tf;
  tf.num = analysis["gf"]["num"].get<std::vector<double>>();
  tf.den = analysis["gf"]["den"].get<std::vector<double>>();
  return tf;
}

// [lo, hi], finite and increasing (and positive on a log axis), as `key` = [lo, hi].
void need_range(const PlotSpec& p, const std::string& key, bool log) {
  if (!p.options.contains(key)) return;
  const auto& r = p.options[key];
  if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number())
    bad(p, key, "expected [from, to], two numbers");
  const double lo = r[0].get<double>(), hi = r[1].get<double>();
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi))
    bad(p, key, "[" + num(lo) + ", " + num(hi) + "] must be finite and increasing (from < to)");
  if (log && !(lo > 0)) bad(p, key, "a log axis needs positive limits, got [" + num(lo) + ", " + num(hi) + "]");
}

// A string, or { <axis> = "…" } per subplot.
void need_label(const PlotSpec& p, const std::string& key, bool per_axis) {
  if (!p.options.contains(key)) return;
  const auto& v = p.options[key];
  if (v.is_string()) return;
  if (per_axis && v.is_object() &&
      std::all_of(v.begin(), v.end(), [](const nlohmann::json& e) { return e.is_string(); }))
    return;
  bad(p, key, per_axis ? "expected a string, or { <axis> = \"…\" }" : "expected a string");
}

// log_x / log_y: true or false, or { <axis> = true } for metric_vs_param's subplots.
void need_log(const PlotSpec& p, const std::string& key, bool per_axis) {
  if (!p.options.contains(key)) return;
  const auto& v = p.options[key];
  if (v.is_boolean()) return;
  if (per_axis && v.is_object() &&
      std::all_of(v.begin(), v.end(), [](const nlohmann::json& e) { return e.is_boolean(); }))
    return;
  bad(p, key, per_axis ? "expected true or false, or { <axis> = true }" : "expected true or false");
}

// Every selected cell's coordinate on `axis` is a finite number (positive on a log axis).
void need_numeric(const PlotSpec& p, const Grid& g, const std::vector<std::size_t>& cells, const std::string& key,
                  const std::string& axis, bool log) {
  for (auto c : cells) {
    const auto& co = g.cells[c].coords;
    if (!co.contains(axis)) continue;
    if (!co[axis].is_number() || !std::isfinite(co[axis].get<double>()))
      bad(p, key, "'" + axis + "' has the value " + co[axis].dump() + " in cell " + std::to_string(c) +
                      ": an axis of a plot needs finite numbers");
    if (log && !(co[axis].get<double>() > 0))
      bad(p, key, "a log " + key.substr(0, 1) + " axis needs positive values, got " + num(co[axis].get<double>()) +
                      " ('" + axis + "' in cell " + std::to_string(c) + ")");
  }
}

}  // namespace delaylab::reports::assembly
