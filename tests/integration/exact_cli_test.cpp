// The exact analysis and divergence as a user meets them, through the CLI:
// the issue's own reproducers (a diverging Smith + PI loop was "ok" with
// var_e = 0), `analyze`'s closed-loop section, and a grid with method =
// "exact" that simulates nothing and reports its stability boundary.
#include "cli_runner.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {
fs::path example(const std::string& name) { return itest::source_dir() / "../../experiments/examples" / name; }
fs::path paper(const std::string& name) { return itest::source_dir() / "../../experiments/walgama1989" / name; }
nlohmann::json summary(const fs::path& dir) { return nlohmann::json::parse(itest::read_text(dir / "summary.json")); }
}  // namespace

TEST_CASE("exact cli: a diverging loop is a failed run, exit 1, never a finite variance", "[exact]") {
  for (const char* kp : {"-40", "30"}) {
    INFO("Kp = " << kp);
    const fs::path out = itest::fresh_dir(std::string("exact_diverge_") + kp) / "out";
    const auto r = itest::delaylab({"run", example("smith-pi.toml").string(), "--set", std::string("controller.kp=") + kp,
                                    "--out", out.string(), "--quiet"});
    INFO(r.err);
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.err, Contains("diverged at sample") && Contains("divergence bound"));
    const auto s = summary(out);
    CHECK(s["status"]["failed"] == 1);
    CHECK(s["failures"][0]["status"] == "diverged");
    CHECK(s["metrics"]["var_e"].is_null());
    // the analysis knew before it ran
    CHECK_THAT(r.err, Contains("unstable (exact analysis"));
    CHECK(s["cells"][0]["exact"]["stable"] == false);
  }
}

TEST_CASE("exact cli: analyze prints the closed loop, its variances, offsets and margins", "[exact]") {
  const auto r = itest::delaylab({"analyze", example("smith-pi.toml").string()});
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Contains("the closed loop") && Contains("spectral radius") && Contains("stationary variances") &&
                        Contains("gain margin") && Contains("phase margin") &&
                        Contains("checked on the eigenvalues"));
  const auto j = itest::delaylab({"analyze", example("kfp-pi.toml").string(), "--json"});
  REQUIRE(j.exit_code == 0);
  const auto a = nlohmann::json::parse(j.out);
  CHECK(a["closed_loop"]["stable"] == true);
  CHECK(a["closed_loop"]["stationary_variance"]["e"].get<double>() > 0.1);
  CHECK(a["closed_loop"]["offsets"]["load_step"].get<double>() < -1.0);  // the KFP's G_F(1) ≠ 1 (Eq. 26)
  CHECK(a["riccati_size"] == 4);
  CHECK_THAT(itest::delaylab({"analyze", example("kfp-pi.toml").string()}).out, Contains("Riccati solution M"));
  // a plugin that is not linear is named, with why
  const auto tv = itest::delaylab({"analyze", example("kfp-pi.toml").string(), "--set", "predictor.mode=time-varying"});
  REQUIRE(tv.exit_code == 0);
  CHECK_THAT(tv.out, Contains("not analysed exactly") && Contains("predictor 'kfp'") && Contains("time-varying"));
}

TEST_CASE("exact cli: method = exact simulates no linear cell and finds the stability boundary", "[exact]") {
  const fs::path out = itest::fresh_dir("exact_boundary") / "out";
  const auto r = itest::delaylab({"run", paper("fig17-stability-boundary.toml").string(), "--out", out.string()});
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  const auto s = summary(out);
  CHECK(s["status"]["runs"] == 0);
  CHECK(s["exact"]["analysed_cells"] == s["cells"].size());
  // a cell analysed instead of simulated ran no runs, and has no Monte Carlo metrics to list
  for (const auto& c : s["cells"]) {
    CHECK(c["runs"] == 0);
    CHECK(c["exact"]["analysed_instead_of_simulated"] == true);
    CHECK_FALSE(c["metrics"].contains("var_e"));
    CHECK(c["metrics"]["exact_spectral_radius"]["n"] == 1);
  }
  CHECK_FALSE(fs::exists(out / "results.sqlite"));  // no runs to keep
  bool found = false;
  for (const auto& b : s["exact"]["boundaries"])
    if (b["axis"] == "predictor.rw_over_rv" && b["where"]["predictor"] == "MKFP" && b["where"]["controller"] == "Eq32" &&
        b["where"]["model.gain_factor"] == 0.8) {
      found = true;
      CHECK(b["boundary"].get<double>() == Approx(0.545).epsilon(0.01));
    }
  CHECK(found);
  // cells.csv: one row a cell, status exact, the exact columns filled
  std::ifstream csv(out / "cells.csv");
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  CHECK_THAT(header, Contains("exact_spectral_radius") && Contains("exact_delay_margin"));
  CHECK_THAT(row, Contains(",exact,"));
}

TEST_CASE("exact cli: an exact metric or a stability claim that cannot be evaluated is refused before anything runs", "[exact]") {
  const fs::path dir = itest::fresh_dir("exact_refusals");
  const std::string base = itest::read_text(example("smith-pi.toml"));
  struct Case {
    std::string append, says;
  };
  const std::vector<Case> cases = {
      {"[[expect]]\nname = \"x\"\nleft = { metric = \"exact_var_e\" }\nop = \"<\"\nvalue = 1.0\n",
       "needs [experiment] method = \"exact\" or \"both\""},
      {"[[expect]]\nname = \"x\"\nleft = { metric = \"expected_var_e\" }\nop = \"<\"\nvalue = 1.0\n",
       "needs [experiment] method = \"both\""},
      {"[[expect]]\nname = \"x\"\nkind = \"stable\"\nop = \"<\"\n", "not a key of kind = \"stable\""},
      {"[[expect]]\nname = \"x\"\nkind = \"steady\"\n", "\"stable\" or \"unstable\""},
  };
  for (const auto& c : cases) {
    const fs::path file = dir / "x.toml";
    { std::ofstream(file) << base << "\n" << c.append; }
    const auto r = itest::delaylab({"validate", file.string()});
    INFO(c.append << r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("x.toml:") && Contains(c.says));
  }
}

TEST_CASE("exact cli: with method = exact, the cells a timeseries plot draws are simulated, so the plot has its run", "[exact]") {
  // a one-cell experiment's default response figure needs a run of its cell
  const fs::path out = itest::fresh_dir("exact_response") / "out";
  const auto r = itest::delaylab({"run", example("smith-pi.toml").string(), "--set", "experiment.method=\"exact\"",
                                  "--out", out.string(), "--quiet"});
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(fs::exists(out / "response.png"));
  const auto s = summary(out);
  CHECK(s["cells"][0]["runs"] == 1);
  CHECK(s["cells"][0]["exact"]["analysed_instead_of_simulated"] == false);
  CHECK(s["cells"][0]["metrics"].contains("exact_var_e"));
}

TEST_CASE("exact cli: a plot with more lines than it can tell apart is refused by validate, not after the runs", "[exact]") {
  // fig17's spectral-radius plot, swept over the gain factor instead: one line for each of its Rw/Rv values
  std::string text = itest::read_text(paper("fig17-stability-boundary.toml"));
  const std::string from = "where = { controller = \"Eq32\", \"model.gain_factor\" = 0.8 }\nx = \"predictor.rw_over_rv\"";
  const auto at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), "where = { controller = \"Eq32\" }\nx = \"model.gain_factor\"");
  const fs::path dir = itest::fresh_dir("exact_many_lines");
  { std::ofstream(dir / "x.toml") << text; }
  for (const char* command : {"validate", "run"}) {
    std::vector<std::string> args = {command, (dir / "x.toml").string()};
    if (std::string(command) == "run") args.insert(args.end(), {"--out", (dir / "out").string(), "--quiet"});
    const auto r = itest::delaylab(args);
    INFO(command << ": " << r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("x.toml:") && Contains("plot 'fig17-spectral-radius'.x") &&
                          Contains("lines over x = model.gain_factor") && Contains("at most 8"));
    CHECK_FALSE(fs::exists(dir / "out"));
  }
}

TEST_CASE("exact cli: a loop stable only to rounding has no stationary variance and no error", "[exact]") {
  // α = 1e-320 puts the Smith predictor's filter pole at 1 − 1e-320, which is 1 in double precision
  const fs::path out = itest::fresh_dir("exact_rounding") / "out";
  const auto a = itest::delaylab({"analyze", example("smith-pi.toml").string(), "--set", "predictor.alpha=1e-320", "--json"});
  INFO(a.err);
  REQUIRE(a.exit_code == 0);
  const auto j = nlohmann::json::parse(a.out);
  CHECK_THAT(j["closed_loop"].dump(), Contains("stationary variances do not converge") || Contains("unstable"));
  const auto r = itest::delaylab({"run", example("smith-pi.toml").string(), "--set", "predictor.alpha=1e-320",
                                  "--set", "experiment.method=\"exact\"", "--out", out.string(), "--quiet"});
  INFO(r.err);
  CHECK(r.exit_code != 2);
  const auto m = summary(out)["cells"][0]["metrics"];
  CHECK((!m.contains("exact_var_e") || m["exact_var_e"]["mean"].is_null()));
}

TEST_CASE("exact cli: a 10^6-sample noise-free window keeps its digits on both sides of the check", "[exact]") {
  // Issue 23 §4: with a set point and a load that stay, the one-pass formula
  // lost 7e-8 (Monte Carlo) and 4e-7 (expected) of var_u, differently on each side
  const fs::path out = itest::fresh_dir("exact_long_window") / "out";
  const auto r = itest::delaylab({"run", example("smith-pi.toml").string(), "--set", "experiment.samples=1000000",
                                  "--set", "plant.process_noise_variance=0", "--set", "plant.measurement_noise_variance=0",
                                  "--set", "experiment.method=both", "--out", out.string(), "--quiet"});
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto s = summary(out);
  const auto& m = s["metrics"];
  for (const char* metric : {"var_e", "var_u", "var_du", "var_pred", "ise"}) {
    const double mc = m[metric].get<double>(), expected = m[std::string("expected_") + metric].get<double>();
    INFO(metric << ": Monte Carlo " << mc << ", expected " << expected);
    CHECK(std::fabs(mc - expected) <= 1e-11 * std::fabs(expected));
  }
  CHECK(s["exact"]["check"]["compared"].get<int>() >= 8);
  CHECK(s["exact"]["check"]["flagged"] == 0);
  CHECK(s["exact"]["check"]["outside_own_interval"] == 0);
}

TEST_CASE("exact cli: a metric whose sums overflow is +inf or its value, never 0 or NaN", "[exact]") {
  // Issue 24 §5: a white load of variance 1e306 made expected_var_e/u/du 0
  // (the check compared nothing); 1e308 made the runs' ise NaN in runs marked ok
  const fs::path dir = itest::fresh_dir("exact_overflow");
  for (const char* variance : {"1e306", "1e308"}) {
    INFO("white load of variance " << variance);
    const fs::path file = dir / (std::string("white") + variance + ".toml");
    std::ofstream(file) << "[experiment]\nname = \"white\"\nsamples = 300\nmethod = \"both\"\nreplicates = 3\n"
                           "[plant]\nplugin = \"arx\"\na = [-0.9321]\nb = [-0.1717]\ndelay = 3\n"
                           "[predictor]\nplugin = \"smith\"\n[controller]\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\n"
                           "[[disturbance]]\nplugin = \"white\"\nvariance = "
                        << variance << "\n";
    const fs::path out = dir / (std::string("out") + variance);
    const auto r = itest::delaylab({"run", file.string(), "--out", out.string(), "--quiet"});
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    // the cell's ise is +∞ (null in JSON) over all its 3 runs: none left out
    CHECK(summary(out)["cells"][0]["metrics"]["ise"]["n"] == 3);
    // cells.csv writes every value, ∞ as "inf": no run's metric is NaN or 0
    const std::string cells = itest::read_text(out / "cells.csv");
    std::istringstream lines(cells);
    std::string header, row;
    std::getline(lines, header);
    std::vector<std::string> names;
    for (std::istringstream h(header); std::getline(h, row, ',');) names.push_back(row);
    while (std::getline(lines, row)) {
      std::vector<std::string> fields;
      for (std::istringstream f(row); std::getline(f, header, ',');) fields.push_back(header);
      for (std::size_t i = 0; i < fields.size() && i < names.size(); ++i) {
        const std::string& name = names[i];
        const bool variance_like = name.rfind("var_", 0) == 0 || name == "ise" || name.rfind("expected_var", 0) == 0 ||
                                   name == "expected_ise";
        if (!variance_like) continue;
        INFO(name << " = " << fields[i]);
        CHECK(fields[i] != "nan");
        CHECK((fields[i] == "inf" || std::stod(fields[i]) > 1e300));
      }
    }
  }
}

TEST_CASE("exact cli: a continuous plant that cannot be sampled to double precision is refused, and a fast lag is sampled right", "[exact]") {
  // Issue 24 §5: tf 1/(s+1)^40 sampled to a static gain of 1.038, 1/(s+1)^60
  // to a plant that never responds; fopdt τ = 1e-17 s at Ts = 1 s to 0.27 for K = 2
  const fs::path dir = itest::fresh_dir("sampling_check");
  const std::string loop = "[predictor]\nplugin = \"smith\"\n[controller]\nplugin = \"pid\"\nkp = 0.2\nti = 3\n"
                           "[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n";
  for (int order : {40, 60}) {
    std::vector<double> den = {1.0};  // (s + 1)^order
    for (int k = 0; k < order; ++k) {
      std::vector<double> next(den.size() + 1, 0.0);
      for (std::size_t i = 0; i < den.size(); ++i) {
        next[i] += den[i];
        next[i + 1] += den[i];
      }
      den = next;
    }
    std::ostringstream text;
    text.precision(17);
    text << "[experiment]\nname = \"tf\"\nsamples = 400\n[plant]\nplugin = \"tf\"\nts = 1.0\nden = [";
    for (std::size_t i = 0; i < den.size(); ++i) text << (i ? ", " : "") << den[i];
    text << "]\n" << loop;
    const fs::path file = dir / ("tf" + std::to_string(order) + ".toml");
    std::ofstream(file) << text.str();
    for (const char* command : {"validate", "run"}) {
      INFO(command << " 1/(s+1)^" << order);
      std::vector<std::string> args = {command, file.string()};
      if (std::string(command) == "run") args.insert(args.end(), {"--out", (dir / ("out" + std::to_string(order))).string(), "--quiet"});
      const auto r = itest::delaylab(args);
      INFO(r.err);
      CHECK(r.exit_code == 2);
      CHECK_THAT(r.err, Contains(file.filename().string() + ":7:") && Contains("plant.den") && Contains("double precision"));
    }
    CHECK_FALSE(fs::exists(dir / ("out" + std::to_string(order))));
  }
  const fs::path fast = dir / "fast.toml";
  std::ofstream(fast) << "[experiment]\nname = \"fast\"\nsamples = 300\n[plant]\nplugin = \"fopdt\"\ngain = 2.0\ntau = 1e-17\n"
                         "theta = 3.0\nts = 1.0\n"
                      << loop;
  const auto r = itest::delaylab({"run", fast.string(), "--out", (dir / "fast").string(), "--quiet"});
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  // at rest after the unit set-point step, u = y*/K = 0.5
  const std::string trace = itest::read_text(dir / "fast" / "trace.csv");
  std::istringstream lines(trace);
  std::string header, row, last;
  std::getline(lines, header);
  while (std::getline(lines, row))
    if (!row.empty()) last = row;
  std::vector<std::string> names, fields;
  for (std::istringstream h(header); std::getline(h, row, ',');) names.push_back(row);
  for (std::istringstream f(last); std::getline(f, row, ',');) fields.push_back(row);
  const auto u = std::find(names.begin(), names.end(), "u");
  REQUIRE(u != names.end());
  CHECK(std::stod(fields[std::size_t(u - names.begin())]) == Approx(0.5).epsilon(1e-9));
}

// issue 23 §3: the margins a control engineer reads, as `analyze` prints them and a claim reads them
TEST_CASE("exact cli: analyze reports both gain margins, Ms and Mt, and says when the delay margin is infinite", "[exact]") {
  const fs::path dir = itest::fresh_dir("exact_margins");
  // KFP (Rw/Rv = 0.01) + PI on the paper's first-order plant: no gain crossover
  const auto j = itest::delaylab({"analyze", example("kfp-pi.toml").string(), "--json"});
  INFO(j.err);
  REQUIRE(j.exit_code == 0);
  const auto m = nlohmann::json::parse(j.out)["closed_loop"]["margins"];
  INFO(m.dump(2));
  CHECK(m["ms"].get<double>() == Approx(1.1082122130).epsilon(0).margin(1e-9));
  CHECK(m["ms_omega"].get<double>() == Approx(0.2297).epsilon(0).margin(1e-4));
  CHECK(m["mt"].get<double>() > 0.0);  // |L| < 1 everywhere: no integrator in L, |T| < 1
  CHECK(m.contains("mt_omega"));
  CHECK(m["delay_margin"].is_null());
  CHECK_THAT(m["delay_margin_note"].get<std::string>(), Contains("infinite"));
  const auto h = itest::delaylab({"analyze", example("kfp-pi.toml").string()});
  CHECK_THAT(h.out, Contains("Ms = max|S|") && Contains("1.108212213") && Contains("Mt = max|T|") &&
                        Contains("infinite"));
  // the Smith predictor (α = 1) + PI: Ms = 1.4883939153 at ω = 0.4643
  const auto s = itest::delaylab({"analyze", example("smith-pi.toml").string(), "--json"});
  REQUIRE(s.exit_code == 0);
  const auto sm = nlohmann::json::parse(s.out)["closed_loop"]["margins"];
  CHECK(sm["ms"].get<double>() == Approx(1.4883939153).epsilon(0).margin(1e-9));
  CHECK(sm["ms_omega"].get<double>() == Approx(0.4643).epsilon(0).margin(1e-4));
  // KFP + Eq. 31 on the second-order plant: conditionally stable, a lower gain margin of 0.76911
  const fs::path file = dir / "kfp-eq31.toml";
  {
    std::ofstream(file) << "[experiment]\nname = \"kfp-eq31\"\nsamples = 300\n"
                           "[plant]\nplugin = \"arx\"\na = [-1.8954, 0.8981]\nb = [0.7975, -0.7758]\ndelay = 3\n"
                           "[predictor]\nplugin = \"kfp\"\nrw_over_rv = 1.0\n[controller]\nplugin = \"predictive\"\n"
                           "[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n";
  }
  const auto c = itest::delaylab({"analyze", file.string(), "--json"});
  INFO(c.err);
  REQUIRE(c.exit_code == 0);
  const auto cm = nlohmann::json::parse(c.out)["closed_loop"]["margins"];
  CHECK(cm["gain_margin_lower"].get<double>() == Approx(0.76911).epsilon(1e-5));
  CHECK(cm["gain_margin_lower_db"].get<double>() < 0.0);
  const auto ch = itest::delaylab({"analyze", file.string()});
  CHECK_THAT(ch.out, Contains("lower gain margin") && Contains("0.7691"));
}

TEST_CASE("exact cli: the new margins are metrics a claim can read", "[exact]") {
  const fs::path dir = itest::fresh_dir("exact_margin_claims");
  const std::string base = itest::read_text(example("kfp-pi.toml"));
  const fs::path file = dir / "x.toml";
  {
    std::ofstream(file) << base << "\n[[expect]]\nname = \"robust\"\nleft = { metric = \"exact_ms\" }\nop = \"<\"\nvalue = 1.2\n"
                        << "\n[[expect]]\nname = \"mt\"\nleft = { metric = \"exact_mt\" }\nop = \"<\"\nvalue = 2.0\n"
                        << "\n[[expect]]\nname = \"lower\"\nleft = { metric = \"exact_gain_margin_lower\" }\nop = \"<\"\nvalue = 1.0\n";
  }
  const fs::path out = dir / "out";
  const auto r = itest::delaylab({"run", file.string(), "--set", "experiment.method=\"exact\"", "--out", out.string(), "--quiet"});
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  const auto s = summary(out);
  CHECK(s["cells"][0]["metrics"]["exact_ms"]["mean"].get<double>() == Approx(1.1082122130).epsilon(0).margin(1e-9));
  CHECK(s["cells"][0]["metrics"].contains("exact_ms_omega"));
  CHECK(s["cells"][0]["metrics"].contains("exact_delay_margin_s"));
}

// issue 23 §4: Figs. 16-17's boundary to the digits printed, with the radius at the printed value
TEST_CASE("exact cli: a stability boundary is refined to 1e-12 and its radius is the one at the printed value", "[exact]") {
  const fs::path out = itest::fresh_dir("exact_boundary_digits") / "out";
  const auto r = itest::delaylab({"run", paper("fig17-stability-boundary.toml").string(), "--out", out.string()});
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  const auto s = summary(out);
  double boundary = 0, radius = 0;
  for (const auto& b : s["exact"]["boundaries"])
    if (b["axis"] == "predictor.rw_over_rv" && b["where"]["predictor"] == "MKFP" && b["where"]["controller"] == "Eq32" &&
        b["where"]["model.gain_factor"] == 0.8)
      boundary = b["boundary"].get<double>(), radius = b["spectral_radius_at_boundary"].get<double>();
  CHECK(boundary == Approx(0.544919886492).epsilon(0).margin(1e-9));
  // every boundary of the grid (32 of them): its radius is 1 to rounding where it is printed
  CHECK(s["exact"]["boundaries"].size() == 32);
  for (const auto& b : s["exact"]["boundaries"]) {
    INFO(b.dump());
    CHECK(std::fabs(b["spectral_radius_at_boundary"].get<double>() - 1.0) < 1e-11);
  }
  CHECK(radius == Approx(1.0).epsilon(0).margin(1e-10));
  CHECK_THAT(r.out, Contains("spectral radius there"));
  // the radius printed is the one `analyze` finds at the printed value
  const fs::path file = out.parent_path() / "at.toml";
  {
    std::ofstream(file) << "[experiment]\nname = \"at\"\nsamples = 300\n"
                           "[plant]\nplugin = \"arx\"\na = [-0.9321]\nb = [-0.1717]\ndelay = 3\ndisturbance_gain = 0.9329\n"
                           "[model]\ngain_factor = 0.8\n[predictor]\nplugin = \"mkfp\"\nmode = \"steady-state\"\n"
                           "[controller]\nplugin = \"incremental_predictive\"\n[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n";
  }
  char value[64];
  std::snprintf(value, sizeof value, "predictor.rw_over_rv=%.17g", boundary);
  const auto a = itest::delaylab({"analyze", file.string(), "--set", value, "--json"});
  INFO(a.err);
  REQUIRE(a.exit_code == 0);
  CHECK(nlohmann::json::parse(a.out)["closed_loop"]["spectral_radius"].get<double>() == Approx(radius).epsilon(0).margin(1e-13));
}

// ---- issue 23, §§1-2: the loop's own modes, exogenous modes apart, every stationary variance that exists

TEST_CASE("exact cli: an open-loop unstable plant has the loop's spectral radius and a stable loop on it runs", "[exact]") {
  // a = [−1.5]: the paper's output disturbance 0.9329/A ξ has a pole no controller moves
  const std::vector<std::string> unstable_plant = {"--set", "plant.a=[-1.5]"};
  auto analyze = [&](const std::string& kp) {
    std::vector<std::string> args = {"analyze", example("kfp-pi.toml").string(), "--json", "--set", "controller.kp=" + kp};
    args.insert(args.end(), unstable_plant.begin(), unstable_plant.end());
    const auto r = itest::delaylab(args);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    return nlohmann::json::parse(r.out)["closed_loop"];
  };
  const auto slow = analyze("-1.36"), fast = analyze("-5");
  INFO(slow.dump(1));
  CHECK(slow["spectral_radius"].get<double>() == Approx(1.125383).margin(1e-6));
  CHECK(slow["stable"] == false);
  CHECK(fast["spectral_radius"].get<double>() == Approx(0.800937).margin(1e-6));
  CHECK(fast["stable"] == true);
  // the load step's own mode is listed apart, by its origin, and is not the loop's
  REQUIRE(fast.contains("exogenous_modes"));
  CHECK_THAT(fast["exogenous_modes"].dump(), Contains("disturbance[0] 'step'") && Contains("marginal"));
  // the simulation agrees: with kp = −5 every sample of the run is finite and the check passes
  const fs::path out = itest::fresh_dir("exact_unstable_plant") / "out";
  std::vector<std::string> args = {"run", example("kfp-pi.toml").string(), "--set", "controller.kp=-5",
                                   "--set", "experiment.method=\"both\"", "--set", "experiment.samples=2000",
                                   "--out", out.string(), "--quiet"};
  args.insert(args.end(), unstable_plant.begin(), unstable_plant.end());
  const auto r = itest::delaylab(args);
  INFO(r.err);
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.err, !Contains("diverged"));
}

TEST_CASE("exact cli: a random-walk load leaves e and Δu and the prediction error stationary and says why u is not", "[exact]") {
  // smith-pi.toml without its noises, its load step replaced by a random walk of 1e-3 per sample
  const fs::path dir = itest::fresh_dir("exact_random_walk");
  std::string text = itest::read_text(example("smith-pi.toml"));
  text = text.substr(0, text.find("[[disturbance]]")) + "[[disturbance]]\nplugin = \"random_walk\"\nvariance = 1e-3\n";
  const fs::path file = dir / "smith-pi-random-walk.toml";
  std::ofstream(file) << text;
  const std::vector<std::string> noise_free = {"--set", "plant.process_noise_variance=0", "--set",
                                               "plant.measurement_noise_variance=0"};
  std::vector<std::string> args = {"analyze", file.string(), "--json"};
  args.insert(args.end(), noise_free.begin(), noise_free.end());
  const auto a = itest::delaylab(args);
  INFO(a.err);
  REQUIRE(a.exit_code == 0);
  const auto j = nlohmann::json::parse(a.out)["closed_loop"];
  INFO(j.dump(1));
  const auto& v = j["stationary_variance"];
  CHECK(v["e"].get<double>() == Approx(0.260858).epsilon(1e-5));
  CHECK(v["du"].get<double>() == Approx(0.0041911).epsilon(1e-4));
  CHECK(v["pred"].get<double>() == Approx(0.056163).epsilon(1e-5));
  CHECK(v["u"].is_null());
  CHECK_THAT(j["not_stationary"].dump(), Contains("random_walk"));
  CHECK_THAT(j["exogenous_modes"].dump(), Contains("random_walk") && Contains("marginal"));
  args.erase(args.begin() + 2);  // the text report
  const auto text_out = itest::delaylab(args);
  CHECK_THAT(text_out.out, Contains("0.260858") && Contains("exogenous"));
}

TEST_CASE("exact cli: a load that grows without bound is named as such and the loop's verdict is the loop's", "[exact]") {
  const fs::path dir = itest::fresh_dir("exact_growing_load");
  std::string text = itest::read_text(example("kfp-pi.toml"));
  text = text.substr(0, text.find("[[disturbance]]")) +
         "[[disturbance]]\nplugin = \"arma\"\na = [-1.01]\nnoise_variance = 1e-6\nstart = \"rest\"\n";
  const fs::path file = dir / "growing.toml";
  std::ofstream(file) << text;
  const auto a = itest::delaylab({"analyze", file.string(), "--json"});
  INFO(a.err);
  REQUIRE(a.exit_code == 0);
  const auto j = nlohmann::json::parse(a.out)["closed_loop"];
  INFO(j.dump(1));
  CHECK(j["stable"] == true);
  CHECK_THAT(j["exogenous_modes"].dump(), Contains("disturbance[0] 'arma'") && Contains("unstable"));
  const auto t = itest::delaylab({"analyze", file.string()});
  CHECK_THAT(t.out, Contains("grows without bound"));
}

TEST_CASE("exact cli: Figs. 16-17's stable cells report their own loops' radii and not the plant's unobservable pole", "[exact]") {
  const fs::path out = itest::fresh_dir("exact_fig17_radius") / "out";
  const auto r = itest::delaylab({"run", paper("fig17-stability-boundary.toml").string(), "--out", out.string(), "--quiet"});
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  int stable = 0, at_plant_pole = 0;
  const auto s = summary(out);
  for (const auto& cell : s["cells"]) {
    if (cell["exact"]["stable"] != true) continue;
    ++stable;
    at_plant_pole += std::fabs(cell["exact"]["spectral_radius"].get<double>() - 0.9321) < 1e-9;
  }
  CHECK(stable > 100);
  CHECK(at_plant_pole == 0);
}

// The margins of a loop whose open-loop poles cluster near z = 1 (the process batch samples lags of 1-10 s at
// 0.1 s, with a dead time of 10 samples): its transfer-function polynomials were wrong outright there, and
// filtered_smith on FO-T1 read Ms = 0.0106 and a phase margin of −180°. On a stable plant filtered_smith with
// λ is, on a first-order plant, the Smith predictor with α = 1 − λ (F_r = (1 − λ)/(1 − λq⁻¹)), another
// realization of the same loop: the two agree; and every stable loop has Ms ≥ 1 (Bode's sensitivity
// integral, for an L with a delay).
TEST_CASE("exact cli: margins of a loop with many poles near 1 are the loop's, whatever its realization", "[exact]") {
  const fs::path batch = itest::source_dir() / "../../experiments/batch/astrom-hagglund-batch.toml";
  for (const char* member : {"FO-T0.1", "FO-T1", "FO-T10"}) {
    INFO(member);
    const auto margins_of = [&](std::vector<std::string> sets) {
      std::vector<std::string> args = {"analyze", batch.string(), "--where", std::string("plant=") + member, "--json"};
      for (auto& s : sets) args.insert(args.end(), {"--set", s});
      const auto r = itest::delaylab(args);
      INFO(r.err);
      REQUIRE(r.exit_code == 0);
      return nlohmann::json::parse(r.out)["closed_loop"]["margins"];
    };
    const auto fsp = margins_of({}), sp = margins_of({"predictor={plugin = \"smith\", alpha = 0.5}"});
    for (const char* key : {"ms", "mt", "phase_margin_deg", "gain_margin"}) {
      INFO(key);
      CHECK(fsp[key].get<double>() == Approx(sp[key].get<double>()).epsilon(1e-6));
    }
    CHECK(fsp["ms"].get<double>() >= 1.0);
  }
  const auto all = itest::delaylab({"analyze", batch.string(), "--json"});
  REQUIRE(all.exit_code == 0);
  const nlohmann::json analysed = nlohmann::json::parse(all.out);
  for (const auto& cell : analysed["cells"]) {
    INFO(cell["axes"].dump());
    if (cell["closed_loop"]["stable"].get<bool>()) CHECK(cell["closed_loop"]["margins"]["ms"].get<double>() >= 1.0);
  }
}
