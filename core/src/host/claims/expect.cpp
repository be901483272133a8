#include "expect.hpp"

#include "human.hpp"

#include "analysis.hpp"
#include "document.hpp"
#include "exact.hpp"
#include "exact_cells.hpp"

#include "json_number.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

namespace delaylab {

namespace {

std::string fmt(double v) { return format_number(v); }

// "0.1181 ≈ 0.1058 within ±0.02", "0.1 < 0.12": the comparison as checked,
// its tolerance included.
std::string comparison(double l, const std::string& op, double r, double tol) {
  const std::string sign = op == "==" ? (tol > 0 ? "≈" : "=") : op == "!=" ? "≠" : op == "<=" ? "≤" : op == ">=" ? "≥" : op;
  const std::string within = tol <= 0 ? "" : op == "==" ? " within ±" + fmt(tol) : op == "!=" ? " by more than " + fmt(tol) : "";
  return fmt(l) + " " + sign + " " + fmt(r) + within;
}

// The method the document declares ("monte-carlo" when it does not).
std::string method_of(const ExperimentDocument::Impl& doc) {
  return doc.root["experiment"]["method"].value<std::string>().value_or("monte-carlo");
}

}  // namespace

const std::vector<std::string>& expectation_metrics() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n = metric_names();
    n.insert(n.end(), exact_metric_names().begin(), exact_metric_names().end());
    return n;
  }();
  return names;
}

std::vector<std::size_t> select_cells(const Grid& grid, const nlohmann::json& where) {
  std::vector<std::size_t> out;
  for (const auto& c : grid.cells) {
    bool ok = true;
    for (auto it = where.begin(); it != where.end() && ok; ++it) {
      ok = c.coords.contains(it.key());
      if (!ok) break;
      const nlohmann::json& coord = c.coords[it.key()];
      const nlohmann::json& want = it.value();
      // any of a list: { predictor = ["SP", "KFP"] }; a list-valued axis
      // ("model.a") matches a list as a whole, or any of a list of lists
      const bool any_of = want.is_array() && !(coord.is_array() && !(want.size() > 0 && want[0].is_array()));
      if (any_of)
        ok = std::any_of(want.begin(), want.end(), [&](const auto& v) { return same_coordinate(coord, v); });
      else
        ok = same_coordinate(coord, want);
    }
    if (ok) out.push_back(c.index);
  }
  return out;
}

std::vector<Expectation> parse_expectations(const ExperimentDocument& document, const Grid& grid) {
  const ExperimentDocument::Impl& doc = *document.impl_;
  std::vector<Expectation> out;
  const toml::node* node = doc.root.get("expect");
  if (!node) return out;
  const toml::array* arr = node->as_array();
  if (!arr || !arr->is_array_of_tables())
    throw ConfigError(origin_of(doc, "expect", node) + ": expect: expected [[expect]] entries");
  const std::vector<std::string> keys = {"name", "claim", "kind",      "left",      "op",    "right",   "value",
                                         "along", "trend", "tolerance", "deviation", "where", "quantity"};
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const toml::table& t = *(*arr)[i].as_table();
    const std::string path = "expect[" + std::to_string(i) + "]";
    const std::string at = origin_of(doc, path, &t);
    auto fail = [&](const std::string& key, const std::string& msg) -> void {
      throw ConfigError(at + ": " + path + (key.empty() ? "" : "." + key) + ": " + msg);
    };
    for (auto&& [k, v] : t) {
      const std::string key(k.str());
      if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
        const std::string near = did_you_mean(key, keys);
        throw ConfigError(origin_of(doc, path + "." + key, &v) + ": " + path + "." + key + ": unknown key" +
                          (near.empty() ? "" : "; did you mean '" + near + "'?"));
      }
    }
    // Each key of its type, and every number finite: a NaN value or tolerance
    // would make a claim that cannot hold (or always does), found only after the runs.
    auto text = [&](const toml::table& tbl, const std::string& key, const std::string& sub, std::string def) {
      const toml::node* n = tbl.get(key);
      if (!n) return def;
      if (!n->is_string()) fail(sub, "expected a string");
      return n->as_string()->get();
    };
    auto number = [&](const toml::table& tbl, const std::string& key, const std::string& sub) {
      const toml::node* n = tbl.get(key);
      if (!n->is_number() || !std::isfinite(n->value<double>().value_or(0.0))) fail(sub, "expected a finite number");
      return n->value<double>().value_or(0.0);
    };
    Expectation e;
    e.at = at;
    e.path = path;
    e.name = text(t, "name", "name", path);
    e.claim = text(t, "claim", "claim", "");
    e.deviation = text(t, "deviation", "deviation", "");
    if (t.contains("tolerance")) {
      e.tolerance = number(t, "tolerance", "tolerance");
      if (e.tolerance < 0) fail("tolerance", "expected a number ≥ 0");
    }
    e.kind = text(t, "kind", "kind", "compare");
    static const std::vector<std::string> kinds = {"compare", "monotonic", "analysis", "stable", "unstable"};
    if (std::find(kinds.begin(), kinds.end(), e.kind) == kinds.end())
      fail("kind", "'" + e.kind + "' is not a kind: expected \"compare\", \"monotonic\", \"analysis\", \"stable\" or \"unstable\"");
    const std::string default_reduce = e.kind == "monotonic" ? "each" : "single";
    auto selector = [&](const std::string& key) {
      Selector s;
      const toml::table* st = t[key].as_table();
      if (!st) fail(key, "expected { where = { axis = value, … }, metric = \"name\", reduce = \"single\" }");
      for (auto&& [k, v] : *st) {
        const std::string sk(k.str());
        if (sk != "where" && sk != "metric" && sk != "reduce" && sk != "abs" && sk != "factor")
          fail(key + "." + sk, "unknown key (valid: where, metric, reduce, abs, factor)");
      }
      s.metric = text(*st, "metric", key + ".metric", "");
      const auto& names = expectation_metrics();
      if (std::find(names.begin(), names.end(), s.metric) == names.end()) {
        std::string valid;
        for (const auto& m : names) valid += (valid.empty() ? "" : ", ") + m;
        const std::string near = did_you_mean(s.metric, names);
        fail(key + ".metric", "unknown metric '" + s.metric + "'" + (near.empty() ? "" : "; did you mean '" + near + "'?") +
                                  " (valid: " + valid + ")");
      }
      const bool exact = s.metric.starts_with("exact_"), expected = s.metric.starts_with("expected_");
      const std::string method = method_of(doc);
      if ((exact && method == "monte-carlo") || (expected && method != "both"))
        fail(key + ".metric", "'" + s.metric + "' comes from the exact analysis: it needs [experiment] method = " +
                                  (expected ? "\"both\"" : "\"exact\" or \"both\"") + " (the file has \"" + method + "\")");
      s.reduce = text(*st, "reduce", key + ".reduce", default_reduce);
      if (s.reduce != "single" && s.reduce != "min" && s.reduce != "max" && s.reduce != "mean" && s.reduce != "each")
        fail(key + ".reduce", "'" + s.reduce + "' is not one of single, min, max, mean, each");
      if (const toml::node* a = st->get("abs")) {
        if (!a->is_boolean()) fail(key + ".abs", "expected true or false");
        s.abs = a->as_boolean()->get();
      }
      if (st->contains("factor")) s.factor = number(*st, "factor", key + ".factor");
      if (const toml::node* w = st->get("where")) {
        if (!w->is_table()) fail(key + ".where", "expected a table of axis = value");
        s.where = toml_to_json(*w);
      }
      const auto cells = select_cells(grid, s.where);
      if (cells.empty()) fail(key + ".where", "matches no grid cell: " + s.where.dump());
      if (s.reduce == "single" && cells.size() != 1)
        fail(key + ".where", "matches " + std::to_string(cells.size()) + " cells; narrow it, or set reduce = \"min\", "
                             "\"max\", \"mean\" or \"each\"");
      return s;
    };
    auto op_and_value = [&] {
      e.op = text(t, "op", "op", "");
      static const std::vector<std::string> ops = {"<", "<=", ">", ">=", "==", "!="};
      if (std::find(ops.begin(), ops.end(), e.op) == ops.end()) fail("op", "expected one of <, <=, >, >=, ==, !=");
    };
    if (e.kind == "stable" || e.kind == "unstable") {  // the exact analysis's verdict on each cell
      for (const char* k : {"left", "right", "op", "value", "along", "trend", "quantity", "tolerance"})
        if (t.contains(k)) fail(k, "not a key of kind = \"" + e.kind + "\" (valid: name, claim, kind, where, deviation)");
      if (const toml::node* w = t.get("where")) {
        if (!w->is_table()) fail("where", "expected a table of axis = value");
        e.where = toml_to_json(*w);
      }
      if (select_cells(grid, e.where).empty()) fail("where", "matches no grid cell: " + e.where.dump());
      out.push_back(std::move(e));
      continue;
    }
    if (e.kind == "analysis") {
      if (const toml::node* w = t.get("where")) {
        if (!w->is_table()) fail("where", "expected a table of axis = value");
        e.where = toml_to_json(*w);
      }
      if (select_cells(grid, e.where).empty()) fail("where", "matches no grid cell: " + e.where.dump());
      e.quantity = text(t, "quantity", "quantity", "");
      if (e.quantity.empty() || e.quantity[0] != '/')
        fail("quantity", "expected a JSON pointer into `delaylab analyze --json`, e.g. \"/gf/dc_gain\"");
      try {
        (void)nlohmann::json::json_pointer(e.quantity);
      } catch (const nlohmann::json::exception& x) {
        fail("quantity", std::string("not a JSON pointer: ") + x.what());
      }
      op_and_value();
      if (!t.contains("value")) fail("value", "expected a number");
      e.value = number(t, "value", "value");
      out.push_back(std::move(e));
      continue;
    }
    e.left = selector("left");
    if (e.kind == "compare") {
      op_and_value();
      if (t.contains("right")) e.right = selector("right");
      if (t.contains("value")) e.value = number(t, "value", "value");
      if (e.right.has_value() == e.value.has_value()) fail("", "give exactly one of right = { … } or value = <number>");
    } else if (e.kind == "monotonic") {
      e.along = text(t, "along", "along", "");
      e.trend = text(t, "trend", "trend", "");
      if (std::find(grid.axes.begin(), grid.axes.end(), e.along) == grid.axes.end())
        fail("along", "'" + e.along + "' is not a grid axis");
      if (e.trend != "increasing" && e.trend != "decreasing") fail("trend", "expected \"increasing\" or \"decreasing\"");
    } else {
      fail("kind", "expected \"compare\", \"monotonic\", \"analysis\", \"stable\" or \"unstable\"");
    }
    out.push_back(std::move(e));
  }
  return out;
}

namespace {
// What to claim instead of Monte Carlo metric `metric` of a cell that is analysed, not simulated.
std::string exact_counterpart(const std::string& metric) {
  if (metric == "offset") return "use 'exact_offset_setpoint' or 'exact_offset_load' (the offset per unit step)";
  const auto& exact = exact_metric_names();
  if (std::find(exact.begin(), exact.end(), "exact_" + metric) != exact.end())
    return "use '" + std::string("exact_") + metric + "' (its stationary value)";
  if (std::find(exact.begin(), exact.end(), "expected_" + metric) != exact.end())
    return "it has no stationary counterpart: use method = \"both\" and 'expected_" + metric +
           "' (its expected value over the metrics window)";
  return "it has no exact counterpart: use method = \"both\" or \"monte-carlo\" to simulate the cells";
}
}  // namespace

void check_analysis_expectations(const std::vector<Expectation>& list, const Grid& grid,
                                 const std::vector<ResolvedCell>& cells) {
  const auto& monte_carlo = metric_names();
  for (const auto& e : list) {
    // a Monte Carlo metric of a cell that is not simulated would be NaN at run time
    for (const auto& [key, s] : {std::pair<std::string, const Selector*>{"left", &e.left},
                                 std::pair<std::string, const Selector*>{"right", e.right ? &*e.right : nullptr}}) {
      if (!s || e.kind == "analysis" || std::find(monte_carlo.begin(), monte_carlo.end(), s->metric) == monte_carlo.end())
        continue;
      for (std::size_t c : select_cells(grid, s->where))
        if (exact_only(cells[c]))
          throw ConfigError(e.at + ": " + e.path + "." + key + ".metric: '" + s->metric +
                            "' is a Monte Carlo metric, and with [experiment] method = \"exact\" cell " +
                            std::to_string(c) + " " + grid.cells[c].coords.dump() +
                            " is analysed exactly, not simulated, so it has none; " + exact_counterpart(s->metric));
    }
    if (e.kind != "analysis") continue;
    for (std::size_t c : select_cells(grid, e.where)) {
      std::string problem;
      try {
        const nlohmann::json a = analyze_predictor(*cells[c].experiment);
        const nlohmann::json::json_pointer ptr(e.quantity);
        if (!a.contains(ptr) || !a[ptr].is_number()) problem = "no number at " + e.quantity + " in the analysis";
      } catch (const Error& x) {
        problem = x.what();
      }
      if (!problem.empty())
        throw ConfigError(e.at + ": expect '" + e.name + "'.quantity: cell " + std::to_string(c) + " " +
                          grid.cells[c].coords.dump() + ": " + problem + " (see `delaylab analyze --json`)");
    }
  }
}

namespace {

struct Values {
  std::vector<std::size_t> cells;
  std::vector<double> v;
};

Values side(const Selector& s, const Grid& grid, const std::vector<std::map<std::string, Aggregate>>& agg) {
  Values out;
  const auto cells = select_cells(grid, s.where);
  std::vector<double> vals;
  for (auto c : cells) {
    const auto it = agg[c].find(s.metric);  // an exact metric of a cell without an analysis: none
    const double m = it == agg[c].end() ? std::nan("") : it->second.mean;
    vals.push_back(s.factor * (s.abs ? std::fabs(m) : m));
  }
  if (s.reduce == "each" || s.reduce == "single") {
    out.cells = cells;
    out.v = vals;
    return out;
  }
  double r = vals.front();
  std::size_t at = cells.front();
  for (std::size_t i = 0; i < vals.size(); ++i) {
    if (std::isnan(vals[i])) { r = vals[i], at = cells[i]; break; }  // a NaN cell fails min/max, wherever it is
    if (s.reduce == "min" && vals[i] < r) r = vals[i], at = cells[i];
    if (s.reduce == "max" && vals[i] > r) r = vals[i], at = cells[i];
  }
  if (s.reduce == "mean") {
    r = 0;
    for (double x : vals) r += x;
    r /= double(vals.size());
  }
  out.cells = {at};
  out.v = {r};
  return out;
}

bool holds(double l, const std::string& op, double r, double tol) {
  if (!std::isfinite(l) || !std::isfinite(r)) return false;
  if (op == "<") return l < r;
  if (op == "<=") return l <= r;
  if (op == ">") return l > r;
  if (op == ">=") return l >= r;
  if (op == "==") return std::fabs(l - r) <= tol;
  return std::fabs(l - r) > tol;
}

std::string label(const Grid& grid, std::size_t cell) { return grid.cells[cell].coords.dump(); }

}  // namespace

std::vector<ExpectationResult> evaluate_expectations(const std::vector<Expectation>& list, const Grid& grid,
                                                     const std::vector<std::map<std::string, Aggregate>>& agg,
                                                     const std::vector<ResolvedCell>& cells) {
  std::vector<ExpectationResult> out;
  for (const auto& e : list) {
    ExpectationResult r;
    r.pass = true;
    nlohmann::json checks = nlohmann::json::array();
    std::ostringstream detail;
    auto finish = [&] {  // the verdict with its values, in words and as JSON
      r.detail = detail.str();
      r.json = {{"name", e.name}, {"claim", e.claim},     {"kind", e.kind}, {"pass", r.pass},
                {"detail", r.detail}, {"checks", checks}, {"at", e.at}};
      if (!e.deviation.empty()) r.json["deviation"] = e.deviation;
      out.push_back(std::move(r));
    };
    if (e.kind == "stable" || e.kind == "unstable") {
      const bool want = e.kind == "stable";
      std::size_t holding = 0;
      double widest = 0.0, least = std::numeric_limits<double>::infinity();  // spectral radii of the cells that hold
      for (std::size_t c : select_cells(grid, e.where)) {
        const ExactAnalysis* x = c < cells.size() ? cells[c].exact.get() : nullptr;
        std::string verdict;
        bool ok = false;
        if (!x) {
          verdict = "not analysed";
        } else if (!x->linear()) {
          verdict = "not linear (" + x->not_linear.front() + ")";
        } else {
          ok = x->stable == want;
          verdict = std::string(x->stable ? "stable" : "unstable") + ", spectral radius " + fmt(x->spectral_radius);
        }
        r.pass = r.pass && ok;
        checks.push_back({{"cell", grid.cells[c].coords}, {"verdict", verdict}, {"holds", ok}});
        if (ok) {
          ++holding;
          widest = std::max(widest, x->spectral_radius);
          least = std::min(least, x->spectral_radius);
        } else if (checks.size() - holding <= 5) {  // the first few that do not hold, by name
          detail << label(grid, c) << ": " << verdict << " ✗; ";
        }
      }
      const std::size_t failing = checks.size() - holding;
      if (failing > 5) detail << "and " << failing - 5 << " more ✗; ";
      // the telling radius: the largest of the stable cells, the smallest of the unstable ones
      detail << holding << " of " << checks.size() << " cell(s) " << e.kind;
      if (holding > 0) detail << (want ? ", spectral radius ≤ " : ", spectral radius ≥ ") << fmt(want ? widest : least);
      finish();
      continue;
    }
    if (e.kind == "analysis") {
      for (std::size_t c : select_cells(grid, e.where)) {
        double v = std::nan("");
        std::string note;
        try {
          const nlohmann::json a = analyze_predictor(*cells[c].experiment);
          const nlohmann::json::json_pointer ptr(e.quantity);
          if (a.contains(ptr) && a[ptr].is_number()) v = a[ptr].get<double>();
          else note = " (no number at " + e.quantity + ")";
        } catch (const std::exception& ex) {
          note = std::string(" (") + ex.what() + ")";
        }
        const bool ok = holds(v, e.op, *e.value, e.tolerance);
        r.pass = r.pass && ok;
        checks.push_back({{"cell", grid.cells[c].coords}, {"value", number_or_null(v)}, {"holds", ok}});
        detail << (checks.size() > 1 ? "; " : "") << e.quantity << ": " << comparison(v, e.op, *e.value, e.tolerance)
               << note << (ok ? "" : " ✗");
      }
      finish();
      continue;
    }
    const Values L = side(e.left, grid, agg);
    if (e.kind == "monotonic") {
      // one line per combination of the other coordinates (a plant, a load, …):
      // the trend must hold along each, never across two
      std::map<std::string, std::vector<std::pair<double, double>>> lines;
      for (std::size_t i = 0; i < L.cells.size(); ++i) {
        nlohmann::json others = grid.cells[L.cells[i]].coords;
        if (!others.contains(e.along) || !others[e.along].is_number()) continue;
        const double x = others[e.along].get<double>();
        others.erase(e.along);
        lines[others.dump()].emplace_back(x, L.v[i]);
      }
      if (lines.empty()) r.pass = false;
      detail << e.left.metric << " along " << e.along << ":";
      for (auto& [others, pts] : lines) {
        std::sort(pts.begin(), pts.end());
        bool line_holds = pts.size() >= 2;
        for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
          const bool ok = e.trend == "increasing" ? pts[i + 1].second >= pts[i].second - e.tolerance
                                                  : pts[i + 1].second <= pts[i].second + e.tolerance;
          line_holds = line_holds && ok && std::isfinite(pts[i].second) && std::isfinite(pts[i + 1].second);
        }
        r.pass = r.pass && line_holds;
        if (lines.size() > 1) detail << (others == lines.begin()->first ? " " : "; ") << others << ":";
        for (const auto& [x, y] : pts) {
          detail << " " << fmt(x) << "→" << fmt(y);
          checks.push_back(lines.size() > 1 ? nlohmann::json{{"x", x}, {"value", y}, {"line", nlohmann::json::parse(others)}}
                                            : nlohmann::json{{"x", x}, {"value", y}});
        }
        if (lines.size() > 1 && !line_holds) detail << " ✗";
      }
      detail << " (" << e.trend << (e.tolerance > 0 ? ", to within " + fmt(e.tolerance) : std::string())
             << (r.pass ? ")" : ": does not hold)");
    } else {
      auto one = [&](std::size_t lc, double lv, std::optional<std::size_t> rc, double rv) {
        const bool ok = holds(lv, e.op, rv, e.tolerance);
        r.pass = r.pass && ok;
        nlohmann::json c{{"left", lv}, {"right", rv}, {"holds", ok}, {"left_cell", grid.cells[lc].coords}};
        if (rc) c["right_cell"] = grid.cells[*rc].coords;
        checks.push_back(c);
        detail << (checks.size() > 1 ? "; " : "") << e.left.metric << " " << comparison(lv, e.op, rv, e.tolerance)
               << (ok ? "" : " ✗");
      };
      if (e.value) {
        for (std::size_t i = 0; i < L.v.size(); ++i) one(L.cells[i], L.v[i], std::nullopt, *e.value);
      } else {
        const Values R = side(*e.right, grid, agg);
        if (L.v.size() == 1 || R.v.size() == 1) {
          for (std::size_t i = 0; i < L.v.size(); ++i)
            for (std::size_t j = 0; j < R.v.size(); ++j) one(L.cells[i], L.v[i], R.cells[j], R.v[j]);
        } else {
          // pair by the coordinates neither side selects on
          for (std::size_t i = 0; i < L.cells.size(); ++i) {
            bool paired = false;
            for (std::size_t j = 0; j < R.cells.size(); ++j) {
              nlohmann::json a = grid.cells[L.cells[i]].coords, b = grid.cells[R.cells[j]].coords;
              for (auto it = e.left.where.begin(); it != e.left.where.end(); ++it) a.erase(it.key()), b.erase(it.key());
              for (auto it = e.right->where.begin(); it != e.right->where.end(); ++it) a.erase(it.key()), b.erase(it.key());
              if (a == b) {
                one(L.cells[i], L.v[i], R.cells[j], R.v[j]);
                paired = true;
              }
            }
            if (!paired) {
              r.pass = false;
              detail << "; no right-hand cell pairs with " << label(grid, L.cells[i]);
            }
          }
        }
      }
    }
    finish();
  }
  return out;
}

}  // namespace delaylab
