// `delaylab diff BASELINE NEW`: what changed between two runs of the same
// experiment (issue 28 §1), for a reviewer and for a CI step's exit code.
//
// Each side is a run's output folder (its summary.json), a suite's output
// folder (an experiment per sub-folder, matched by name), or a result store
// (results.sqlite: the folder's summary.json beside it, or, alone, the
// grid rebuilt from the experiment the store keeps, as merge does). Cells
// are matched by their coordinates. A metric changes significantly when
//   Monte Carlo: |new − baseline| beyond the half-width of the difference's
//                95% interval: paired where both cells ran the same seeds
//                (cells.csv: t · sd(new_i − base_i) / √n over the runs of
//                one seed, which share their noise), else combined,
//                √(ci95_b² + ci95_n²), the two means taken as independent;
//   exact:       |new − baseline| > max(ε · max(|new|, |baseline|), 1e-12),
//                ε from --exact-tolerance (default 1e-9: the analysis is
//                deterministic, so only rounding may differ); so too a
//                deterministic metric (one replicate: no interval).
// A significant change beyond its --tolerance METRIC=P% (relative to the
// baseline) exceeds it. Exit: 0 nothing significant; 1 significant changes
// within the tolerances given (or none given for that metric), a cell that
// recovered, cells or claims in one side only; 3 a claim's verdict flipped,
// a tolerance is exceeded, or a cell became unstable or had failed runs; 2
// bad input, or two different experiments without --allow-different.
#include "commands.hpp"
#include "common.hpp"
#include "interrupt.hpp"
#include "run_steps.hpp"

#include "atomic_file.hpp"
#include "csv_read.hpp"
#include "exact.hpp"
#include "exact_cells.hpp"
#include "human.hpp"
#include "output_generation.hpp"
#include "outputs.hpp"
#include "report_library.hpp"
#include "result_store.hpp"
#include "utf8.hpp"

#include <delaylab/errors.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <tuple>
#include <unordered_map>

namespace delaylab::cli {

namespace fs = std::filesystem;

namespace {

constexpr int diff_changed = 1, diff_beyond = 3;
constexpr double absolute_rounding = 1e-12;  // below it, a difference of exact values is rounding

// One experiment's results as diff reads them.
struct Results {
  std::string shown;       // as the user named it
  fs::path folder;         // its output folder (plots' data); empty for a store alone
  nlohmann::json summary;  // summary.json, or its parts rebuilt from a store
};

std::string text_of(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

nlohmann::json read_summary(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ConfigError(shown_bytes(file.string()) + ": cannot be read");
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("cells") || !j["cells"].is_array() ||
      !j.contains("experiment"))
    throw ConfigError(shown_bytes(file.string()) + ": not the summary.json of a delaylab run (no \"experiment\" and "
                      "\"cells\"); give a run's output folder, a suite's, or a results.sqlite");
  return j;
}

// A store without its folder's summary.json: the grid rebuilt from the
// experiment the store keeps (its file's text, --set and --reduced) against
// the plugins found here, and its results aggregated as `run` does.
nlohmann::json summary_from_store(const fs::path& file, const CommonOptions& common) {
  const ResultStore store = ResultStore::open(file, false);
  const std::string at = shown_bytes(file.string()) + ": ";
  if (store.shard().count != 1)
    throw ConfigError(at + "shard " + store.shard().str() + " of a grid; combine the shards first (delaylab merge OUT " +
                      "STORE...) and compare the merged output");
  const StoreOrigin& origin = store.origin();
  RunOptions opt;
  opt.file = origin.experiment_file;
  opt.overrides = origin.overrides;
  opt.reduced = origin.reduced;
  opt.quiet = true;
  opt.max_runs = std::numeric_limits<long>::max();  // it ran already
  const PluginRegistry reg = load_registry(common);
  ExperimentDocument doc = ExperimentDocument::parse_text(origin.source, origin.experiment_file);
  for (const auto& s : origin.overrides) doc.set(s);
  PreparedRun p = prepare_run(std::move(doc), opt, reg, false);
  RunnerOptions ro = runner_options(p, opt);
  ro.progress = Progress::none;
  const ChunkPlan plan = plan_chunks(p.cells, p.base().replicates, ro);
  if (const std::string why = store.mismatch(identity_of(p.cells, plan, ro.keep_runs)); !why.empty())
    throw ConfigError(at + "its results are not those of the experiment it keeps, rebuilt here: " + why);
  GridAccumulator acc(plan, ro.keep_runs);
  store.load(acc);
  if (!acc.complete())
    throw ConfigError(at + "unfinished: " + std::to_string(acc.chunks_done()) + " of " + std::to_string(plan.count()) +
                      " chunks; finish it with `delaylab run " + origin.experiment_file + " --resume` (and its --out)");
  const GridResult result = grid_result(std::move(acc));
  auto aggregates = aggregate(result, p.cells.size());
  merge_exact(aggregates, p.cells);
  nlohmann::json s;
  s["experiment"] = p.base().to_json();
  s["axes"] = p.grid.axes;
  s["overrides"] = origin.overrides;
  s["cells"] = cells_json(p.grid, result, aggregates, p.skip, &p.cells);
  s["expectations"] = nlohmann::json::array();
  for (const auto& v : evaluate_expectations(p.expectations, p.grid, aggregates, p.cells)) s["expectations"].push_back(v.json);
  return s;
}

// The experiments a path holds: one (key ""), or a suite's, by folder name.
std::map<std::string, Results> load_side(const fs::path& path, const CommonOptions& common) {
  std::error_code ec;
  const std::string shown = shown_bytes(path.string());
  if (fs::is_regular_file(path, ec)) {
    const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
    if (path.filename() == "summary.json") return {{"", {shown, folder, read_summary(path)}}};
    if (fs::is_regular_file(folder / "summary.json", ec))  // a run's store: its folder says the same, and has the plots
      return {{"", {shown, folder, read_summary(folder / "summary.json")}}};
    return {{"", {shown, {}, summary_from_store(path, common)}}};
  }
  if (!fs::is_directory(path, ec))
    throw ConfigError(shown + ": does not exist; give a run's output folder (out/NAME), a suite's, or a results.sqlite");
  if (fs::is_regular_file(path / "summary.json", ec)) return {{"", {shown, path, read_summary(path / "summary.json")}}};
  std::map<std::string, Results> suite;
  for (const auto& e : fs::directory_iterator(path))
    if (e.is_directory() && fs::is_regular_file(e.path() / "summary.json", ec))
      suite.emplace(e.path().filename().string(),
                    Results{shown_bytes(e.path().string()), e.path(), read_summary(e.path() / "summary.json")});
  if (!suite.empty()) return suite;
  if (fs::is_regular_file(path / store_file_name, ec))
    return {{"", {shown, {}, summary_from_store(path / store_file_name, common)}}};
  throw ConfigError(shown + ": holds no summary.json, no experiment folders with one, and no " +
                    std::string(store_file_name) + "; give a run's output folder, a suite's, or a result store");
}

// "METRIC=2%" or "METRIC=0.02": a relative tolerance.
std::map<std::string, double> parse_tolerances(const std::vector<std::string>& given) {
  std::map<std::string, double> t;
  for (const std::string& g : given) {
    const auto eq = g.find('=');
    std::string value = eq == std::string::npos ? "" : g.substr(eq + 1);
    const bool percent = !value.empty() && value.back() == '%';
    if (percent) value.pop_back();
    char* end = nullptr;
    const double v = value.empty() ? NAN : std::strtod(value.c_str(), &end);
    if (eq == 0 || eq == std::string::npos || !std::isfinite(v) || v < 0 || end != value.c_str() + value.size())
      throw ConfigError("--tolerance " + shown_bytes(g) +
                        ": expected METRIC=P% (a relative change, e.g. var_e=2%) or METRIC=FRACTION (var_e=0.02)");
    t[g.substr(0, eq)] = percent ? v / 100.0 : v;
  }
  return t;
}

// Where two JSON values differ, as "path: baseline → new" lines.
void differences(const nlohmann::json& a, const nlohmann::json& b, const std::string& path, std::vector<std::string>& out) {
  if (a == b) return;
  if (a.is_object() && b.is_object()) {
    std::set<std::string> keys;
    for (const auto& [k, v] : a.items()) keys.insert(k);
    for (const auto& [k, v] : b.items()) keys.insert(k);
    for (const auto& k : keys)
      differences(a.contains(k) ? a[k] : nlohmann::json(), b.contains(k) ? b[k] : nlohmann::json(),
                  path.empty() ? k : path + "." + k, out);
    return;
  }
  const auto shown = [](const nlohmann::json& v) { return v.is_null() ? std::string("(none)") : v.dump(); };
  out.push_back(path + ": " + shown(a) + " → " + shown(b));
}

// What makes two runs the same experiment: its name, its plant, the grid's
// axes and cells, its horizon and metrics window, its method. The rest (the
// predictor, the controller, the seeds, plugin versions, --set) may be the change
// under review: it is listed, not refused.
std::vector<std::string> identity_differences(const nlohmann::json& a, const nlohmann::json& b) {
  std::vector<std::string> out;
  const auto& ea = a["experiment"];
  const auto& eb = b["experiment"];
  const auto part = [](const nlohmann::json& e, const char* section, const char* key) {
    return e.contains(section) && e[section].contains(key) ? e[section][key] : nlohmann::json();
  };
  for (const char* key : {"name", "samples", "method"})
    differences(part(ea, "experiment", key), part(eb, "experiment", key), std::string("experiment.") + key, out);
  const auto plant = [](const nlohmann::json& e) {
    nlohmann::json p = e.value("plant", nlohmann::json::object());
    p.erase("version");
    return p;
  };
  differences(plant(ea), plant(eb), "plant", out);
  differences(ea.value("metrics", nlohmann::json()), eb.value("metrics", nlohmann::json()), "metrics", out);
  differences(a.value("axes", nlohmann::json()), b.value("axes", nlohmann::json()), "grid axes", out);
  return out;
}

std::vector<std::string> setting_differences(const nlohmann::json& a, const nlohmann::json& b) {
  std::vector<std::string> out;
  nlohmann::json ea = a["experiment"], eb = b["experiment"];
  for (auto* e : {&ea, &eb}) {
    (*e)["experiment"].erase("file");  // where each was run from
    (*e)["experiment"].erase("name"), (*e)["experiment"].erase("samples"), (*e)["experiment"].erase("method");
    e->erase("metrics");
    if (e->contains("plant")) (*e)["plant"].erase("params"), (*e)["plant"].erase("plugin");
  }
  differences(ea, eb, "", out);
  differences(a.value("overrides", nlohmann::json::array()), b.value("overrides", nlohmann::json::array()), "--set", out);
  return out;
}

// Each cell's runs that ended well, from cells.csv: per cell, seed → the
// run's metrics (NaN where not finite), in the order of `metrics`. Empty
// without per-run rows (keep_runs off, or a store alone): the comparison
// then has the aggregates only.
struct RunValues {
  std::vector<std::string> metrics;  // cells.csv's metric columns
  std::map<std::size_t, std::unordered_map<std::string, std::vector<double>>> cells;
  std::size_t column(const std::string& metric) const {
    return std::size_t(std::find(metrics.begin(), metrics.end(), metric) - metrics.begin());
  }
};

RunValues runs_of(const Results& r) {
  RunValues out;
  std::error_code ec;
  const fs::path file = r.folder / "cells.csv";
  if (r.folder.empty() || !fs::is_regular_file(file, ec)) return out;
  const auto rows = csv_rows(text_of(file), shown_bytes(file.string()));
  if (rows.empty()) return out;
  const auto& header = rows.front();
  const auto column = [&](const char* name) {
    return std::size_t(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const std::size_t cell = column("cell"), seed = column("seed"), status = column("status");
  if (cell != 0 || seed >= header.size() || status >= header.size() || column("replicate") >= header.size()) return out;
  out.metrics.assign(header.begin() + std::ptrdiff_t(status) + 1, header.end());
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto& row = rows[i];
    if (row.size() != header.size() || row[status] != "ok") continue;
    std::vector<double> values(out.metrics.size(), std::numeric_limits<double>::quiet_NaN());
    for (std::size_t k = 0; k < values.size(); ++k) {
      const std::string& field = row[status + 1 + k];
      char* end = nullptr;
      const double v = std::strtod(field.c_str(), &end);
      if (end == field.c_str() + field.size() && std::isfinite(v)) values[k] = v;
    }
    out.cells[std::stoul(row[cell])].emplace(row[seed], std::move(values));
  }
  return out;
}

// The half-width of the 95% interval of the mean difference over the runs
// both cells ran with the same seed, when those are all the runs behind
// both means (nullopt otherwise): with common seeds, the runs of the two
// sides share their noise, and the paired interval is the sharp one.
std::optional<double> paired_interval(const RunValues& base, std::size_t base_cell, const RunValues& now,
                                      std::size_t now_cell, const std::string& metric, double n_base, double n_now) {
  const auto b = base.cells.find(base_cell), n = now.cells.find(now_cell);
  const std::size_t kb = base.column(metric), kn = now.column(metric);
  if (b == base.cells.end() || n == now.cells.end() || kb == base.metrics.size() || kn == now.metrics.size())
    return std::nullopt;
  std::vector<double> d;
  for (const auto& [seed, values] : n->second) {
    const auto other = b->second.find(seed);
    if (other == b->second.end()) continue;
    const double x = values[kn], y = other->second[kb];
    if (std::isfinite(x) && std::isfinite(y)) d.push_back(x - y);
  }
  if (d.size() < 2 || double(d.size()) != n_base || double(d.size()) != n_now) return std::nullopt;
  double mean = 0, ss = 0;
  for (double v : d) mean += v;
  mean /= double(d.size());
  for (double v : d) ss += (v - mean) * (v - mean);
  const double sd = std::sqrt(ss / double(d.size() - 1));
  return student_t975(d.size() - 1) * sd / std::sqrt(double(d.size()));
}

std::string cell_status(const nlohmann::json& cell) {
  if (cell.contains("exact")) {
    const auto& x = cell["exact"];
    if (x.value("stable", true) == false && !x.value("outputs_bounded", false)) return "unstable";
  }
  if (cell.value("failed", 0) > 0)
    return "failed runs (" + std::to_string(cell["failed"].get<long>()) + " of " +
           std::to_string(cell.value("runs", 0L)) + ")";
  return "ok";
}

bool is_exact_metric(const std::string& name) {
  const auto& names = exact_metric_names();
  return std::find(names.begin(), names.end(), name) != names.end();
}

double value_of(const nlohmann::json& m, const char* key) {
  return m.contains(key) && m[key].is_number() ? m[key].get<double>() : std::numeric_limits<double>::quiet_NaN();
}

struct Change {
  std::size_t cell = 0;
  nlohmann::json axes;
  std::string metric;
  double baseline = 0, now = 0, delta = 0, relative = 0, interval = 0;
  bool exact = false, paired = false, significant = false, beyond = false;
  std::optional<double> tolerance;
};

struct ExperimentDiff {
  std::string key, name;
  std::vector<std::string> refused, settings;  // identity differences, other settings that differ
  std::vector<Change> changes;                 // every metric compared, the significant first, largest first
  nlohmann::json claims = nlohmann::json::array(), statuses = nlohmann::json::array();
  nlohmann::json only_baseline = nlohmann::json::array(), only_new = nlohmann::json::array();
  std::vector<std::string> overlays;  // PNGs written, relative to the report folder
  std::vector<std::string> no_overlay;
  int severity = 0;
  std::size_t significant = 0, beyond = 0;
};

std::string percent(double r) {
  if (!std::isfinite(r)) return r > 0 ? "+∞%" : r < 0 ? "−∞%" : "—";
  return (r >= 0 ? "+" : "") + format_number(100.0 * r, 3) + "%";
}

ExperimentDiff compare(const std::string& key, const Results& base, const Results& now,
                       const std::map<std::string, double>& tolerances, double exact_tolerance) {
  const RunValues base_runs = runs_of(base), new_runs = runs_of(now);
  ExperimentDiff d;
  d.key = key;
  d.name = now.summary["experiment"]["experiment"].value("name", key);
  d.refused = identity_differences(base.summary, now.summary);
  d.settings = setting_differences(base.summary, now.summary);
  std::map<std::string, const nlohmann::json*> base_cells;
  for (const auto& c : base.summary["cells"]) base_cells[c["axes"].dump()] = &c;
  std::set<std::string> matched;
  for (const auto& c : now.summary["cells"]) {
    const std::string at = c["axes"].dump();
    const auto it = base_cells.find(at);
    if (it == base_cells.end()) {
      d.only_new.push_back(c["axes"]);
      continue;
    }
    matched.insert(at);
    const nlohmann::json& b = *it->second;
    const std::string sb = cell_status(b), sn = cell_status(c);
    if (sb != sn) {
      const bool worse = sb == "ok";
      d.statuses.push_back({{"cell", c.value("index", 0)}, {"axes", c["axes"]}, {"baseline", sb}, {"new", sn},
                            {"worse", worse}});
      d.severity = std::max(d.severity, worse ? diff_beyond : diff_changed);
    }
    for (const auto& [metric, m] : c["metrics"].items()) {
      if (!b["metrics"].contains(metric)) continue;
      const auto& mb = b["metrics"][metric];
      Change ch;
      ch.cell = c.value("index", std::size_t{0});
      ch.axes = c["axes"];
      ch.metric = metric;
      ch.baseline = value_of(mb, "mean");
      ch.now = value_of(m, "mean");
      const bool fb = std::isfinite(ch.baseline), fn = std::isfinite(ch.now);
      if (!fb && !fn) continue;  // no value on either side (an unstable cell's: its status says it)
      ch.exact = is_exact_metric(metric);
      ch.delta = ch.now - ch.baseline;
      ch.relative = ch.baseline != 0 ? ch.delta / std::abs(ch.baseline)
                    : ch.delta == 0  ? 0.0
                                     : std::copysign(std::numeric_limits<double>::infinity(), ch.delta);
      const double ca = value_of(mb, "ci95"), cb = value_of(m, "ci95");
      // an interval only where both runs give one (one replicate gives none)
      const bool intervals = !ch.exact && std::isfinite(ca) && std::isfinite(cb) && (ca > 0 || cb > 0);
      // rounding: relative to the larger value, and at least an absolute 1e-12, so that an exact value
      // that is zero up to rounding (an offset of 2e-16 one time, 0 the next) does not change
      const double rounding = std::max(exact_tolerance * std::max(std::abs(ch.baseline), std::abs(ch.now)),
                                       absolute_rounding);
      const std::optional<double> paired =
          ch.exact ? std::nullopt
                   : paired_interval(base_runs, b.value("index", std::size_t{0}), new_runs, ch.cell, metric,
                                     value_of(mb, "n"), value_of(m, "n"));
      ch.paired = paired.has_value();
      ch.interval = paired ? *paired : intervals ? std::hypot(ca, cb) : rounding;
      if (fb != fn) ch.significant = sb == sn;  // a value appeared or vanished; a changed status says why
      else ch.significant = std::abs(ch.delta) > ch.interval && std::abs(ch.delta) > rounding;
      if (const auto t = tolerances.find(metric); t != tolerances.end()) {
        ch.tolerance = t->second;
        ch.beyond = ch.significant && !(std::abs(ch.relative) <= t->second);
      }
      d.significant += ch.significant;
      d.beyond += ch.beyond;
      if (ch.significant) d.severity = std::max(d.severity, ch.beyond ? diff_beyond : diff_changed);
      d.changes.push_back(std::move(ch));
    }
  }
  for (const auto& c : base.summary["cells"])
    if (!matched.count(c["axes"].dump())) d.only_baseline.push_back(c["axes"]);
  // not the same experiment (compared as told, --allow-different): never "no change"
  if (!d.only_baseline.empty() || !d.only_new.empty() || !d.refused.empty()) d.severity = std::max(d.severity, diff_changed);
  std::sort(d.changes.begin(), d.changes.end(), [](const Change& x, const Change& y) {
    if (x.significant != y.significant) return x.significant;
    const double ax = std::isnan(x.relative) ? -1 : std::abs(x.relative), ay = std::isnan(y.relative) ? -1 : std::abs(y.relative);
    if (ax != ay) return ax > ay;
    return std::tie(x.cell, x.metric) < std::tie(y.cell, y.metric);
  });
  // claims: by name
  static const nlohmann::json no_claims = nlohmann::json::array();
  const auto claims_of = [](const Results& r) -> const nlohmann::json& {
    return r.summary.contains("expectations") ? r.summary["expectations"] : no_claims;
  };
  std::map<std::string, const nlohmann::json*> base_claims;
  for (const auto& v : claims_of(base)) base_claims[v.value("name", "")] = &v;
  std::set<std::string> seen;
  for (const auto& v : claims_of(now)) {
    const std::string name = v.value("name", "");
    seen.insert(name);
    const auto it = base_claims.find(name);
    nlohmann::json entry = {{"name", name}, {"claim", v.value("claim", "")}, {"new", v.value("pass", false)},
                            {"new_detail", v.value("detail", "")}};
    if (it == base_claims.end()) {
      entry["baseline"] = nullptr;
      d.severity = std::max(d.severity, diff_changed);
    } else {
      entry["baseline"] = it->second->value("pass", false);
      entry["baseline_detail"] = it->second->value("detail", "");
      if (entry["baseline"] == entry["new"]) continue;
      d.severity = diff_beyond;
    }
    if (v.contains("deviation")) entry["deviation"] = v["deviation"];
    d.claims.push_back(entry);
  }
  for (const auto& [name, v] : base_claims)
    if (!seen.count(name)) {
      d.claims.push_back({{"name", name}, {"claim", v->value("claim", "")}, {"baseline", v->value("pass", false)},
                          {"baseline_detail", v->value("detail", "")}, {"new", nullptr}});
      d.severity = std::max(d.severity, diff_changed);
    }
  return d;
}

std::string verdict_of(const nlohmann::json& pass) {
  return pass.is_null() ? "(absent)" : pass.get<bool>() ? "PASS" : "FAIL";
}

nlohmann::json change_json(const Change& c) {
  nlohmann::json j = {{"cell", c.cell},
                      {"axes", c.axes},
                      {"metric", c.metric},
                      {"kind", c.exact ? "exact" : "monte-carlo"},
                      {"interval_kind", c.exact ? "relative tolerance" : c.paired ? "paired" : "combined"},
                      {"baseline", number_or_null(c.baseline)},
                      {"new", number_or_null(c.now)},
                      {"change", number_or_null(c.delta)},
                      {"relative", number_or_null(c.relative)},
                      {"interval", number_or_null(c.interval)},
                      {"significant", c.significant},
                      {"beyond_tolerance", c.beyond}};
  if (c.tolerance) j["tolerance"] = *c.tolerance;
  return j;
}

std::string cell_words(const nlohmann::json& axes) {
  if (!axes.is_object() || axes.empty()) return "the cell";
  std::string s;
  for (const auto& [k, v] : axes.items()) s += (s.empty() ? "" : ", ") + k + " = " + (v.is_string() ? v.get<std::string>() : v.dump());
  return s;
}

// The overlays of the experiment's own plots: every <plot>.png that both
// folders hold with its data.
void draw_overlays(ExperimentDiff& d, const Results& base, const Results& now, const fs::path& dir,
                   const std::string& prefix) {
  if (base.folder.empty() || now.folder.empty()) {
    d.no_overlay.push_back("a side is a result store without its output folder: no plot data to overlay");
    return;
  }
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(now.folder, ec))
    if (e.path().extension() == ".png" && fs::is_regular_file(fs::path(e.path()).replace_extension(".csv")))
      names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  for (const std::string& name : names) {
    const fs::path b = base.folder / (name + ".csv");
    if (!fs::is_regular_file(b, ec)) {
      d.no_overlay.push_back(name + ": the baseline has no such plot");
      continue;
    }
    const std::string png = prefix + name + ".png";
    if (report_library().write_overlay(name, text_of(b), text_of(now.folder / (name + ".csv")), dir / png))
      d.overlays.push_back(png);
    else
      d.no_overlay.push_back(name + ": its data (" + name + ".csv) are of no plot kind diff knows");
  }
}

std::string esc(const std::string& s) { return report_library().html_escape(s); }

void html_section(std::ostringstream& h, const ExperimentDiff& d, const Results& base, const Results& now) {
  const auto& html_numbers = report_library().html_numbers;
  h << "<section><h2>" << esc(d.name) << (d.key.empty() || d.key == d.name ? "" : " <small>(" + esc(d.key) + ")</small>")
    << "</h2>\n<p>baseline <code>" << esc(base.shown) << "</code>, new <code>" << esc(now.shown) << "</code>: <b>"
    << d.significant << "</b> significant change(s) of " << d.changes.size() << " compared, <b>" << d.beyond
    << "</b> beyond a tolerance; " << d.claims.size() << " claim(s) changed; " << d.statuses.size()
    << " cell(s) changed status.</p>\n";
  if (!d.refused.empty()) {
    h << "<p class=fail>Not the same experiment (compared with --allow-different):</p><ul>";
    for (const auto& r : d.refused) h << "<li><code>" << esc(r) << "</code></li>";
    h << "</ul>\n";
  }
  if (!d.settings.empty()) {
    h << "<p>Settings that differ:</p><ul>";
    for (const auto& s : d.settings) h << "<li><code>" << esc(s) << "</code></li>";
    h << "</ul>\n";
  }
  if (!d.claims.empty()) {
    h << "<h3>Claims</h3><table><tr><th>claim</th><th>baseline</th><th>new</th></tr>\n";
    for (const auto& c : d.claims)
      h << "<tr><td><b>" << esc(c["name"].get<std::string>()) << "</b><br>" << esc(c.value("claim", "")) << "</td><td>"
        << verdict_of(c["baseline"]) << "<br>" << html_numbers(c.value("baseline_detail", "")) << "</td><td>"
        << verdict_of(c["new"]) << "<br>" << html_numbers(c.value("new_detail", "")) << "</td></tr>\n";
    h << "</table>\n";
  }
  if (!d.statuses.empty()) {
    h << "<h3>Cells whose status changed</h3><table><tr><th>cell</th><th>baseline</th><th>new</th></tr>\n";
    for (const auto& s : d.statuses)
      h << "<tr><td>" << s["cell"] << ": " << esc(cell_words(s["axes"])) << "</td><td>" << esc(s["baseline"].get<std::string>())
        << "</td><td class=" << (s["worse"].get<bool>() ? "fail" : "pass") << ">" << esc(s["new"].get<std::string>()) << "</td></tr>\n";
    h << "</table>\n";
  }
  for (const auto* side : {&d.only_baseline, &d.only_new})
    if (!side->empty()) {
      h << "<p>Cells in the " << (side == &d.only_baseline ? "baseline" : "new run") << " only: ";
      for (std::size_t i = 0; i < side->size(); ++i) h << (i ? "; " : "") << esc(cell_words((*side)[i]));
      h << "</p>\n";
    }
  for (const auto& png : d.overlays) h << "<p><img src=\"" << esc(png) << "\" alt=\"" << esc(png) << "\"></p>\n";
  for (const auto& why : d.no_overlay) h << "<p><i>No overlay: " << esc(why) << "</i></p>\n";
  h << "<h3>Metrics, largest change first</h3><table><tr><th>cell</th><th>metric</th><th>baseline</th><th>new</th>"
       "<th>change</th><th>relative</th><th>± interval</th><th>verdict</th></tr>\n";
  // every significant change, and the largest of the others up to a page's worth: a grid of 10 000 cells
  // compares 150 000 values, which diff.json holds
  constexpr std::size_t most_unchanged = 200;
  std::size_t unchanged = 0, left_out = 0;
  for (const Change& c : d.changes) {
    if (!c.significant && ++unchanged > most_unchanged) {
      ++left_out;
      continue;
    }
    const std::string verdict = c.beyond        ? "beyond tolerance " + percent(*c.tolerance).substr(1)
                                : c.significant ? (c.tolerance ? "within tolerance " + percent(*c.tolerance).substr(1)
                                                               : std::string("significant"))
                                                : std::string("—");
    h << "<tr><td>" << c.cell << ": " << esc(cell_words(c.axes)) << "</td><td>" << esc(c.metric)
      << (c.exact ? " <small>(exact)</small>" : "") << "</td><td class=n>" << format_number(c.baseline, 6)
      << "</td><td class=n>" << format_number(c.now, 6) << "</td><td class=n>" << format_number(c.delta, 4)
      << "</td><td class=n>" << percent(c.relative) << "</td><td class=n>" << format_number(c.interval, 3)
      << "</td><td class=\"" << (c.beyond ? "fail" : c.significant ? "deviation" : "") << "\">" << esc(verdict)
      << "</td></tr>\n";
  }
  h << "</table>\n";
  if (left_out > 0)
    h << "<p>" << left_out << " more value(s) without a significant change: see <a href=\"diff.json\">diff.json</a>.</p>\n";
  h << "</section>\n";
}

}  // namespace

int command_diff(const DiffOptions& opt, const CommonOptions& common) {
  const std::map<std::string, double> tolerances = parse_tolerances(opt.tolerances);
  if (!(opt.exact_tolerance >= 0) || !std::isfinite(opt.exact_tolerance))
    throw ConfigError("--exact-tolerance " + format_number(opt.exact_tolerance) + ": a relative tolerance is a number >= 0");
  const std::map<std::string, Results> base = load_side(opt.baseline, common), now = load_side(opt.now, common);
  const bool base_suite = !base.count(""), now_suite = !now.count("");
  if (base_suite != now_suite)
    throw ConfigError(shown_bytes((base_suite ? opt.baseline : opt.now).string()) + " is a suite's output and " +
                      shown_bytes((base_suite ? opt.now : opt.baseline).string()) +
                      " one experiment's; compare a suite with a suite, or name the experiment's folder inside it");
  // every tolerance names a metric the runs have
  std::set<std::string> metrics;
  for (const auto* side : {&base, &now})
    for (const auto& [k, r] : *side)
      for (const auto& c : r.summary["cells"])
        for (const auto& [m, v] : c["metrics"].items()) metrics.insert(m);
  for (const auto& [m, t] : tolerances)
    if (!metrics.count(m)) {
      std::string have;
      for (const auto& x : metrics) have += (have.empty() ? "" : ", ") + x;
      throw ConfigError("--tolerance " + m + "=…: the runs have no metric '" + m + "'" +
                        (did_you_mean(m, {metrics.begin(), metrics.end()}).empty()
                             ? ""
                             : " (did you mean '" + did_you_mean(m, {metrics.begin(), metrics.end()}) + "'?)") +
                        "; their metrics: " + have);
    }

  std::vector<ExperimentDiff> diffs;
  std::vector<std::string> only_base, only_new;
  for (const auto& [key, b] : base) {
    const auto it = now.find(key);
    if (it == now.end()) {
      only_base.push_back(key);
      continue;
    }
    diffs.push_back(compare(key, b, it->second, tolerances, opt.exact_tolerance));
  }
  for (const auto& [key, n] : now)
    if (!base.count(key)) only_new.push_back(key);
  // the same experiment, or told so
  std::string refused;
  for (const auto& d : diffs)
    if (!d.refused.empty() || !d.only_baseline.empty() || !d.only_new.empty()) {
      std::string why;
      for (std::size_t i = 0; i < d.refused.size() && i < 6; ++i) why += (why.empty() ? "" : "; ") + d.refused[i];
      if (!d.only_baseline.empty() || !d.only_new.empty())
        why += (why.empty() ? "" : "; ") + std::string("the grids' cells differ: ") +
               std::to_string(d.only_baseline.size()) + " in the baseline only, " + std::to_string(d.only_new.size()) +
               " in the new only";
      refused += "\n  " + (d.key.empty() ? d.name : d.key) + ": " + why;
    }
  if (!refused.empty() && !opt.allow_different)
    throw ConfigError("diff: " + shown_bytes(opt.baseline.string()) + " and " + shown_bytes(opt.now.string()) +
                      " are not runs of the same experiment:" + refused +
                      "\n  compare them anyway with --allow-different (the report lists what differs); nothing was written");

  fs::path suite_folder = fs::absolute(opt.now).lexically_normal();
  if (suite_folder.filename().empty()) suite_folder = suite_folder.parent_path();  // "out/suite/"
  const std::string name = base_suite ? suite_folder.filename().string() : diffs.front().name;
  const fs::path out = opt.out.empty() ? fs::path("out") / ("diff-" + (name.empty() ? std::string("suite") : name)) : opt.out;
  // the report replaces its folder as a whole: never one of the runs it compares, nor a folder around one
  for (const fs::path& side : {opt.baseline, opt.now}) {
    const fs::path a = fs::weakly_canonical(fs::absolute(out)), b = fs::weakly_canonical(fs::absolute(side));
    const auto [ia, ib] = std::mismatch(a.begin(), a.end(), b.begin(), b.end());
    if (ia == a.end() || ib == b.end())
      throw ConfigError("diff: --out " + shown_bytes(out.string()) + " would replace " +
                        (ia == a.end() && ib == b.end() ? "" : ia == a.end() ? "a folder holding " : "a folder inside ") +
                        shown_bytes(side.string()) +
                        ", which it compares; name another folder for the report (nothing was written)");
  }
  OutputGeneration generation(out, "diff " + name);
  const fs::path dir = generation.staging();
  int severity = 0;
  for (auto& d : diffs) {
    const Results& b = base.at(d.key);
    const Results& n = now.at(d.key);
    if (!d.key.empty()) fs::create_directories(dir / d.key);
    draw_overlays(d, b, n, dir, d.key.empty() ? "" : d.key + "/");
    severity = std::max(severity, d.severity);
  }
  if (!only_base.empty() || !only_new.empty()) severity = std::max(severity, diff_changed);

  // diff.json, index.html and summary.md
  nlohmann::json j = {{"baseline", shown_bytes(opt.baseline.string())},
                      {"new", shown_bytes(opt.now.string())},
                      {"exit_code", severity},
                      {"exact_tolerance", opt.exact_tolerance},
                      {"tolerances", tolerances},
                      {"experiments_only_in_baseline", only_base},
                      {"experiments_only_in_new", only_new}};
  j["experiments"] = nlohmann::json::array();
  for (const auto& d : diffs) {
    nlohmann::json e = {{"name", d.name},      {"folder", d.key},       {"not_the_same", d.refused},
                        {"settings_differ", d.settings}, {"significant", d.significant}, {"beyond_tolerance", d.beyond},
                        {"claims_changed", d.claims}, {"status_changed", d.statuses},
                        {"cells_only_in_baseline", d.only_baseline}, {"cells_only_in_new", d.only_new},
                        {"overlays", d.overlays}, {"exit_code", d.severity}};
    e["changes"] = nlohmann::json::array();
    for (const auto& c : d.changes) e["changes"].push_back(change_json(c));
    j["experiments"].push_back(std::move(e));
  }
  write_file_atomically(dir / "diff.json", j.dump(2) + "\n");

  const std::string verdict = severity == 0            ? "no significant change"
                              : severity == diff_changed ? "significant changes within the tolerances"
                                                         : "a claim flipped, a tolerance is exceeded, or a cell became "
                                                           "unstable or failed";
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>diff " << esc(name)
    << " — delaylab</title>\n<style>body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1250px;margin:2em "
       "auto;padding:0 1em;color:#222}table{border-collapse:collapse;display:block;overflow-x:auto}td,th{border:1px "
       "solid #ccc;padding:.3em .6em;text-align:left;vertical-align:top}th{background:#f3f3f3}.pass{color:#0a6b2e;"
       "font-weight:bold}.fail{color:#b00020;font-weight:bold}.deviation{color:#a05a00;font-weight:bold}img{max-width:"
       "100%;border:1px solid #ddd}section{margin-top:2em;border-top:2px solid #bbb}.n{white-space:nowrap}</style>"
       "</head><body>\n<h1>diff: " << esc(name) << "</h1>\n<p><b>" << esc(verdict) << "</b> (exit code " << severity
    << "). A Monte Carlo change is significant beyond the half-width of its 95% interval, √(ci95² + ci95²); an exact "
       "one beyond a relative "
    << format_number(opt.exact_tolerance) << ". Overlays: baseline dashed, new solid.</p>\n";
  for (const auto* side : {&only_base, &only_new})
    if (!side->empty()) {
      h << "<p>Experiments in the " << (side == &only_base ? "baseline" : "new run") << " only: ";
      for (std::size_t i = 0; i < side->size(); ++i) h << (i ? ", " : "") << esc((*side)[i]);
      h << "</p>\n";
    }
  for (const auto& d : diffs) html_section(h, d, base.at(d.key), now.at(d.key));
  h << "<p>Machine-readable: <a href=\"diff.json\">diff.json</a></p></body></html>\n";
  write_file_atomically(dir / "index.html", h.str());

  std::ostringstream md;
  md << "## " << (severity == 0 ? "✅" : severity == diff_changed ? "⚠️" : "❌") << " delaylab diff " << name << ": "
     << verdict << "\n\n| experiment | significant | beyond tolerance | claims flipped | cells changed status |\n"
     << "|---|---|---|---|---|\n";
  for (const auto& d : diffs) {
    std::size_t flipped = 0;
    for (const auto& c : d.claims) flipped += !c["baseline"].is_null() && !c["new"].is_null();
    md << "| " << d.name << " | " << d.significant << " | " << d.beyond << " | " << flipped << " | "
       << d.statuses.size() << " |\n";
  }
  md << '\n';
  for (const auto& d : diffs)
    for (const auto& png : d.overlays) md << "![" << png << "](" << png << ")\n";
  md << "\nFull report: [index.html](index.html); data: [diff.json](diff.json).\n";
  write_file_atomically(dir / "summary.md", md.str());
  generation.commit();
  outputs_committed();

  if (!opt.quiet) {
    for (const auto& d : diffs) {
      std::cout << "diff " << d.name << ": " << d.significant << " significant change(s) of " << d.changes.size()
                << " compared, " << d.beyond << " beyond a tolerance, " << d.claims.size() << " claim(s) changed, "
                << d.statuses.size() << " cell(s) changed status\n";
      for (const auto& c : d.claims)
        std::cout << "  claim " << c["name"].get<std::string>() << ": " << verdict_of(c["baseline"]) << " → "
                  << verdict_of(c["new"]) << '\n';
      for (const auto& s : d.statuses)
        std::cout << "  cell " << s["cell"] << " " << s["axes"].dump() << ": " << s["baseline"].get<std::string>()
                  << " → " << s["new"].get<std::string>() << '\n';
      std::size_t shown = 0;
      for (const auto& c : d.changes) {
        if (!c.significant || ++shown > 5) break;
        std::cout << "  " << c.metric << " in cell " << c.cell << " " << c.axes.dump() << ": "
                  << format_number(c.baseline) << " → " << format_number(c.now) << " (" << percent(c.relative)
                  << (c.exact ? ", exact" : (c.paired ? ", paired ± " : ", ± ") + format_number(c.interval, 3)) << ")"
                  << (c.beyond ? " beyond its tolerance" : "") << '\n';
      }
      if (!d.refused.empty())
        for (const auto& r : d.refused) std::cout << "  differs (--allow-different): " << r << '\n';
    }
    for (const auto& k : only_base) std::cout << "  experiment " << k << ": in the baseline only\n";
    for (const auto& k : only_new) std::cout << "  experiment " << k << ": in the new run only\n";
    std::cout << "diff: " << verdict << " -> " << (out / "index.html").string() << '\n';
  }
  return severity;
}

}  // namespace delaylab::cli
