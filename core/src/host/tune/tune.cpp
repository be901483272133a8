#include "tune.hpp"

#include "document.hpp"
#include "exact.hpp"
#include "expect.hpp"
#include "metrics.hpp"
#include "runner.hpp"

#include <delaylab/errors.hpp>

#include <nlopt.hpp>
#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <exception>
#include <map>
#include <memory>
#include <numeric>
#include <sstream>

namespace delaylab {

// The parsed document of an ExperimentDocument (config.hpp names this the
// one reader outside config.cpp and grid.cpp that needs it).
struct TuneAccess {
  static const ExperimentDocument::Impl& impl(const ExperimentDocument& d) { return *d.impl_; }
  static ExperimentDocument::Impl& impl(ExperimentDocument& d) { return *d.impl_; }
};

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();
constexpr double inf = std::numeric_limits<double>::infinity();

std::string number(double v) {
  if (std::isnan(v)) return "none";
  if (std::isinf(v)) return v > 0 ? "∞" : "−∞";
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

bool is_exact(const std::string& m) { return m.rfind("exact_", 0) == 0; }
bool is_expected(const std::string& m) { return m.rfind("expected_", 0) == 0; }

const std::vector<std::string> tune_keys = {"vary",        "minimize", "subject_to", "pareto",          "pareto_bounds",
                                            "grid_points", "starts",   "tolerance",  "max_evaluations", "fresh_seeds",
                                            "compare"};

}  // namespace

const PluginSpec* tune_knob_applies(const Experiment& e, const std::string& path) {
  const std::size_t dot = path.rfind('.');
  const std::string section = path.substr(0, dot), key = path.substr(dot + 1);
  std::vector<const PluginSpec*> plugins = {&e.plant, &e.predictor, &e.controller};
  for (const auto& d : e.disturbances) plugins.push_back(&d);
  for (const PluginSpec* p : plugins)
    if (p->section == section) return p->entry && p->entry->param(key) != nullptr ? nullptr : p;
  return nullptr;
}

long tune_grid_points(const TuneSpec& spec, std::size_t knobs) {
  if (spec.grid_points) return spec.grid_points;
  return knobs <= 1 ? 21 : knobs == 2 ? 11 : knobs == 3 ? 6 : knobs == 4 ? 4 : 3;
}

bool tune_knob_selects(const TuneKnob& knob, const nlohmann::json& coords) {
  for (auto it = knob.where.begin(); it != knob.where.end(); ++it) {
    if (!coords.contains(it.key())) return false;
    const nlohmann::json& have = coords[it.key()];
    bool any = false;
    if (it->is_array())
      for (const auto& v : *it) any = any || same_coordinate(have, v);
    else
      any = same_coordinate(have, *it);
    if (!any) return false;
  }
  return true;
}

bool TuneSpec::needs_expected() const {
  if (is_expected(minimize)) return true;
  for (const auto& c : constraints)
    if (is_expected(c.metric)) return true;
  return is_expected(pareto);
}

bool TuneSpec::needs_runs() const {
  auto runs = [](const std::string& m) { return !m.empty() && !is_exact(m) && !is_expected(m); };
  if (runs(minimize) || runs(pareto)) return true;
  for (const auto& c : constraints)
    if (runs(c.metric)) return true;
  return false;
}

std::optional<TuneSpec> parse_tune(const ExperimentDocument& document) {
  const ExperimentDocument::Impl& doc = TuneAccess::impl(document);
  const toml::node* node = doc.root.get("tune");
  if (!node) return std::nullopt;
  const toml::table* t = node->as_table();
  auto fail = [&](const std::string& key, const toml::node* n, const std::string& msg) -> void {
    const std::string path = key.empty() ? "tune" : "tune." + key;
    throw ConfigError(origin_of(doc, path, n) + ": " + path + ": " + msg);
  };
  if (!t) fail("", node, "expected a [tune] table (vary, minimize, subject_to, …; docs/tuning.md)");
  TuneSpec spec;
  spec.at = origin_of(doc, "tune", node);
  spec.file = doc.display;
  for (auto&& [k, v] : *t) {
    const std::string key(k.str());
    if (std::find(tune_keys.begin(), tune_keys.end(), key) != tune_keys.end()) continue;
    const std::string near = did_you_mean(key, tune_keys);
    std::string valid;
    for (const auto& name : tune_keys) valid += (valid.empty() ? "" : ", ") + name;
    fail(key, &v, "unknown key" + (near.empty() ? "" : "; did you mean '" + near + "'?") + " (valid: " + valid + ")");
  }
  const std::vector<std::string>& metrics = expectation_metrics();
  auto metric = [&](const std::string& key, const toml::node* n, const std::string& name) {
    if (std::find(metrics.begin(), metrics.end(), name) != metrics.end()) return;
    const std::string near = did_you_mean(name, metrics);
    fail(key, n, "'" + name + "' is no metric" + (near.empty() ? "" : "; did you mean '" + near + "'?") +
                     " (valid: the Monte Carlo metrics var_e, iae, ise, …, the exact ones exact_var_e, exact_ms, "
                     "exact_ise_load, …, and expected_var_e, …: docs/exact-analysis.md)");
  };
  auto number_of = [&](const std::string& key, const toml::node* n) {
    if (!n || !n->is_number() || !std::isfinite(n->value<double>().value_or(nan))) fail(key, n, "expected a finite number");
    return n->value<double>().value_or(0.0);
  };
  auto integer_of = [&](const std::string& key, long lo, long hi) -> std::optional<long> {
    const toml::node* n = t->get(key);
    if (!n) return std::nullopt;
    if (!n->is_integer() || n->value_exact<std::int64_t>().value_or(lo - 1) < lo || n->value_exact<std::int64_t>().value_or(lo) > hi)
      fail(key, n, "expected a whole number in " + std::to_string(lo) + " … " + std::to_string(hi));
    return static_cast<long>(n->value_exact<std::int64_t>().value_or(lo));
  };

  // vary
  const toml::node* vary = t->get("vary");
  if (!vary || !vary->is_table() || vary->as_table()->empty())
    fail("vary", vary ? vary : node,
         "expected a table of the knobs to vary, each a parameter path with its range: vary = { \"controller.kp\" = "
         "[-5.0, -0.1], \"predictor.rw_over_rv\" = { min = 1e-6, max = 1e2, log = true } }");
  for (auto&& [k, v] : *vary->as_table()) {
    TuneKnob knob;
    knob.path = std::string(k.str());
    const std::string key = "vary.\"" + knob.path + "\"";
    knob.at = origin_of(doc, "tune." + key, &v);
    if (knob.path.find('.') == std::string::npos)
      fail(key, &v, "a knob is a parameter's path, section.key (e.g. \"controller.kp\")");
    const std::string form = "expected [min, max] or { min = …, max = …, log = true }";
    if (const toml::array* a = v.as_array()) {
      if (a->size() != 2) fail(key, &v, form);
      knob.min = number_of(key, a->get(0));
      knob.max = number_of(key, a->get(1));
    } else if (const toml::table* r = v.as_table()) {
      for (auto&& [rk, rv] : *r)
        if (rk.str() != "min" && rk.str() != "max" && rk.str() != "log" && rk.str() != "where")
          fail(key + "." + std::string(rk.str()), &rv, "unknown key (valid: min, max, log, where)");
      if (const toml::node* w = r->get("where")) {
        if (!w->is_table())
          fail(key + ".where", w, "expected the coordinates of the cells the knob is varied in, e.g. { controller = \"PID\" }");
        knob.where = toml_to_json(*w);
      }
      knob.min = number_of(key + ".min", r->get("min"));
      knob.max = number_of(key + ".max", r->get("max"));
      if (const toml::node* l = r->get("log")) {
        if (!l->is_boolean()) fail(key + ".log", l, "expected true or false");
        knob.log = l->value<bool>().value_or(false);
      }
    } else {
      fail(key, &v, form);
    }
    if (!(knob.min < knob.max)) fail(key, &v, "min must be below max, got [" + number(knob.min) + ", " + number(knob.max) + "]");
    if (knob.log && !(knob.min > 0.0))
      fail(key, &v, "a log knob needs min > 0 (its logarithm is searched), got " + number(knob.min));
    spec.knobs.push_back(knob);
  }

  // minimize
  const toml::node* minimize = t->get("minimize");
  if (!minimize || !minimize->is_string())
    fail("minimize", minimize ? minimize : node, "expected the metric to minimise, e.g. minimize = \"exact_var_e\"");
  spec.minimize = minimize->as_string()->get();
  metric("minimize", minimize, spec.minimize);

  // subject_to
  if (const toml::node* s = t->get("subject_to")) {
    // one constraint may be written alone (what --set tune.subject_to="…" gives)
    toml::array one;
    if (s->is_string()) one.push_back(*s->as_string());
    const toml::array* a = s->is_string() ? &one : s->as_array();
    if (!a) fail("subject_to", s, "expected a list of constraints, e.g. [\"exact_ms <= 1.4\"], or one of them");
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::node* c = s->is_string() ? s : a->get(i);
      const std::string key = s->is_string() ? "subject_to" : "subject_to[" + std::to_string(i) + "]";
      const std::string form = "expected \"METRIC <= BOUND\" or \"METRIC >= BOUND\", e.g. \"exact_ms <= 1.4\"";
      if (!c->is_string()) fail(key, c, form);
      TuneConstraint con;
      con.text = c->as_string()->get();
      con.at = origin_of(doc, "tune." + key, c);
      std::istringstream in(con.text);
      std::string op, bound, rest;
      in >> con.metric >> op >> bound >> rest;
      if (con.metric.empty() || bound.empty() || !rest.empty()) fail(key, c, form + ", got \"" + con.text + "\"");
      if (op == "<=" || op == "<") con.upper = true;
      else if (op == ">=" || op == ">") con.upper = false;
      else fail(key, c, "'" + op + "' is no comparison (valid: <=, >=); " + form);
      metric(key, c, con.metric);
      try {
        std::size_t used = 0;
        con.bound = std::stod(bound, &used);
        if (used != bound.size() || !std::isfinite(con.bound)) throw std::invalid_argument(bound);
      } catch (const std::exception&) {
        fail(key, c, "the bound '" + bound + "' is no finite number; " + form);
      }
      spec.constraints.push_back(con);
    }
  }

  // pareto
  if (const toml::node* p = t->get("pareto")) {
    if (!p->is_string()) fail("pareto", p, "expected the metric whose bound the trade-off curve varies, e.g. \"exact_ms\"");
    spec.pareto = p->as_string()->get();
    metric("pareto", p, spec.pareto);
    if (spec.pareto == spec.minimize) fail("pareto", p, "the trade-off is between the criterion and another metric");
    const toml::node* b = t->get("pareto_bounds");
    std::array<double, 2> range{1.1, 2.0};
    long count = 10;
    if (b) {
      const toml::array* a = b->as_array();
      if (!a || a->size() != 3 || !a->get(2)->is_integer())
        fail("pareto_bounds", b, "expected [from, to, count], count a whole number ≥ 2");
      range = {number_of("pareto_bounds", a->get(0)), number_of("pareto_bounds", a->get(1))};
      count = static_cast<long>(a->get(2)->value_exact<std::int64_t>().value_or(0));
      if (count < 2 || count > 1000) fail("pareto_bounds", b, "count must be 2 … 1000");
    } else if (spec.pareto != "exact_ms" && spec.pareto != "exact_mt") {
      fail("pareto", p, "give the bounds on " + spec.pareto + " the curve runs over: pareto_bounds = [from, to, count]");
    }
    for (long i = 0; i < count; ++i)
      spec.pareto_bounds.push_back(range[0] + (range[1] - range[0]) * static_cast<double>(i) / static_cast<double>(count - 1));
  } else if (const toml::node* b = t->get("pareto_bounds")) {
    fail("pareto_bounds", b, "needs pareto = \"METRIC\"");
  }

  if (const toml::node* c = t->get("compare")) {
    const toml::table* ct = c->as_table();
    const std::string form = "expected { axis = \"predictor\", reference = \"PI\", along = \"plant.theta\" }: the "
                             "choice axis, the choice every other is divided by, and the axis of the figure";
    if (!ct) fail("compare", c, form);
    for (auto&& [ck, cv] : *ct) {
      if (ck.str() != "axis" && ck.str() != "reference" && ck.str() != "along")
        fail("compare." + std::string(ck.str()), &cv, "unknown key (valid: axis, reference, along)");
      if (!cv.is_string()) fail("compare." + std::string(ck.str()), &cv, "expected a string; " + form);
    }
    if (!ct->get("axis") || !ct->get("reference") || !ct->get("along")) fail("compare", c, form);
    spec.compare_axis = ct->get("axis")->as_string()->get();
    spec.compare_reference = ct->get("reference")->as_string()->get();
    spec.compare_along = ct->get("along")->as_string()->get();
  }
  if (auto v = integer_of("grid_points", 2, 1000)) spec.grid_points = *v;
  if (auto v = integer_of("starts", 1, 100)) spec.starts = *v;
  if (auto v = integer_of("max_evaluations", 10, 1000000)) spec.max_evaluations = *v;
  if (auto v = integer_of("fresh_seeds", 0, 1000)) spec.fresh_seeds = *v;
  if (const toml::node* n = t->get("tolerance")) {
    spec.tolerance = number_of("tolerance", n);
    if (!(spec.tolerance >= 1e-12 && spec.tolerance <= 0.1)) fail("tolerance", n, "expected a number in 1e-12 … 0.1");
  }
  // the starting grid, at most 10^6 candidates (by default 21 … 243: tune_grid_points)
  const std::size_t n = spec.knobs.size();
  std::uint64_t cells = 1;
  const long per = tune_grid_points(spec, n);
  for (std::size_t i = 0; i < n && cells <= 1000000; ++i) cells *= static_cast<std::uint64_t>(per);
  if (cells > 1000000 && spec.grid_points)
    fail("grid_points", t->get("grid_points"),
         "the starting grid would have more than 10^6 candidates (" + std::to_string(per) + " per knob, " +
             std::to_string(n) + " knobs); lower grid_points");
  return spec;
}

namespace {

// What the search needs of each metric: where its value comes from.
struct MetricSource {
  std::string name;
  bool runs = false;      // a Monte Carlo metric: the mean over the replicates
  std::size_t index = 0;  // in exact_metric_names()
};

MetricSource source_of(const std::string& name) {
  MetricSource s{name, !is_exact(name) && !is_expected(name), 0};
  if (!s.runs) {
    const auto& names = exact_metric_names();
    s.index = static_cast<std::size_t>(std::find(names.begin(), names.end(), name) - names.begin());
  }
  return s;
}

// One candidate's raw figures: every metric the spec names.
struct Point {
  std::vector<double> values;   // the knobs', in their own units
  double criterion = nan, criterion_ci95 = nan;
  std::vector<double> metrics;  // per Evaluator::metrics_
  bool stable = false;
  double spectral_radius = nan;  // NaN: not linear
};

// The cell's experiment as a function of its knobs.
class Evaluator {
 public:
  Evaluator(const GridCell& cell, const TuneSpec& spec, const PluginRegistry& registry)
      : cell_(cell), spec_(spec), registry_(registry), doc_(cell.document()) {
    TuneAccess::impl(doc_).root.erase("tune");
    const Experiment base = doc_.resolve(registry_);
    seed_ = base.seed;
    for (std::size_t k = 0; k < spec.knobs.size(); ++k)
      if (declared(base, spec.knobs[k].path) && tune_knob_selects(spec.knobs[k], cell.coords)) knobs_.push_back(k);
    criterion_ = source_of(spec.minimize);
    for (const auto& c : spec.constraints) add_metric(c.metric);
    if (!spec.pareto.empty()) add_metric(spec.pareto);
    depth_ = spec.needs_expected() ? ExactDepth::expected : ExactDepth::exact;
    runs_ = spec.needs_runs();
  }

  const std::vector<std::size_t>& knobs() const { return knobs_; }
  std::size_t metric_index(const std::string& name) const {
    for (std::size_t i = 0; i < metrics_.size(); ++i)
      if (metrics_[i].name == name) return i;
    return metrics_.size();
  }

  // The knob values of a point u of the unit box.
  std::vector<double> values_at(const std::vector<double>& u) const {
    std::vector<double> v(u.size());
    for (std::size_t i = 0; i < u.size(); ++i) {
      const TuneKnob& k = spec_.knobs[knobs_[i]];
      const double x = std::clamp(u[i], 0.0, 1.0);
      v[i] = k.log ? std::pow(10.0, std::log10(k.min) + x * (std::log10(k.max) - std::log10(k.min)))
                   : k.min + x * (k.max - k.min);
      v[i] = std::clamp(v[i], k.min, k.max);  // the ends exactly
      if (x == 0.0) v[i] = k.min;
      if (x == 1.0) v[i] = k.max;
    }
    return v;
  }

  // Cached by u: the grid's points come back as the starts of the local
  // searches, and each trade-off bound starts from the same grid.
  const Point& at(const std::vector<double>& u, std::uint64_t seed_offset = 0) {
    const auto key = std::make_pair(u, seed_offset);
    if (auto it = cache_.find(key); it != cache_.end()) return it->second;
    return cache_.emplace(key, evaluate(values_at(u), seed_offset)).first->second;
  }

 private:
  static bool declared(const Experiment& e, const std::string& path) { return tune_knob_applies(e, path) == nullptr; }

  void add_metric(const std::string& name) {
    if (metric_index(name) == metrics_.size()) metrics_.push_back(source_of(name));
  }

  std::string describe(const std::vector<double>& values) const {
    std::string s;
    for (std::size_t i = 0; i < values.size(); ++i) {
      char b[48];
      std::snprintf(b, sizeof b, "%.10g", values[i]);
      s += (s.empty() ? "" : ", ") + spec_.knobs[knobs_[i]].path + " = " + b;
    }
    return s;
  }

  Point evaluate(const std::vector<double>& values, std::uint64_t seed_offset) {
    Point p;
    p.values = values;
    for (std::size_t i = 0; i < values.size(); ++i)
      doc_.set_value(spec_.knobs[knobs_[i]].path, ParamValue(values[i]),
                     spec_.knobs[knobs_[i]].at + ": tune.vary \"" + spec_.knobs[knobs_[i]].path + "\"");
    std::optional<Experiment> e;
    try {
      e.emplace(doc_.resolve(registry_));
    } catch (const ConfigError& ex) {
      throw ConfigError(spec_.at + ": tune: the candidate " + describe(values) + " cannot be built: " + ex.what() +
                        "; narrow tune.vary to the values the parameter accepts");
    }
    e->seed += seed_offset;
    const ExactAnalysis a = analyze_exactly(*e, metrics_need_exact() ? depth_ : ExactDepth::stability);
    if (!a.linear() && metrics_need_exact()) {
      std::string why;
      for (const auto& w : a.not_linear) why += (why.empty() ? "" : "; ") + w;
      throw ConfigError(spec_.at + ": tune: exact metrics need a linear loop, and this cell's is not (" + why +
                        "); minimise or constrain a Monte Carlo metric (var_e, iae, …) instead");
    }
    std::vector<double> exact;
    if (a.linear()) {
      p.spectral_radius = a.spectral_radius;
      p.stable = a.stable;
      exact = exact_metric_values(a);
    } else {
      p.stable = true;  // until a run fails
    }
    std::map<std::string, Aggregate> mc;
    if (runs_ && p.stable) {
      GridCell one(0, cell_.coords, doc_);
      std::vector<ResolvedCell> cells(1);
      cells[0].cell = &one;
      cells[0].experiment = std::make_unique<Experiment>(*e);
      cells[0].engine = std::make_unique<Engine>(*cells[0].experiment);
      RunnerOptions options;
      options.jobs = 1;  // the cells are tuned in parallel; each candidate's runs on its cell's thread
      options.keep_runs = false;
      const GridResult result = run_grid(cells, e->replicates, options);
      if (result.failures() > 0) p.stable = false;
      mc = aggregate(result, 1).front();
    }
    auto value = [&](const MetricSource& s, double* ci) {
      if (!s.runs) return s.index < exact.size() ? exact[s.index] : nan;
      auto it = mc.find(s.name);
      if (it == mc.end() || it->second.n == 0) return nan;
      if (ci) *ci = it->second.ci95;
      return it->second.mean;
    };
    p.criterion = value(criterion_, &p.criterion_ci95);
    for (const auto& m : metrics_) p.metrics.push_back(value(m, nullptr));
    return p;
  }

  bool metrics_need_exact() const {
    if (!criterion_.runs) return true;
    for (const auto& m : metrics_)
      if (!m.runs) return true;
    return false;
  }

  const GridCell& cell_;
  const TuneSpec& spec_;
  const PluginRegistry& registry_;
  ExperimentDocument doc_;
  std::uint64_t seed_ = 1;
  std::vector<std::size_t> knobs_;
  MetricSource criterion_;
  std::vector<MetricSource> metrics_;
  ExactDepth depth_ = ExactDepth::exact;
  bool runs_ = false;
  std::map<std::pair<std::vector<double>, std::uint64_t>, Point> cache_;
};

// Each constraint's signed, relative excess (≤ 0: met): what COBYLA keeps ≤ 0.
double excess(const TuneConstraint& c, double m) {
  if (std::isnan(m)) return 1.0;
  const double v = c.upper ? m - c.bound : c.bound - m;
  return std::clamp(v / std::max(std::fabs(c.bound), 1e-12), -1e6, 1e6);
}

// One search of a cell's knobs under one list of constraints.
class Search {
 public:
  Search(Evaluator& ev, const TuneSpec& spec, std::vector<TuneConstraint> constraints,
         std::vector<TuneEvaluation>& history)
      : ev_(ev), spec_(spec), constraints_(std::move(constraints)), history_(history) {
    for (const auto& c : constraints_) index_.push_back(ev.metric_index(c.metric));
  }

  TuneResult run() {
    TuneResult r;
    const std::size_t n = ev_.knobs().size();
    const long m = grid_points_ = tune_grid_points(spec_, n);
    // the grid, in a fixed order (the first knob fastest)
    std::vector<std::vector<double>> grid;
    std::size_t total = 1;
    for (std::size_t i = 0; i < n; ++i) total *= static_cast<std::size_t>(m);
    for (std::size_t g = 0; g < total; ++g) {
      std::vector<double> u(n);
      std::size_t rest = g;
      for (std::size_t i = 0; i < n; ++i) {
        u[i] = static_cast<double>(rest % static_cast<std::size_t>(m)) / static_cast<double>(m - 1);
        rest /= static_cast<std::size_t>(m);
      }
      grid.push_back(u);
    }
    std::vector<TuneEvaluation> on_grid;
    for (const auto& u : grid) on_grid.push_back(record(u));
    r.grid_evaluations = grid.size();
    penalty_ = 1.0;
    for (const auto& e : on_grid)
      if (e.stable && std::isfinite(e.criterion)) penalty_ = std::max(penalty_, std::fabs(e.criterion));
    penalty_ = 10.0 * penalty_ + 1.0;

    // the starts: the best feasible grid points, none a grid neighbour of a better one
    std::vector<std::size_t> order(grid.size());
    std::iota(order.begin(), order.end(), 0);
    auto usable = [&](std::size_t g) { return on_grid[g].feasible() && std::isfinite(on_grid[g].criterion); };
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      if (usable(a) != usable(b)) return usable(a);
      return usable(a) && on_grid[a].criterion < on_grid[b].criterion;
    });
    std::vector<std::vector<double>> starts;
    const double step = 1.0 / static_cast<double>(m - 1);
    for (std::size_t g : order) {
      if (!usable(g) || static_cast<long>(starts.size()) >= spec_.starts) break;
      bool near = false;
      for (const auto& s : starts) {
        double d = 0.0;
        for (std::size_t i = 0; i < n; ++i) d = std::max(d, std::fabs(s[i] - grid[g][i]));
        near = near || d <= step * 1.0001;
      }
      if (!near) starts.push_back(grid[g]);
    }
    if (starts.empty()) {
      // no feasible grid point: reduce the violation first, from the least violating
      std::size_t from = 0;
      for (std::size_t g = 1; g < grid.size(); ++g)
        if (worse(on_grid[from], on_grid[g])) from = g;
      std::vector<double> u = grid[from];
      r.searches.push_back("feasibility: " + local(u, true));
      std::optional<std::size_t> feasible;
      for (std::size_t h = first_; h < history_.size(); ++h)
        if (history_[h].feasible() && std::isfinite(history_[h].criterion) &&
            (!feasible || history_[h].criterion < history_[*feasible].criterion))
          feasible = h;
      if (feasible) starts.push_back(units_[*feasible - first_]);
    }
    // COBYLA's linear models can stall where a constraint is a maximum over
    // frequency (Ms switches peaks) and stop short: each search is restarted
    // from where it ended, with a fresh simplex, while that still improves
    // the criterion (at most 5 times)
    for (auto u : starts) {
      std::string how = local(u, false);
      for (int restart = 0; restart < 5; ++restart) {
        const double before = best_criterion();
        const std::string again = local(u, false);
        if (!(best_criterion() < before - 1e-9 * std::fabs(before))) break;
        how = again + " after " + std::to_string(restart + 1) + " restart(s)";
      }
      r.searches.push_back(how);
    }

    // the best feasible candidate of all, the first of equals
    std::optional<std::size_t> best;
    for (std::size_t h = first_; h < history_.size(); ++h)
      if (history_[h].feasible() && std::isfinite(history_[h].criterion) &&
          (!best || history_[h].criterion < history_[*best].criterion))
        best = h;
    r.feasible = best.has_value();
    if (best) {
      r.best = history_[*best];
      const std::vector<double>& u = units_[*best - first_];
      for (std::size_t i = 0; i < n; ++i)
        r.at_bound.push_back(u[i] <= 10 * spec_.tolerance ? -1 : u[i] >= 1 - 10 * spec_.tolerance ? 1 : 0);
      for (std::size_t c = 0; c < constraints_.size(); ++c)
        r.active.push_back(std::fabs(excess(constraints_[c], r.best.constrained[c])) <= 1e-3);
    } else {
      std::size_t least = first_;
      for (std::size_t h = first_ + 1; h < history_.size(); ++h)
        if (worse(history_[least], history_[h])) least = h;
      r.best = history_[least];
      r.infeasible = infeasibility(r.best);
      r.active.assign(constraints_.size(), 0);
      r.at_bound.assign(n, 0);
    }
    return r;
  }

 private:
  // the least criterion of this search's feasible candidates so far (∞: none)
  double best_criterion() const {
    double b = inf;
    for (std::size_t h = first_; h < history_.size(); ++h)
      if (history_[h].feasible() && std::isfinite(history_[h].criterion)) b = std::min(b, history_[h].criterion);
    return b;
  }

  // a is worse than b: unstable, or more violation (the first of equals kept)
  static bool worse(const TuneEvaluation& a, const TuneEvaluation& b) {
    if (a.stable != b.stable) return b.stable;
    return b.violation < a.violation;
  }

  TuneEvaluation record(const std::vector<double>& u) {
    const Point& p = ev_.at(u);
    TuneEvaluation e;
    e.values = p.values;
    e.criterion = p.criterion;
    e.criterion_ci95 = p.criterion_ci95;
    e.stable = p.stable;
    e.violation = p.stable ? 0.0 : inf;
    for (std::size_t c = 0; c < constraints_.size(); ++c) {
      const double v = index_[c] < p.metrics.size() ? p.metrics[index_[c]] : nan;
      e.constrained.push_back(v);
      if (p.stable) e.violation += std::max(0.0, excess(constraints_[c], v));
    }
    if (first_ == npos) first_ = history_.size();
    history_.push_back(e);
    units_.push_back(u);
    return e;
  }

  // COBYLA from u; `feasibility`: minimise the violation instead of the criterion
  std::string local(std::vector<double>& u, bool feasibility) {
    const unsigned n = static_cast<unsigned>(u.size());
    nlopt::opt opt(nlopt::LN_COBYLA, n);
    opt.set_lower_bounds(std::vector<double>(n, 0.0));
    opt.set_upper_bounds(std::vector<double>(n, 1.0));
    opt.set_xtol_abs(spec_.tolerance);
    opt.set_maxeval(static_cast<int>(spec_.max_evaluations));
    opt.set_initial_step(0.5 / static_cast<double>(grid_points_ - 1));
    struct Call {
      Search* search;
      std::size_t constraint;  // constraints_.size(): stability
      bool feasibility;
    };
    std::vector<Call> calls;
    calls.push_back({this, 0, feasibility});
    for (std::size_t c = 0; c <= constraints_.size(); ++c) calls.push_back({this, c, feasibility});
    auto objective = [](unsigned k, const double* x, double*, void* data) -> double {
      auto* call = static_cast<Call*>(data);
      return call->search->guarded([&] {
        const TuneEvaluation e = call->search->point(std::vector<double>(x, x + k));
        if (call->feasibility) return e.stable ? e.violation : 1e6;
        return e.stable && std::isfinite(e.criterion) ? e.criterion : call->search->penalty_;
      });
    };
    auto constraint = [](unsigned k, const double* x, double*, void* data) -> double {
      auto* call = static_cast<Call*>(data);
      return call->search->guarded([&] {
        const std::vector<double> u(x, x + k);
        const Point& p = call->search->ev_.at(u);
        if (call->constraint == call->search->constraints_.size())  // stability: ρ < 1
          return std::isnan(p.spectral_radius) ? (p.stable ? -1.0 : 1.0) : p.spectral_radius - (1.0 - 1e-9);
        if (!p.stable) return 1.0;
        const std::size_t i = call->search->index_[call->constraint];
        return excess(call->search->constraints_[call->constraint], p.metrics[i]);
      });
    };
    opt.set_min_objective(objective, &calls[0]);
    if (!feasibility) {
      for (std::size_t c = 1; c < calls.size(); ++c) opt.add_inequality_constraint(constraint, &calls[c], 0.0);
    }
    double f = 0.0;
    std::string how;
    try {
      const nlopt::result res = opt.optimize(u, f);
      how = res == nlopt::XTOL_REACHED ? "converged (tolerance reached)"
            : res == nlopt::MAXEVAL_REACHED ? "stopped at max_evaluations"
            : res == nlopt::FTOL_REACHED ? "converged (criterion settled)"
                                         : "ended (NLopt result " + std::to_string(static_cast<int>(res)) + ")";
    } catch (const nlopt::roundoff_limited&) {
      how = "ended at the limit of rounding";
    } catch (const nlopt::forced_stop&) {
      if (error_) std::rethrow_exception(error_);
      how = "stopped";
    } catch (const std::exception& ex) {
      if (error_) std::rethrow_exception(error_);
      how = std::string("ended: ") + ex.what();
    }
    if (error_) std::rethrow_exception(error_);
    return how;
  }

  // The candidate at u, recorded once per visit (COBYLA asks the objective
  // and each constraint at the same point: the evaluator's cache answers).
  TuneEvaluation point(const std::vector<double>& u) { return record(u); }

  template <class F>
  double guarded(F&& f) {
    try {
      return f();
    } catch (...) {
      if (!error_) error_ = std::current_exception();
      throw nlopt::forced_stop();
    }
  }

  // What cannot be met: each constraint the least violating candidate
  // misses, and the best its metric reached over every stable candidate.
  std::string infeasibility(const TuneEvaluation& least) const {
    std::size_t stable = 0;
    for (std::size_t h = first_; h < history_.size(); ++h) stable += history_[h].stable;
    const std::size_t tried = history_.size() - first_;
    if (!least.stable)
      return "no candidate of the " + std::to_string(tried) + " tried gives a stable loop (" +
             (spec_.knobs.empty() ? std::string() : "widen or move tune.vary") + ")";
    std::string s;
    for (std::size_t c = 0; c < constraints_.size(); ++c) {
      if (excess(constraints_[c], least.constrained[c]) <= 0.0) continue;
      double reached = constraints_[c].upper ? inf : -inf;
      std::size_t where = first_;
      for (std::size_t h = first_; h < history_.size(); ++h) {
        const double v = history_[h].constrained[c];
        if (!history_[h].stable || std::isnan(v)) continue;
        if (constraints_[c].upper ? v < reached : v > reached) {
          reached = v;
          where = h;
        }
      }
      s += (s.empty() ? "" : "; ") + std::string("'") + constraints_[c].text + "' cannot be met: the " +
           (constraints_[c].upper ? "smallest " : "largest ") + constraints_[c].metric + " over the " +
           std::to_string(stable) + " stable candidates is " + number(reached);
      std::string at;
      for (std::size_t i = 0; i < history_[where].values.size(); ++i)
        at += (at.empty() ? "" : ", ") + spec_.knobs[ev_.knobs()[i]].path + " = " + number(history_[where].values[i]);
      s += " (at " + at + ")";
      if (constraints_[c].metric == "exact_ms" && constraints_[c].upper && constraints_[c].bound < 1.0)
        s += "; no loop has Ms below 1 (Bode's sensitivity integral: the mean of ln|S| over frequency is at least 0)";
    }
    return s.empty() ? "no candidate met every constraint at once" : s;
  }

  static constexpr std::size_t npos = static_cast<std::size_t>(-1);
  Evaluator& ev_;
  const TuneSpec& spec_;
  std::vector<TuneConstraint> constraints_;
  std::vector<std::size_t> index_;
  std::vector<TuneEvaluation>& history_;
  std::vector<std::vector<double>> units_;  // u of each of this search's records
  std::size_t first_ = npos;                // this search's first entry of history_
  double penalty_ = 1.0;
  long grid_points_ = 2;
  std::exception_ptr error_;
};

}  // namespace

TuneResult tune_cell(const GridCell& cell, const TuneSpec& spec, const PluginRegistry& registry) {
  Evaluator ev(cell, spec, registry);
  TuneResult r;
  std::vector<TuneEvaluation> history;
  if (!ev.knobs().empty()) {
    Search search(ev, spec, spec.constraints, history);
    r = search.run();
  }
  r.cell = cell.index;
  r.coords = cell.coords;
  r.knobs = ev.knobs();
  r.history = std::move(history);
  if (r.knobs.empty()) return r;  // the caller names the cell (it varies nothing)
  // a Monte Carlo criterion: how the optimum fares with streams it was not tuned on
  if (r.feasible && spec.needs_runs() && !source_of(spec.minimize).name.empty() && !is_exact(spec.minimize) &&
      !is_expected(spec.minimize)) {
    std::vector<double> u(r.knobs.size());
    for (std::size_t i = 0; i < u.size(); ++i) {
      const TuneKnob& k = spec.knobs[r.knobs[i]];
      u[i] = k.log ? (std::log10(r.best.values[i]) - std::log10(k.min)) / (std::log10(k.max) - std::log10(k.min))
                   : (r.best.values[i] - k.min) / (k.max - k.min);
    }
    for (long s = 1; s <= spec.fresh_seeds; ++s) r.fresh_criteria.push_back(ev.at(u, static_cast<std::uint64_t>(s)).criterion);
  }
  // the trade-off curve: the best criterion for each bound on the pareto metric
  for (double bound : spec.pareto_bounds) {
    std::vector<TuneConstraint> constraints;
    bool upper = true;
    for (const auto& c : spec.constraints) {
      if (c.metric == spec.pareto) upper = c.upper;
      else constraints.push_back(c);
    }
    TuneConstraint c;
    c.metric = spec.pareto;
    c.upper = upper;
    c.bound = bound;
    c.text = spec.pareto + (upper ? " <= " : " >= ") + number(bound);
    constraints.push_back(c);
    std::vector<TuneEvaluation> trace;
    Search search(ev, spec, constraints, trace);
    const TuneResult p = search.run();
    r.pareto.push_back({bound, p.feasible, p.best});
  }
  return r;
}

namespace {

// TOML text of a document's tree with every number as it reads (toml++
// writes a double with 17 digits: kp = -1.3600000000000001): the shortest
// text that reads back to the same double.
std::string toml_key(std::string_view k) {
  const bool bare = !k.empty() && std::all_of(k.begin(), k.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
  return bare ? std::string(k) : nlohmann::json(std::string(k)).dump();
}

std::string toml_value(const toml::node& n) {
  if (const auto* f = n.as_floating_point()) {
    const double v = f->get();
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    char b[64];
    const auto res = std::to_chars(b, b + sizeof b, v);
    std::string t(b, res.ptr);
    if (t.find_first_of(".eEn") == std::string::npos) t += ".0";
    return t;
  }
  if (const auto* a = n.as_array()) {
    std::string t = "[";
    for (std::size_t i = 0; i < a->size(); ++i) t += (i ? ", " : "") + toml_value(*a->get(i));
    return t + "]";
  }
  if (const auto* tbl = n.as_table()) {
    std::string t = "{ ";
    bool first = true;
    for (auto&& [k, v] : *tbl) {
      t += (first ? "" : ", ") + toml_key(k.str()) + " = " + toml_value(v);
      first = false;
    }
    return t + (first ? "}" : " }");
  }
  if (const auto* str = n.as_string()) return nlohmann::json(str->get()).dump();
  if (const auto* i = n.as_integer()) return std::to_string(i->get());
  if (const auto* b = n.as_boolean()) return b->get() ? "true" : "false";
  std::ostringstream out;  // dates and times, which no experiment file has
  out << toml::toml_formatter(n, toml::format_flags::none);
  return out.str();
}

std::string toml_text(const toml::table& root) {
  std::string out;
  auto section = [&](const std::string& header, const toml::table& t) {
    out += header + "\n";
    for (auto&& [k, v] : t) out += toml_key(k.str()) + " = " + toml_value(v) + "\n";
    out += "\n";
  };
  for (auto&& [k, v] : root) {
    if (const auto* t = v.as_table()) {
      section("[" + toml_key(k.str()) + "]", *t);
    } else if (const auto* a = v.as_array(); a && a->is_array_of_tables() && !a->empty()) {
      for (const auto& e : *a) section("[[" + toml_key(k.str()) + "]]", *e.as_table());
    } else {
      out = toml_key(k.str()) + " = " + toml_value(v) + "\n" + out;
    }
  }
  return out;
}

}  // namespace

std::string tuned_toml(const GridCell& cell, const TuneSpec& spec, const TuneResult& result, const std::string& name) {
  ExperimentDocument doc = cell.document();
  for (std::size_t i = 0; i < result.knobs.size(); ++i)
    doc.set_value(spec.knobs[result.knobs[i]].path, ParamValue(result.best.values[i]), "tune");
  doc.set_value("experiment.name", ParamValue(name), "tune");
  // an exact criterion is a column only of an exactly analysed run
  bool exact = is_exact(spec.minimize), expected = is_expected(spec.minimize);
  for (const auto& c : spec.constraints) {
    exact = exact || is_exact(c.metric);
    expected = expected || is_expected(c.metric);
  }
  toml::table& root = TuneAccess::impl(doc).root;
  root.erase("tune");
  const toml::node* method = root.at_path("experiment.method").node();
  const std::string given = method && method->is_string() ? method->as_string()->get() : "monte-carlo";
  const std::string needed = expected || (exact && spec.needs_runs()) ? "both" : exact ? "exact" : given;
  if (given != "both" && needed != given) doc.set_value("experiment.method", ParamValue(needed), "tune");
  std::ostringstream out;
  out << "# Written by `delaylab tune` from " << TuneAccess::impl(doc).display << ", cell " << result.cell << " "
      << result.coords.dump() << ":\n# " << spec.minimize << " = " << number(result.best.criterion) << " at";
  for (std::size_t i = 0; i < result.knobs.size(); ++i)
    out << (i ? "," : "") << " " << spec.knobs[result.knobs[i]].path << " = " << number(result.best.values[i]);
  out << ".\n# `delaylab run` on this file runs the tuned loop.\n\n";
  out << toml_text(root);
  return out.str();
}

nlohmann::json tune_spec_json(const TuneSpec& spec) {
  nlohmann::json knobs = nlohmann::json::array();
  for (const auto& k : spec.knobs) knobs.push_back({{"path", k.path}, {"min", k.min}, {"max", k.max}, {"log", k.log}});
  nlohmann::json constraints = nlohmann::json::array();
  for (const auto& c : spec.constraints) constraints.push_back(c.text);
  nlohmann::json j = {{"vary", knobs},
                      {"minimize", spec.minimize},
                      {"subject_to", constraints},
                      {"method", "COBYLA (NLopt) from the best feasible points of a coarse grid"},
                      {"grid_points", spec.grid_points ? nlohmann::json(spec.grid_points) : nlohmann::json("by the number of knobs a cell varies")},
                      {"starts", spec.starts},
                      {"tolerance", spec.tolerance},
                      {"max_evaluations", spec.max_evaluations}};
  if (!spec.pareto.empty()) j["pareto"] = {{"metric", spec.pareto}, {"bounds", spec.pareto_bounds}};
  return j;
}

namespace {
nlohmann::json finite(double v) {
  if (std::isnan(v)) return nullptr;
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}
}  // namespace

nlohmann::json tune_result_json(const TuneSpec& spec, const TuneResult& r) {
  nlohmann::json values = nlohmann::json::object(), bounds = nlohmann::json::object();
  for (std::size_t i = 0; i < r.knobs.size(); ++i) {
    const std::string& path = spec.knobs[r.knobs[i]].path;
    values[path] = finite(r.best.values[i]);
    if (i < r.at_bound.size() && r.at_bound[i] != 0) bounds[path] = r.at_bound[i] < 0 ? "lower" : "upper";
  }
  nlohmann::json constraints = nlohmann::json::array();
  for (std::size_t c = 0; c < spec.constraints.size(); ++c)
    constraints.push_back({{"constraint", spec.constraints[c].text},
                           {"value", finite(c < r.best.constrained.size() ? r.best.constrained[c] : nan)},
                           {"met", r.best.stable && excess(spec.constraints[c], r.best.constrained[c]) <= 0.0},
                           {"active", c < r.active.size() && r.active[c] != 0}});
  nlohmann::json history = nlohmann::json::array();
  for (const auto& h : r.history)
    history.push_back({{"values", h.values}, {"criterion", finite(h.criterion)}, {"feasible", h.feasible()}});
  nlohmann::json j = {{"cell", r.cell},
                      {"coords", r.coords},
                      {"status", r.feasible ? "optimum" : "infeasible"},
                      {"values", values},
                      {"criterion", {{"metric", spec.minimize}, {"value", finite(r.best.criterion)}}},
                      {"stable", r.best.stable},
                      {"constraints", constraints},
                      {"at_bound", bounds},
                      {"evaluations", r.history.size()},
                      {"grid_evaluations", r.grid_evaluations},
                      {"local_searches", r.searches},
                      {"history", history}};
  if (std::isfinite(r.best.criterion_ci95)) j["criterion"]["ci95"] = r.best.criterion_ci95;
  if (!r.infeasible.empty()) j["infeasible"] = r.infeasible;
  if (!r.fresh_criteria.empty()) {
    nlohmann::json fresh = nlohmann::json::array();
    for (double v : r.fresh_criteria) fresh.push_back(finite(v));
    j["criterion"]["fresh_seeds"] = fresh;
  }
  if (!r.pareto.empty()) {
    nlohmann::json curve = nlohmann::json::array();
    for (const auto& p : r.pareto) {
      nlohmann::json pv = nlohmann::json::object();
      for (std::size_t i = 0; i < r.knobs.size() && i < p.best.values.size(); ++i)
        pv[spec.knobs[r.knobs[i]].path] = finite(p.best.values[i]);
      curve.push_back({{"bound", p.bound},
                       {"feasible", p.feasible},
                       {"criterion", p.feasible ? finite(p.best.criterion) : nlohmann::json(nullptr)},
                       {spec.pareto, p.feasible ? finite(p.best.constrained.back()) : nlohmann::json(nullptr)},
                       {"values", pv}});
    }
    j["pareto"] = {{"metric", spec.pareto}, {"curve", curve}};
  }
  return j;
}

}  // namespace delaylab
