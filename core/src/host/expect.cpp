#include "expect.hpp"

#include "analysis.hpp"
#include "document.hpp"
#include "exact.hpp"

#include "outputs.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace delaylab {

namespace {


bool same(const nlohmann::json& a, const nlohmann::json& b) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    return x == y || std::fabs(x - y) <= 1e-12 * std::max(std::fabs(x), std::fabs(y));
  }
  return a == b;
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(4);
  os << v;
  return os.str();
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
      if (ok && it.value().is_array())  // any of a list: { predictor = ["SP", "KFP"] }
        ok = std::any_of(it.value().begin(), it.value().end(), [&](const auto& v) { return same(c.coords[it.key()], v); });
      else if (ok)
        ok = same(c.coords[it.key()], it.value());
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
    Expectation e;
    e.at = at;
    e.name = t["name"].value<std::string>().value_or(path);
    e.claim = t["claim"].value<std::string>().value_or("");
    e.deviation = t["deviation"].value<std::string>().value_or("");
    e.tolerance = t["tolerance"].value<double>().value_or(0.0);
    e.kind = t["kind"].value<std::string>().value_or("compare");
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
      s.metric = (*st)["metric"].value<std::string>().value_or("");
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
      s.reduce = (*st)["reduce"].value<std::string>().value_or(default_reduce);
      if (s.reduce != "single" && s.reduce != "min" && s.reduce != "max" && s.reduce != "mean" && s.reduce != "each")
        fail(key + ".reduce", "'" + s.reduce + "' is not one of single, min, max, mean, each");
      s.abs = (*st)["abs"].value<bool>().value_or(false);
      if (const toml::node* f = st->get("factor")) {
        if (!f->is_number()) fail(key + ".factor", "expected a number");
        s.factor = f->value<double>().value_or(1.0);
      }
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
      e.op = t["op"].value<std::string>().value_or("");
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
      e.quantity = t["quantity"].value<std::string>().value_or("");
      if (e.quantity.empty() || e.quantity[0] != '/')
        fail("quantity", "expected a JSON pointer into `delaylab analyze --json`, e.g. \"/gf/dc_gain\"");
      op_and_value();
      if (!t["value"].is_number()) fail("value", "expected a number");
      e.value = t["value"].value<double>();
      out.push_back(std::move(e));
      continue;
    }
    e.left = selector("left");
    if (e.kind == "compare") {
      e.op = t["op"].value<std::string>().value_or("");
      static const std::vector<std::string> ops = {"<", "<=", ">", ">=", "==", "!="};
      if (std::find(ops.begin(), ops.end(), e.op) == ops.end()) fail("op", "expected one of <, <=, >, >=, ==, !=");
      if (t.contains("right")) e.right = selector("right");
      if (t.contains("value")) {
        if (!t["value"].is_number()) fail("value", "expected a number");
        e.value = t["value"].value<double>();
      }
      if (e.right.has_value() == e.value.has_value()) fail("", "give exactly one of right = { … } or value = <number>");
    } else if (e.kind == "monotonic") {
      e.along = t["along"].value<std::string>().value_or("");
      e.trend = t["trend"].value<std::string>().value_or("");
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
        detail << (checks.size() > 1 ? "; " : "") << e.quantity << " = " << fmt(v) << " " << e.op << " "
               << fmt(*e.value) << note << (ok ? "" : " ✗");
      }
      finish();
      continue;
    }
    const Values L = side(e.left, grid, agg);
    if (e.kind == "monotonic") {
      std::vector<std::pair<double, double>> pts;
      for (std::size_t i = 0; i < L.cells.size(); ++i) {
        const auto& c = grid.cells[L.cells[i]].coords;
        if (c.contains(e.along) && c[e.along].is_number()) pts.emplace_back(c[e.along].get<double>(), L.v[i]);
      }
      std::sort(pts.begin(), pts.end());
      for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
        const bool ok = e.trend == "increasing" ? pts[i + 1].second >= pts[i].second - e.tolerance
                                                : pts[i + 1].second <= pts[i].second + e.tolerance;
        r.pass = r.pass && ok && std::isfinite(pts[i].second) && std::isfinite(pts[i + 1].second);
      }
      if (pts.size() < 2) r.pass = false;
      detail << e.left.metric << " along " << e.along << ":";
      for (const auto& [x, y] : pts) {
        detail << " " << fmt(x) << "→" << fmt(y);
        checks.push_back({{"x", x}, {"value", y}});
      }
      detail << " (" << e.trend << (r.pass ? ")" : ": does not hold)");
    } else {
      auto one = [&](std::size_t lc, double lv, std::optional<std::size_t> rc, double rv) {
        const bool ok = holds(lv, e.op, rv, e.tolerance);
        r.pass = r.pass && ok;
        nlohmann::json c{{"left", lv}, {"right", rv}, {"holds", ok}, {"left_cell", grid.cells[lc].coords}};
        if (rc) c["right_cell"] = grid.cells[*rc].coords;
        checks.push_back(c);
        detail << (checks.size() > 1 ? "; " : "") << e.left.metric << " " << fmt(lv) << " " << e.op << " " << fmt(rv)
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
