// The exact analysis and divergence as a user meets them, through the CLI:
// the issue's own reproducers (a diverging Smith + PI loop was "ok" with
// var_e = 0), `analyze`'s closed-loop section, and a grid with method =
// "exact" that simulates nothing and reports its stability boundary.
#include "cli_runner.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <fstream>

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
