// `delaylab analyze`: prints analyze_predictor() (core/src/host/analysis.hpp)
// as an aligned report, or as JSON with --json.
#include "common.hpp"

#include "analysis.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>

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

int command_analyze(const RunOptions& opt, bool json, const CommonOptions& common) {
  const PluginRegistry reg = load_registry(common);
  const Experiment e = load_document(opt).resolve(reg);
  const nlohmann::json out = analyze_predictor(e);
  const std::string name = out["predictor"].get<std::string>();
  const ArxModel& m = e.design_model;
  FilterTransferFunction gf;
  gf.num = out["gf"]["num"].get<std::vector<double>>();
  gf.den = out["gf"]["den"].get<std::vector<double>>();
  for (const auto& z : out["filter_poles"]) gf.poles.emplace_back(z[0].get<double>(), z[1].get<double>());
  if (json) {
    std::cout << out.dump(2) << '\n';
    return exit_ok;
  }
  auto row = [](const std::string& k, const std::string& v) { std::printf("  %-22s %s\n", k.c_str(), v.c_str()); };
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
  if (out["kalman_gain"].is_array()) {
    std::string l;
    for (double v : out["kalman_gain"]) {
      std::snprintf(b, sizeof b, "%s%.6g", l.empty() ? "" : ", ", v);
      l += b;
    }
    row("Kalman gain L", "[" + l + "]" + (name == "mkfp" ? "  (x_p first)" : ""));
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
  return exit_ok;
}

}  // namespace delaylab::cli
