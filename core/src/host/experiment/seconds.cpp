#include "seconds.hpp"

#include <delaylab/errors.hpp>
#include <delaylab/limits.hpp>

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <string_view>
#include <utility>
#include <vector>

namespace delaylab {

namespace {

// One key in seconds and the parameter it stands for.
struct TimeKey {
  std::string section_path;  // "disturbance[0]", "setpoint.steps[1]", …
  std::string seconds_key;   // "at_s"
  std::string key;           // "at"
  bool per_second = false;   // X_per_s: multiplied by Ts, not divided
  bool integer = false;      // must be a whole number of samples
};

std::string seconds_name(const std::string& name) {
  const std::string suffix = "_samples";
  if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
    return name.substr(0, name.size() - suffix.size()) + "_s";
  return name + "_s";
}

std::string number_text(double v) {
  std::ostringstream os;
  os.precision(12);
  os << v;
  return os.str();
}

// A table of the document by path ("experiment", "disturbance[2]", "setpoint.steps[0]").
toml::table* table_at(toml::table& root, const std::string& path) {
  toml::node_view<toml::node> v = root.at_path(path);
  return v ? v.as_table() : nullptr;
}

}  // namespace

const std::vector<HostTimeKey>& host_time_keys() {
  static const std::vector<HostTimeKey> keys = {{"experiment", "horizon_s", "samples"},
                                                {"metrics", "start_s", "start"},
                                                {"metrics", "end_s", "end"},
                                                {"metrics", "offset_s", "offset_samples"},
                                                {"setpoint.steps", "at_s", "at"}};
  return keys;
}

std::string seconds_key_of(const ParamDecl& d) {
  if (d.unit == "samples" && (d.type == ParamType::integer || d.type == ParamType::number)) return seconds_name(d.name);
  if (d.unit == "per sample" && d.type == ParamType::number) return d.name + "_per_s";
  return {};
}

namespace {

// The time keys a table may hold, given what it is.
void plugin_keys(const PluginRegistry& reg, PluginKind kind, const std::string& path, const toml::table& t,
                 std::vector<TimeKey>& out) {
  const auto name = t["plugin"].value<std::string>();
  if (!name) return;
  const PluginEntry* entry = nullptr;
  try {
    entry = &reg.find(kind, *name);
  } catch (const Error&) {
    return;  // resolution reports the unknown plugin
  }
  for (const ParamDecl& d : entry->params) {
    const bool integer = d.type == ParamType::integer;
    if (d.unit == "samples" && (integer || d.type == ParamType::number))
      out.push_back({path, seconds_name(d.name), d.name, false, integer});
    else if (d.unit == "per sample" && d.type == ParamType::number)
      out.push_back({path, d.name + "_per_s", d.name, true, false});
  }
}

// A table time keys may live in: a plugin's section, whose declarations name
// its time keys, or one of the host's, with its own (whole samples each).
struct TimeTable {
  std::string path;  // "experiment", "setpoint.steps[1]", "disturbance[0]", …
  const toml::table* table = nullptr;
  std::optional<PluginKind> kind;
  std::vector<std::pair<const char*, const char*>> host_keys;  // (in seconds, in samples)
};

// Every such table the document has, in the order their keys are checked.
std::vector<TimeTable> time_tables(const toml::table& root) {
  std::vector<TimeTable> out;
  const auto add = [&](std::string path, const toml::node* n, std::optional<PluginKind> kind,
                       std::string_view host_section) {
    std::vector<std::pair<const char*, const char*>> host_keys;
    for (const HostTimeKey& k : host_time_keys())
      if (k.section == host_section) host_keys.emplace_back(k.seconds_key, k.key);
    if (const toml::table* t = n ? n->as_table() : nullptr) out.push_back({std::move(path), t, kind, std::move(host_keys)});
  };
  add("experiment", root.get("experiment"), std::nullopt, "experiment");
  add("metrics", root.get("metrics"), std::nullopt, "metrics");
  if (const toml::array* steps = root.at_path("setpoint.steps").as_array())
    for (std::size_t i = 0; i < steps->size(); ++i)
      add("setpoint.steps[" + std::to_string(i) + "]", &(*steps)[i], std::nullopt, "setpoint.steps");
  add("predictor", root.get("predictor"), PluginKind::predictor, "");
  add("controller", root.get("controller"), PluginKind::controller, "");
  if (const toml::array* ds = root["disturbance"].as_array())
    for (std::size_t i = 0; i < ds->size(); ++i)
      add("disturbance[" + std::to_string(i) + "]", &(*ds)[i], PluginKind::disturbance, "");
  return out;
}

std::vector<TimeKey> time_keys(const std::vector<TimeTable>& tables, const PluginRegistry& reg) {
  std::vector<TimeKey> keys;
  for (const TimeTable& t : tables) {
    if (t.kind) plugin_keys(reg, *t.kind, t.path, *t.table, keys);
    for (const auto& [seconds, samples] : t.host_keys) keys.push_back({t.path, seconds, samples, false, true});
  }
  return keys;
}

// Whether any key of these tables ends in "_s", as every seconds key does
// (at_s, horizon_s, slope_per_s): most documents have none, and this is
// asked of every grid cell's before its time keys are listed.
bool mentions_seconds(const std::vector<TimeTable>& tables) {
  for (const TimeTable& t : tables)
    for (auto&& [k, v] : *t.table)
      if (k.str().size() > 2 && k.str().substr(k.str().size() - 2) == "_s") return true;
  return false;
}

}  // namespace

std::optional<ExperimentDocument::Impl> with_times_in_samples(const ExperimentDocument::Impl& doc,
                                                             const PluginRegistry& registry) {
  const std::vector<TimeTable> tables = time_tables(doc.root);
  if (!mentions_seconds(tables)) return std::nullopt;
  const std::vector<TimeKey> keys = time_keys(tables, registry);
  auto given = [&](const TimeKey& k) {
    const toml::node_view<const toml::node> t = doc.root.at_path(k.section_path);
    return t && t.as_table() && t.as_table()->contains(k.seconds_key);
  };
  if (std::none_of(keys.begin(), keys.end(), given)) return std::nullopt;

  const double ts = plant_sample_time(doc, registry);
  ExperimentDocument::Impl out = doc;
  for (const TimeKey& k : keys) {
    if (!given(k)) continue;
    toml::table& t = *table_at(out.root, k.section_path);
    const std::string path = k.section_path + "." + k.seconds_key, target = k.section_path + "." + k.key;
    const toml::node* n = doc.root.at_path(k.section_path).as_table()->get(k.seconds_key);
    const std::string at = origin_of(doc, path, n);
    auto fail = [&](const std::string& msg) { throw ConfigError(at + ": " + path + ": " + msg); };
    if (ts <= 0.0)
      fail("a time in seconds needs the plant's sample time, and plant '" +
           doc.root["plant"]["plugin"].value<std::string>().value_or("?") + "' gives none; give " + k.key +
           (k.per_second ? " per sample" : " in samples"));
    if (t.contains(k.key)) fail("give " + k.key + " or " + k.seconds_key + ", not both");
    if (!n->is_number()) fail("expected a number of seconds");
    const double x = n->value<double>().value_or(0.0);
    if (!std::isfinite(x)) fail("expected a finite number of seconds (it is " + number_text(x) + ")");
    double v = k.per_second ? x * ts : x / ts;
    if (!std::isfinite(v))
      fail(number_text(x) + " s at Ts = " + number_text(ts) + " s is " + number_text(v) + (k.per_second ? " per sample" : " samples"));
    if (k.integer) {
      // a count of samples, converted below to the parameter's int64: beyond the longest horizon no time is
      // meaningful, and the conversion of a larger double would not be defined
      if (std::fabs(v) > static_cast<double>(max_samples))
        fail(number_text(x) + " s is " + number_text(v) + " samples of Ts = " + number_text(ts) +
             " s; a time is at most the longest horizon, " + std::to_string(max_samples) + " samples");
      const double whole = std::round(v);
      if (!std::isfinite(v) || std::fabs(v - whole) > 1e-9 * std::max(1.0, std::fabs(v))) {
        const double lo = std::floor(v), hi = lo + 1.0;
        fail(number_text(x) + " s is not a whole number of samples of Ts = " + number_text(ts) +
             " s (it is " + number_text(v) + " samples); the nearest valid times are " + number_text(lo * ts) +
             " s and " + number_text(hi * ts) + " s (samples " + number_text(lo) + " and " + number_text(hi) + ")");
      }
      t.insert_or_assign(k.key, static_cast<std::int64_t>(whole));
    } else {
      t.insert_or_assign(k.key, v);
    }
    t.erase(k.seconds_key);
    out.overrides[target] = at;
  }
  return out;
}

}  // namespace delaylab
