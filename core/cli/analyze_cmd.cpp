// `delaylab analyze`: prints the predictor's innovation model
// (analyze_predictor, core/src/host/analysis/analysis.hpp) and the exact closed-loop
// analysis (closed_loop_json, exact.hpp) as an aligned report, or as JSON
// with --json (the predictor's keys, and "closed_loop"). On a grid: one line
// for each cell's closed loop (--json: a "cells" list), or one cell in full,
// chosen by --cell N or --where axis=value; never the base sections alone,
// which may be no cell of the grid.
#include "common.hpp"

#include "analysis.hpp"
#include "document.hpp"
#include "exact.hpp"
#include "expect.hpp"
#include "grid.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>

namespace delaylab::cli {

namespace {
std::string poly(const std::vector<double>& c) {
  std::string s;
  char b[48];
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (i == 0)
      std::snprintf(b, sizeof b, "%.6g", c[i]);
    else
      std::snprintf(b, sizeof b, " %c %.6g q^-%zu", c[i] < 0 ? '-' : '+', std::fabs(c[i]), i);
    s += b;
  }
  return s;
}

}  // namespace

namespace {
std::string g(double v, const char* fmt = "%.6g") {
  if (!std::isfinite(v)) return std::isnan(v) ? "none" : "∞";
  char b[48];
  std::snprintf(b, sizeof b, fmt, v);
  return b;
}
void row(const std::string& k, const std::string& v) { std::printf("  %-24s %s\n", k.c_str(), v.c_str()); }

void print_predictor(const Experiment& e, const nlohmann::json& out) {
  const std::string name = out["predictor"].get<std::string>();
  const ArxModel& m = e.design_model;
  FilterTransferFunction gf;
  gf.num = out["gf"]["num"].get<std::vector<double>>();
  gf.den = out["gf"]["den"].get<std::vector<double>>();
  for (const auto& z : out["filter_poles"]) gf.poles.emplace_back(z[0].get<double>(), z[1].get<double>());
  std::printf("%s: innovation model of predictor '%s' (Eqs. 14-15)\n", e.name.c_str(), name.c_str());
  row("design model", "A = " + poly([&] { std::vector<double> a{1.0}; a.insert(a.end(), m.a.begin(), m.a.end()); return a; }()) +
                          ", B' = " + poly(m.b) + ", d = " + std::to_string(m.delay));
  row("G_p", "q^-1 B'/A");
  row("G_m", "q^-" + std::to_string(1 + m.delay) + " B'/A");
  row("G_F numerator", poly(gf.num));
  row("G_F denominator", poly(gf.den));
  char b[96];
  std::snprintf(b, sizeof b, "%.9g%s", gf.dc_gain(), std::fabs(gf.dc_gain() - 1) < 1e-9 ? "  (= 1: offset-free, Eq. 30)" : "  (≠ 1: biased for steps, Eq. 26)");
  row("G_F(1)", b);
  std::string poles;
  for (const auto& z : gf.poles) {
    std::snprintf(b, sizeof b, "%s%.5g%+.5gj (|%.4g|)", poles.empty() ? "" : ", ", z.real(), z.imag(), std::abs(z));
    poles += b;
  }
  row("G_F poles", poles.empty() ? "none" : poles);
  row("stable", gf.stable() ? "yes (all poles inside the unit circle)" : "NO");
  if (out.contains("cancelled_poles")) {  // filtered_smith: G_F is its F_r
    std::string c;
    for (const auto& z : out["cancelled_poles"]) {
      std::snprintf(b, sizeof b, "%s%.5g%+.5gj", c.empty() ? "" : ", ", z[0].get<double>(), z[1].get<double>());
      c += b;
    }
    row("1 − q^-d G_F vanishes at", c + "  (the model's poles on or outside the unit circle, and q = 1)");
  }
  if (!out["kalman_gain"].is_array()) return;
  std::string l;
  for (double v : out["kalman_gain"]) l += (l.empty() ? "" : ", ") + g(v);
  row("Kalman gain L", "[" + l + "]" + (name == "mkfp" ? "  (x_p first)" : ""));
  // the Riccati solution M, one row a line
  const long n = out["riccati_size"].get<long>();
  const auto& ric = out["riccati"];
  for (long r = 0; r < n; ++r) {
    std::string line;
    for (long c = 0; c < n; ++c) {
      std::snprintf(b, sizeof b, "%s%10.4g", c ? " " : "", ric[static_cast<std::size_t>(r * n + c)].get<double>());
      line += b;
    }
    row(r == 0 ? "Riccati solution M" : "", "[" + line + "]" + (r == 0 ? "  (a-priori covariance, Rv = " + g(out["rv"].get<double>()) + ")" : ""));
  }
  std::string ev;
  for (const auto& z : out["filter_eigenvalues"]) {
    std::snprintf(b, sizeof b, "%s%.4g%+.4gj", ev.empty() ? "" : ", ", z[0].get<double>(), z[1].get<double>());
    ev += b;
  }
  row("filter eigenvalues", ev + "  (of Φ − LΘΦ)");
  const auto& all = out["multiplications_all"];
  std::snprintf(b, sizeof b, "dense %ld, structured %ld (time-varying); dense %ld, structured %ld (steady-state)",
                all["time-varying"]["dense"]["multiplications"].get<long>(),
                all["time-varying"]["structured"]["multiplications"].get<long>(),
                all["steady-state"]["dense"]["multiplications"].get<long>(),
                all["steady-state"]["structured"]["multiplications"].get<long>());
  row("multiplications/step", b);
}

void print_closed_loop(const Experiment& e, const nlohmann::json& j) {
  std::printf("%s: the closed loop, composed from the plugins' linear realizations\n", e.name.c_str());
  if (!j["linear"].get<bool>()) {
    std::printf("  not analysed exactly (Monte Carlo only):\n");
    for (const auto& why : j["not_linear"]) std::printf("    %s\n", why.get<std::string>().c_str());
    return;
  }
  std::string poles;
  char b[96];
  for (const auto& z : j["poles"]) {
    const double re = z[0].get<double>(), im = z[1].get<double>();
    if (std::hypot(re, im) < 1e-12) continue;  // the delay chains' poles at 0
    std::snprintf(b, sizeof b, "%s%.5g%+.5gj", poles.empty() ? "" : ", ", re, im);
    poles += b;
  }
  row("states", std::to_string(j["states"].get<int>()));
  row("poles (nonzero)", poles.empty() ? "none" : poles);
  const double rho = j["spectral_radius"].get<double>();
  const bool bounded = j.value("outputs_bounded", false);
  row("spectral radius", g(rho) + (j["stable"].get<bool>() ? "  (stable)"
                                   : bounded ? "  (NOT internally stable: a state no output sees drifts)"
                                             : "  (UNSTABLE: the loop diverges)"));
  if (bounded)
    row("as the outputs see it", std::to_string(j["observed_states"].get<int>()) + " states, spectral radius " +
                                     g(j["observed_spectral_radius"].get<double>()) +
                                     ": e, u, ŷ stay bounded; the figures below are theirs");
  // the disturbances' own modes: not the loop's, whatever they are
  for (const auto& x : j.value("exogenous_modes", nlohmann::json::array())) {
    std::string modes;
    for (const auto& z : x["poles"]) {
      std::snprintf(b, sizeof b, "%s%.5g%+.5gj", modes.empty() ? "" : ", ", z[0].get<double>(), z[1].get<double>());
      modes += b;
    }
    const std::string verdict = x["verdict"].get<std::string>();
    row("exogenous modes", x["origin"].get<std::string>() + ": " + (modes.empty() ? "none" : modes) +
                               (verdict == "stable"     ? "  (decays)"
                                : verdict == "marginal" ? "  (marginal: the load persists; not a mode of the loop)"
                                                        : "  (unstable: the load grows without bound; not a mode of the loop)"));
  }
  if (!j["stable"].get<bool>() && !bounded) return;
  const auto& v = j["stationary_variance"];
  auto var = [&](const char* k) { return v[k].is_null() ? std::string("none") : g(v[k].get<double>()); };
  const bool any = !v["e"].is_null() || !v["e_true"].is_null() || !v["u"].is_null() || !v["du"].is_null() || !v["pred"].is_null();
  if (any)
    row("stationary variances", "e = y* − y: " + var("e") + ", e_true: " + var("e_true") + ", u: " + var("u") +
                                    ", Δu: " + var("du") + ", d-step prediction error: " + var("pred"));
  if (j.contains("not_stationary") && !j["not_stationary"].get<std::string>().empty())
    row(any ? "  where none" : "stationary variances", (any ? "" : "none: ") + j["not_stationary"].get<std::string>());
  const auto& o = j["offsets"];
  row("offset, unit y* step", o["setpoint_step"].is_null() ? "none" : g(o["setpoint_step"].get<double>()) + "  (e(∞))");
  row("offset, unit load step", o["load_step"].is_null() ? "none" : g(o["load_step"].get<double>()) + "  (e(∞) after ξ = 1)");
  if (j.contains("ise")) {  // Σ e² of the noise-free step responses; null: infinite (an offset) or none
    auto ise = [&](const char* step) {
      if (!j["ise"][step].is_null()) return g(j["ise"][step].get<double>());
      return !o[step].is_null() && std::fabs(o[step].get<double>()) > 0 ? std::string("∞ (the offset persists)") : std::string("none");
    };
    row("ISE, unit y* / load step", ise("setpoint_step") + " / " + ise("load_step") + "  (Σ e², noise-free, from rest)");
  }
  if (j["margins"].is_null()) {
    row("margins", "none: " + j["margins_note"].get<std::string>());
  } else {
    const auto& m = j["margins"];
    auto num = [&](const char* k) { return m[k].is_null() ? std::numeric_limits<double>::infinity() : m[k].get<double>(); };
    row("gain margin", std::isfinite(num("gain_margin"))
                           ? g(num("gain_margin"), "%.4g") + " (" + g(num("gain_margin_db"), "%.3g") + " dB) at ω = " +
                                 g(num("phase_crossover"), "%.4g") + " rad/sample"
                           : "∞ (no phase crossover)");
    row("lower gain margin", num("gain_margin_lower") > 0.0
                                 ? g(num("gain_margin_lower"), "%.5g") + " (" + g(num("gain_margin_lower_db"), "%.3g") +
                                       " dB) at ω = " + g(num("gain_margin_lower_crossover"), "%.4g") +
                                       " rad/sample: cutting the loop gain below it destabilises the loop"
                                 : m["gain_margin_lower_note"].get<std::string>());
    row("phase margin", std::isfinite(num("phase_margin_deg"))
                            ? g(num("phase_margin_deg"), "%.4g") + "° at ω = " + g(num("gain_crossover"), "%.4g") + " rad/sample"
                            : "∞ (no gain crossover)");
    std::string dm = m.contains("delay_margin_note") ? m["delay_margin_note"].get<std::string>() : "∞";
    if (std::isfinite(num("delay_margin"))) {
      dm = g(num("delay_margin"), "%.4g") + " samples" +
           (m.contains("delay_margin_s") ? " (" + g(num("delay_margin_s"), "%.4g") + " s)" : std::string()) +
           ": survives " + g(num("delay_margin_samples"), "%.0f") + " extra sample(s) of plant delay";
      if (m.contains("delay_margin_verified"))
        dm += m["delay_margin_verified"].get<bool>() ? " (checked on the eigenvalues)" : " (NOT confirmed by the eigenvalues)";
    }
    row("delay margin", dm);
    row("Ms = max|S|", g(num("ms"), "%.10g") + " at ω = " + g(num("ms_omega"), "%.4g") + " rad/sample  (S = 1/(1 + L))");
    row("Mt = max|T|", g(num("mt"), "%.10g") + " at ω = " + g(num("mt_omega"), "%.4g") + " rad/sample  (T = L/(1 + L))");
  }
  if (j.contains("expected")) {
    std::string x;
    for (auto it = j["expected"].begin(); it != j["expected"].end(); ++it)
      x += (x.empty() ? "" : ", ") + it.key() + " = " + g(it.value().get<double>(), "%.5g");
    const MetricsWindow w = metrics_window(e);
    row("expected metrics", x + "  (over samples " + std::to_string(w.start) + " … " + std::to_string(w.end - 1) + ")");
  }
}
}  // namespace

namespace {

// The whole analysis of one experiment: its predictor's innovation model and its closed loop.
struct CellAnalysis {
  nlohmann::json out;
  std::string no_innovation;  // why the predictor has no innovation form
};

CellAnalysis analyze_one(const Experiment& e) {
  CellAnalysis a;
  try {
    a.out = analyze_predictor(e);
  } catch (const Error& ex) {  // a predictor without an innovation form: the closed loop still has its analysis
    a.out["predictor"] = e.predictor.entry->name;
    a.out["innovation"] = nullptr;
    a.no_innovation = ex.what();
    a.out["innovation_note"] = a.no_innovation;
  }
  a.out["closed_loop"] = closed_loop_json(e, analyze_exactly(e, ExactDepth::expected));
  return a;
}

void print_one(const Experiment& e, const CellAnalysis& a) {
  if (a.no_innovation.empty())
    print_predictor(e, a.out);
  else
    std::printf("%s: %s\n", e.name.c_str(), a.no_innovation.c_str());
  std::printf("\n");
  print_closed_loop(e, a.out["closed_loop"]);
}

std::string coordinates_text(const nlohmann::json& coords) {
  std::string s;
  for (auto it = coords.begin(); it != coords.end(); ++it)
    s += (s.empty() ? "" : ", ") + it.key() + " = " + (it.value().is_string() ? it.value().get<std::string>() : it.value().dump());
  return s;
}

// --where axis=value, each value read as TOML (a number, a bool, a list), else as the label it spells.
nlohmann::json parse_where(const std::vector<std::string>& where, const Grid& grid) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& w : where) {
    const auto eq = w.find('=');
    if (eq == std::string::npos || eq == 0)
      throw ConfigError("--where " + w + ": expected axis=value, e.g. --where predictor=KFP");
    const std::string axis = w.substr(0, eq), text = w.substr(eq + 1);
    if (std::find(grid.axes.begin(), grid.axes.end(), axis) == grid.axes.end()) {
      std::string axes;
      for (const auto& x : grid.axes) axes += (axes.empty() ? "" : ", ") + x;
      const std::string near = did_you_mean(axis, grid.axes);
      throw ConfigError("--where " + w + ": '" + axis + "' is no axis of the grid" +
                        (near.empty() ? "" : "; did you mean '" + near + "'?") + " (its axes: " + axes + ")");
    }
    nlohmann::json value = text;
    try {
      const toml::table t = toml::parse("v = " + text);
      if (const toml::node* n = t.get("v"); n && !n->is_table()) value = toml_to_json(*n);
    } catch (const toml::parse_error&) {
    }
    out[axis] = value;
  }
  return out;
}

// The cells a selection names: --cell N, or those whose coordinates match --where; every cell without one.
std::vector<std::size_t> selected_cells(const Grid& grid, const AnalyzeSelection& select) {
  const std::size_t n = grid.cells.size();
  if (select.cell) {
    if (*select.cell < 0 || static_cast<std::size_t>(*select.cell) >= n)
      throw ConfigError("--cell " + std::to_string(*select.cell) + ": the grid has " + std::to_string(n) +
                        " cell(s), numbered 0 … " + std::to_string(n - 1) + " (as in cells.csv)");
    return {static_cast<std::size_t>(*select.cell)};
  }
  std::vector<std::size_t> all(n);
  for (std::size_t c = 0; c < n; ++c) all[c] = c;
  if (select.where.empty()) return all;
  const nlohmann::json where = parse_where(select.where, grid);
  std::vector<std::size_t> found = select_cells(grid, where);
  if (found.empty()) {
    std::string values;
    for (auto it = where.begin(); it != where.end(); ++it) {
      std::vector<std::string> seen;
      for (const auto& c : grid.cells) {
        if (!c.coords.contains(it.key())) continue;
        const std::string v = c.coords.at(it.key()).dump();
        if (std::find(seen.begin(), seen.end(), v) == seen.end()) seen.push_back(v);
      }
      std::string list;
      for (const auto& v : seen) list += (list.empty() ? "" : ", ") + v;
      values += (values.empty() ? "" : "; ") + it.key() + ": " + list;
    }
    throw ConfigError("--where " + where.dump() + ": no cell of the grid has these coordinates (" + values + ")");
  }
  return found;
}

// The columns a terminal gives `text` (UTF-8: one per character, as ∞ and ° are).
std::size_t display_width(const std::string& text) {
  return static_cast<std::size_t>(std::count_if(text.begin(), text.end(), [](char c) { return (c & 0xC0) != 0x80; }));
}

// One line a cell: its coordinates and what its closed loop's analysis says, in aligned columns.
void print_cell_table(const std::string& name, const Grid& grid, const std::vector<std::size_t>& which,
                      const std::vector<nlohmann::json>& loops) {
  std::printf("%s: %zu cells of %zu, each cell's closed loop (one cell in full: --cell N or --where axis=value)\n",
              name.c_str(), which.size(), grid.cells.size());
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> head = {"cell"};
  head.insert(head.end(), grid.axes.begin(), grid.axes.end());
  const std::size_t analysis_from = head.size();
  for (const char* h : {"spectral radius", "stable", "var(e)", "offset, unit load", "gain margin", "phase margin"})
    head.emplace_back(h);
  rows.push_back(head);
  std::vector<std::string> notes(which.size() + 1);  // a cell that is not linear: why, after its coordinates
  auto number = [](const nlohmann::json& v, const char* fmt = "%.6g") {
    return v.is_number() ? g(v.get<double>(), fmt) : std::string("none");
  };
  for (std::size_t i = 0; i < which.size(); ++i) {
    const auto& coords = grid.cells[which[i]].coords;
    std::vector<std::string> row = {std::to_string(which[i])};
    for (const auto& axis : grid.axes)  // a choice's sub-axis is no coordinate of the other choices' cells
      row.push_back(!coords.contains(axis)        ? std::string("—")
                    : coords.at(axis).is_string() ? coords.at(axis).get<std::string>()
                                                  : coords.at(axis).dump());
    const nlohmann::json& j = loops[i];
    if (!j["linear"].get<bool>()) {
      notes[i + 1] = "not linear (Monte Carlo only): " + j["not_linear"][0].get<std::string>();
    } else {
      const bool stable = j["stable"].get<bool>(), bounded = j.value("outputs_bounded", false);
      const bool figures = stable || bounded;
      const nlohmann::json none;
      const auto& m = j["margins"];
      row.push_back(number(j["spectral_radius"]));
      row.emplace_back(stable ? "yes" : bounded ? "outputs bounded" : "NO");
      row.push_back(figures ? number(j["stationary_variance"].value("e", none)) : "none");
      row.push_back(figures ? number(j["offsets"].value("load_step", none)) : "none");
      row.push_back(!m.is_object() ? "none" : m["gain_margin"].is_null() ? "∞" : number(m["gain_margin"], "%.4g"));
      row.push_back(!m.is_object()                ? "none"
                    : m["phase_margin_deg"].is_null() ? "∞"
                                                      : number(m["phase_margin_deg"], "%.4g") + "°");
    }
    rows.push_back(std::move(row));
  }
  std::vector<std::size_t> width(head.size(), 0);
  for (const auto& r : rows)
    for (std::size_t k = 0; k < r.size(); ++k) width[k] = std::max(width[k], display_width(r[k]));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    std::string line = " ";
    for (std::size_t k = 0; k < rows[i].size(); ++k) {
      if (k == analysis_from) line += "  |";
      line += "  " + rows[i][k] + std::string(width[k] - display_width(rows[i][k]), ' ');
    }
    if (!notes[i].empty()) line += "  |  " + notes[i];
    while (!line.empty() && line.back() == ' ') line.pop_back();
    std::printf("%s\n", line.c_str());
  }
}

}  // namespace

int command_analyze(const RunOptions& opt, bool json, const AnalyzeSelection& select, const CommonOptions& common) {
  const PluginRegistry reg = load_registry(common);
  const ExperimentDocument doc = load_document(opt);
  const Grid grid = expand_grid(doc);
  doc.check_replaced_sections(reg);
  const bool is_grid = !grid.axes.empty();
  if (!is_grid && (select.cell || !select.where.empty()) && !(select.cell && *select.cell == 0))
    throw ConfigError(opt.file.string() + ": --cell and --where choose a cell of a grid, and this file has no [grid] "
                                          "(its one cell is 0)");
  const std::vector<std::size_t> which = is_grid ? selected_cells(grid, select) : std::vector<std::size_t>{0};
  if (which.size() == 1) {  // one cell: its whole analysis, as for a file of one cell
    const Experiment e = grid.cells[which[0]].document().resolve(reg);
    CellAnalysis a = analyze_one(e);
    if (is_grid) {
      a.out["cell"] = which[0];
      a.out["axes"] = grid.cells[which[0]].coords;
    }
    if (json) {
      std::cout << a.out.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
      return exit_ok;
    }
    if (is_grid)
      std::printf("%s: cell %zu of %zu: %s\n\n", e.name.c_str(), which[0], grid.cells.size(),
                  coordinates_text(grid.cells[which[0]].coords).c_str());
    print_one(e, a);
    return exit_ok;
  }
  // several cells: each one's closed loop (every cell resolved first, so that a bad one stops before any output)
  std::vector<std::unique_ptr<Experiment>> experiments(which.size());
  for (std::size_t i = 0; i < which.size(); ++i)
    experiments[i] = std::make_unique<Experiment>(grid.cells[which[i]].document().resolve(reg));
  std::vector<nlohmann::json> loops(which.size());
  for (std::size_t i = 0; i < which.size(); ++i)
    loops[i] = closed_loop_json(*experiments[i], analyze_exactly(*experiments[i], ExactDepth::expected));
  if (json) {
    nlohmann::json out = {{"cells", nlohmann::json::array()}};
    for (std::size_t i = 0; i < which.size(); ++i)
      out["cells"].push_back({{"cell", which[i]}, {"axes", grid.cells[which[i]].coords}, {"closed_loop", loops[i]}});
    std::cout << out.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
    return exit_ok;
  }
  print_cell_table(experiments.front()->name, grid, which, loops);
  return exit_ok;
}

}  // namespace delaylab::cli
