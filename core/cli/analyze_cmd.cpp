// `delaylab analyze`: prints the predictor's innovation model
// (analyze_predictor, core/src/host/analysis.hpp) and the exact closed-loop
// analysis (closed_loop_json, exact.hpp) as an aligned report, or as JSON
// with --json (the predictor's keys, and "closed_loop").
#include "common.hpp"

#include "analysis.hpp"
#include "exact.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>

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
  if (!j["stable"].get<bool>() && !bounded) return;
  const auto& v = j["stationary_variance"];
  auto var = [&](const char* k) { return v[k].is_null() ? std::string("none") : g(v[k].get<double>()); };
  if (j.contains("not_stationary")) row("stationary variances", "none: " + j["not_stationary"].get<std::string>());
  else
    row("stationary variances", "e = y* − y: " + var("e") + ", e_true: " + var("e_true") + ", u: " + var("u") +
                                    ", Δu: " + var("du") + ", d-step prediction error: " + var("pred"));
  const auto& o = j["offsets"];
  row("offset, unit y* step", o["setpoint_step"].is_null() ? "none" : g(o["setpoint_step"].get<double>()) + "  (e(∞))");
  row("offset, unit load step", o["load_step"].is_null() ? "none" : g(o["load_step"].get<double>()) + "  (e(∞) after ξ = 1)");
  if (j["margins"].is_null()) {
    row("margins", "none: " + j["margins_note"].get<std::string>());
  } else {
    const auto& m = j["margins"];
    auto num = [&](const char* k) { return m[k].is_null() ? std::numeric_limits<double>::infinity() : m[k].get<double>(); };
    row("gain margin", std::isfinite(num("gain_margin"))
                           ? g(num("gain_margin"), "%.4g") + " (" + g(num("gain_margin_db"), "%.3g") + " dB) at ω = " +
                                 g(num("phase_crossover"), "%.4g") + " rad/sample"
                           : "∞ (no phase crossover)");
    row("phase margin", std::isfinite(num("phase_margin_deg"))
                            ? g(num("phase_margin_deg"), "%.4g") + "° at ω = " + g(num("gain_crossover"), "%.4g") + " rad/sample"
                            : "∞ (no gain crossover)");
    std::string dm = "∞";
    if (std::isfinite(num("delay_margin"))) {
      dm = g(num("delay_margin"), "%.4g") + " samples: survives " + g(num("delay_margin_samples"), "%.0f") +
           " extra sample(s) of plant delay";
      if (m.contains("delay_margin_verified"))
        dm += m["delay_margin_verified"].get<bool>() ? " (checked on the eigenvalues)" : " (NOT confirmed by the eigenvalues)";
    }
    row("delay margin", dm);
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

int command_analyze(const RunOptions& opt, bool json, const CommonOptions& common) {
  const PluginRegistry reg = load_registry(common);
  const Experiment e = load_document(opt).resolve(reg);
  nlohmann::json out;
  std::string no_innovation;
  try {
    out = analyze_predictor(e);
  } catch (const Error& ex) {  // a predictor without an innovation form: the closed loop still has its analysis
    out["predictor"] = e.predictor.entry->name;
    out["innovation"] = nullptr;
    no_innovation = ex.what();
    out["innovation_note"] = no_innovation;
  }
  const ExactAnalysis exact = analyze_exactly(e, ExactDepth::expected);
  out["closed_loop"] = closed_loop_json(e, exact);
  if (json) {
    std::cout << out.dump(2) << '\n';
    return exit_ok;
  }
  if (no_innovation.empty())
    print_predictor(e, out);
  else
    std::printf("%s: %s\n", e.name.c_str(), no_innovation.c_str());
  std::printf("\n");
  print_closed_loop(e, out["closed_loop"]);
  return exit_ok;
}

}  // namespace delaylab::cli
