// The exact analysis over a grid's cells (exact_cells.hpp).
#include "exact_cells.hpp"
#include "parallel.hpp"

#include <boost/math/distributions/students_t.hpp>

#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

namespace delaylab {

namespace {
constexpr double nan = std::numeric_limits<double>::quiet_NaN();
}  // namespace

bool exact_only(const ResolvedCell& cell) {
  return cell.experiment->method == Experiment::Method::exact && cell.exact && cell.exact->linear();
}

void analyze_cells(std::vector<ResolvedCell>& cells, unsigned jobs) {
  tbb::task_arena arena(jobs ? static_cast<int>(jobs) : tbb::task_arena::automatic);
  arena.execute([&] {
    parallel_for_each(std::size_t{0}, cells.size(), [&](std::size_t c) {
      const Experiment& e = *cells[c].experiment;
      const ExactDepth depth = e.method == Experiment::Method::both    ? ExactDepth::expected
                               : e.method == Experiment::Method::exact ? ExactDepth::exact
                                                                       : ExactDepth::stability;
      ExactAnalysis a = analyze_exactly(e, depth);
      a.loop.reset();
      a.observed.reset();
      cells[c].exact = std::make_shared<const ExactAnalysis>(std::move(a));
    });
  });
}

void merge_exact(std::vector<std::map<std::string, Aggregate>>& aggregates, const std::vector<ResolvedCell>& cells) {
  parallel_for_each(std::size_t{0}, std::min(cells.size(), aggregates.size()), [&](std::size_t c) {
    const ExactAnalysis* a = cells[c].exact.get();
    if (!a) return;
    if (a->linear() && !a->stable && !a->outputs_bounded)  // unstable: its runs are not averaged
      for (auto& [name, agg] : aggregates[c]) agg = Aggregate{nan, nan, nan, 0};
    if (cells[c].experiment->method == Experiment::Method::monte_carlo) return;
    const std::vector<double> values = exact_metric_values(*a);
    for (std::size_t i = 0; i < values.size(); ++i) {
      const bool has = std::isfinite(values[i]) || (std::isinf(values[i]) && a->linear());  // an infinite margin is a value
      aggregates[c][exact_metric_names()[i]] = Aggregate{values[i], 0.0, 0.0, has ? std::size_t{1} : std::size_t{0}};
    }
  });
}

nlohmann::json exact_check(const std::vector<std::map<std::string, Aggregate>>& aggregates,
                           const std::vector<ResolvedCell>& cells) {
  // One test per (cell, metric) of the hypothesis "the Monte Carlo mean
  // estimates the expected value": Student's t on the replicates' mean.
  // Cells may share their noise (common random numbers), and a cell's
  // metrics always do, so the tests are dependent: Holm's step-down
  // procedure keeps the chance of flagging anything in a correct
  // realization at most `family_error`, whatever that dependence.
  constexpr double family_error = 0.05;
  struct Test {
    std::size_t cell;
    std::string metric;
    double mean, ci95, expected, p;  // p: NaN for a noise-free cell (compared to rounding)
  };
  std::vector<Test> tests;
  int compared = 0, outside_own_interval = 0;
  for (std::size_t c = 0; c < cells.size() && c < aggregates.size(); ++c) {
    const ExactAnalysis* a = cells[c].exact.get();
    if (!a || !a->expected || cells[c].experiment->method != Experiment::Method::both) continue;
    for (const auto& m : metrics_with_expected_value()) {
      const auto it = aggregates[c].find(m);
      const double x = a->expected->at(m);
      const bool noise_free = !a->noise_driven;
      if (it == aggregates[c].end() || it->second.n < (noise_free ? 1u : 2u) || !std::isfinite(x)) continue;
      const Aggregate& g = it->second;
      ++compared;
      // a noise-free cell has no spread (only the rounding of its mean, ~1e-17):
      // its runs must equal the expected value to rounding
      const double rounding = 1e-9 * std::max(1.0, std::fabs(x));
      const double gap = std::fabs(g.mean - x);
      if (gap > std::max(noise_free ? 0.0 : g.ci95, rounding)) ++outside_own_interval;
      if (noise_free || g.std == 0.0) {  // no spread to test against: to rounding, or flagged
        if (gap > rounding) tests.push_back({c, m, g.mean, g.ci95, x, nan});
        continue;
      }
      const double t = gap <= rounding ? 0.0 : gap / (g.std / std::sqrt(double(g.n)));
      const boost::math::students_t dist(double(g.n - 1));
      tests.push_back({c, m, g.mean, g.ci95, x, std::min(1.0, 2.0 * boost::math::cdf(boost::math::complement(dist, t)))});
    }
  }
  // Holm: the k-th smallest of the m p-values is rejected while p ≤ α/(m − k)
  std::vector<const Test*> noisy;
  for (const auto& t : tests)
    if (!std::isnan(t.p)) noisy.push_back(&t);
  std::stable_sort(noisy.begin(), noisy.end(), [](const Test* x, const Test* y) { return x->p < y->p; });
  std::set<const Test*> flagged;
  for (const auto& t : tests)
    if (std::isnan(t.p)) flagged.insert(&t);
  const std::size_t m = noisy.size();
  for (std::size_t k = 0; k < m && noisy[k]->p <= family_error / double(m - k); ++k) flagged.insert(noisy[k]);
  nlohmann::json out = {{"test", "holm"},
                        {"family_error", family_error},
                        {"compared", compared},
                        {"flagged", flagged.size()},
                        {"outside_own_interval", outside_own_interval},
                        {"cells", nlohmann::json::array()}};
  for (const auto& t : tests)  // in cell order
    if (flagged.count(&t))
      out["cells"].push_back({{"cell", t.cell}, {"metric", t.metric}, {"monte_carlo", t.mean}, {"ci95", t.ci95},
                              {"expected", t.expected},
                              {"p_value", std::isnan(t.p) ? nlohmann::json(nullptr) : nlohmann::json(t.p)}});
  return out;
}

namespace {
// Stability of the cell's experiment with `axis` set to `value` (nullopt: not
// linear, or not a parameter that can be set alone).
std::optional<std::pair<bool, double>> stable_at(const GridCell& cell, const std::string& axis, double value,
                                                 const PluginRegistry& registry) {
  try {
    ExperimentDocument doc = cell.document();
    doc.set_value(axis, ParamValue(value), "the stability-boundary search");
    const Experiment e = doc.resolve(registry);
    const ExactAnalysis a = analyze_exactly(e, ExactDepth::stability);
    if (!a.linear()) return std::nullopt;
    return std::make_pair(a.stable, a.spectral_radius);
  } catch (const Error&) {
    return std::nullopt;
  }
}

// The stability boundary between a stable value s and an unstable one u of
// an axis: the root of ρ(v) − 1, ρ the spectral radius of the loop the
// analysis judges (`at`: stability and radius at v, nullopt when v cannot be
// set). Illinois' regula falsi on the bracket (in log v when both ends are
// positive), with a bisection whenever a step does not halve it, to 1e-12 of
// |v|: double precision's eigenvalues move ρ by about 1e-15 there. The value
// returned is the end of the last bracket whose radius is nearer 1, with that
// radius: the figure printed is where it was computed.
struct Boundary {
  double value, radius;
  bool stable;
};
template <class At>
std::optional<Boundary> refine_boundary(At at, double s, double rho_s, double u, double rho_u) {
  const bool log = s > 0 && u > 0;
  const auto to = [&](double v) { return log ? std::log(v) : v; };
  const auto from = [&](double x) { return log ? std::exp(x) : x; };
  // each end: where (x), its radius, and the f = ρ − 1 regula falsi weighs it by
  struct End {
    double x, radius, f;
    bool stable;  // the analysis's verdict there: a radius within rounding of 1 is marginal, not stable
  };
  const auto weight = [](double radius, bool stable) {  // the sign the verdict gives, should ρ disagree by rounding
    const double f = radius - 1.0;
    if (!std::isfinite(f)) return stable ? -1.0 : 1.0;
    return stable ? std::min(f, -1e-300) : std::max(f, 1e-300);
  };
  End st{to(s), rho_s, weight(rho_s, true), true}, un{to(u), rho_u, weight(rho_u, false), false};
  int last = 0;  // +1: the stable end moved last, −1: the unstable one
  const auto step = [&](double x) {
    const auto r = at(from(x));
    if (!r) return false;
    // the side of the root of ρ − 1 that x is on: its radius, where it has one.
    // Not the verdict, which calls a radius within rounding of 1 marginal
    // (docs/exact-analysis.md), so that the bracket would close on the edge
    // of that band instead of on the boundary.
    const bool below = std::isfinite(r->second) ? r->second < 1.0 : r->first;
    if (below) {
      st = {x, r->second, weight(r->second, true), r->first};
      if (last == 1) un.f *= 0.5;  // Illinois: the end that stays has its weight halved
      last = 1;
    } else {
      un = {x, r->second, weight(r->second, false), r->first};
      if (last == -1) st.f *= 0.5;
      last = -1;
    }
    return true;
  };
  for (int k = 0; k < 100; ++k) {
    const double vs = from(st.x), vu = from(un.x);
    if (std::fabs(vu - vs) <= 1e-12 * std::max(std::fabs(vs), std::fabs(vu))) break;
    const double width = std::fabs(un.x - st.x);
    double x = st.x - st.f * (un.x - st.x) / (un.f - st.f);
    if (!(x > std::min(st.x, un.x) && x < std::max(st.x, un.x))) x = 0.5 * (st.x + un.x);
    if (!step(x)) return std::nullopt;
    if (std::fabs(un.x - st.x) > 0.5 * width) {  // a slow step: one bisection
      if (!step(0.5 * (st.x + un.x))) return std::nullopt;
      last = 0;
    }
  }
  // the end nearer the boundary, with the radius computed there
  const End& e = std::fabs(st.radius - 1.0) <= std::fabs(un.radius - 1.0) ? st : un;
  return Boundary{from(e.x), e.radius, e.stable};
}
}  // namespace

nlohmann::json stability_boundaries(const Grid& grid, const std::vector<ResolvedCell>& cells,
                                    const PluginRegistry& registry, std::size_t limit) {
  nlohmann::json out = nlohmann::json::array();
  // the finest axes first: a sweep of 33 values says more than a pair of them
  std::vector<std::pair<std::size_t, std::string>> axes;
  for (const std::string& axis : grid.axes) {
    std::set<double> values;
    for (const auto& c : grid.cells)
      if (c.coords.contains(axis) && c.coords[axis].is_number()) values.insert(c.coords[axis].get<double>());
    axes.emplace_back(values.size(), axis);
  }
  std::stable_sort(axes.begin(), axes.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  for (const auto& count_and_axis : axes) {
    const std::string& axis = count_and_axis.second;  // a name, not a binding: clang 14 cannot capture a structured binding
    // lines: the cells with a numeric value on the axis, grouped by their other coordinates
    std::map<std::string, std::vector<std::pair<double, std::size_t>>> lines;
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const auto& co = grid.cells[c].coords;
      if (!co.contains(axis) || !co[axis].is_number() || !cells[c].exact || !cells[c].exact->linear()) continue;
      nlohmann::json rest = co;
      rest.erase(axis);
      lines[rest.dump()].emplace_back(co[axis].get<double>(), c);
    }
    for (auto& [rest, line] : lines) {
      std::sort(line.begin(), line.end());
      for (std::size_t i = 0; i + 1 < line.size(); ++i) {
        const ExactAnalysis &lo = *cells[line[i].second].exact, &hi = *cells[line[i + 1].second].exact;
        if (lo.stable == hi.stable) continue;
        if (out.size() >= limit) return out;
        const bool lo_stable = lo.stable;
        const double s = lo_stable ? line[i].first : line[i + 1].first, u = lo_stable ? line[i + 1].first : line[i].first;
        const GridCell& cell = grid.cells[line[i].second];
        const std::optional<Boundary> found = refine_boundary(
            [&](double v) { return stable_at(cell, axis, v, registry); }, s,
            (lo_stable ? lo : hi).spectral_radius, u, (lo_stable ? hi : lo).spectral_radius);
        nlohmann::json b = {{"axis", axis}, {"where", nlohmann::json::parse(rest)}, {"stable", s}, {"unstable", u}};
        if (found) {
          b["boundary"] = found->value;
          b["spectral_radius_at_boundary"] = found->radius;
          b["boundary_stable"] = found->stable;
        }
        out.push_back(std::move(b));
      }
    }
  }
  return out;
}

}  // namespace delaylab
