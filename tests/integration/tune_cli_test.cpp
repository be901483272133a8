// `delaylab tune` as a user meets it (docs/tuning.md): the optimum printed
// with its active constraint, tuned.toml that `delaylab run` runs to the
// tuned criterion, a grid tuned cell by cell with the same bytes for any
// --jobs, an infeasible bound (exit 4, naming the constraint), and bad input
// (exit 2, naming file, line and what is valid).
#include "cli_runner.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <map>
#include <string>
#include <vector>

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {
nlohmann::json json_of(const fs::path& file) { return nlohmann::json::parse(itest::read_text(file)); }

// every file below `dir`, relative, in order
std::vector<fs::path> files_below(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out.push_back(fs::relative(e.path(), dir));
  std::sort(out.begin(), out.end());
  return out;
}
}  // namespace

TEST_CASE("tune cli: the optimum, its active constraint, and a tuned.toml that runs to the tuned criterion", "[tune]") {
  const fs::path dir = itest::fresh_dir("tune_fopdt");
  const auto r = itest::delaylab({"tune", itest::experiment("tune_fopdt.toml").string(), "--out", (dir / "t").string()});
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Contains("minimised exact_ise_load subject to exact_ms <= 1.4") && Contains("controller.kp") &&
                        Contains("controller.ti") && Contains("ACTIVE"));
  const auto t = json_of(dir / "t" / "tune.json");
  const auto& cell = t["cells"][0];
  CHECK(cell["status"] == "optimum");
  CHECK(cell["constraints"][0]["active"] == true);
  CHECK(cell["constraints"][0]["value"].get<double>() <= 1.4);
  CHECK(fs::exists(dir / "t" / "index.html"));
  CHECK(fs::exists(dir / "t" / "search.png"));
  const double tuned = cell["criterion"]["value"].get<double>();

  const auto run = itest::delaylab({"run", (dir / "t" / "tuned.toml").string(), "--out", (dir / "run").string(), "-q"});
  INFO(run.err);
  REQUIRE(run.exit_code == 0);
  const auto s = json_of(dir / "run" / "summary.json");
  CHECK(s["metrics"]["exact_ise_load"].get<double>() == Approx(tuned).epsilon(1e-12));
  CHECK(s["metrics"]["exact_ms"].get<double>() <= 1.4);
}

TEST_CASE("tune cli: a grid is tuned cell by cell, with the same bytes for --jobs 1 and 2", "[tune]") {
  const fs::path dir = itest::fresh_dir("tune_grid");
  for (const char* jobs : {"1", "2"}) {
    const auto r = itest::delaylab(
        {"tune", itest::experiment("tune_grid.toml").string(), "--out", (dir / jobs).string(), "--jobs", jobs, "-q"});
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
  }
  const auto one = files_below(dir / "1");
  REQUIRE(one == files_below(dir / "2"));
  CHECK(std::count(one.begin(), one.end(), fs::path("tuned/cell-3.toml")) == 1);
  CHECK(std::count(one.begin(), one.end(), fs::path("pareto-cell-0.png")) == 1);
  for (const auto& f : one) {
    if (f.filename() == ".delaylab-output") continue;  // the marker names its generation
    INFO(f);
    CHECK(itest::read_text(dir / "1" / f) == itest::read_text(dir / "2" / f));
  }
  const auto t = json_of(dir / "1" / "tune.json");
  REQUIRE(t["cells"].size() == 4);
  for (const auto& c : t["cells"]) {
    CHECK(c["status"] == "optimum");
    CHECK(c["pareto"]["curve"].size() == 4);
  }
  // the knob with `where` is varied in its one cell
  for (std::size_t c = 0; c < 4; ++c) CHECK(t["cells"][c]["values"].contains("predictor.alpha") == (c == 3));
  // the comparison: each SP cell's criterion over the PI cell of its dead time, under each bound
  const auto& ratios = t["comparison"]["ratios"];
  REQUIRE(ratios.size() == 2 * 4);  // two SP cells × (Ms ≤ 1.4 as given, and the curve's 1.2, 1.6, 1.8)
  for (const auto& r : ratios) {
    CHECK(r["choice"] == "SP");
    const auto& cell = t["cells"][r["cell"].get<std::size_t>()];
    const auto& ref = t["cells"][r["reference_cell"].get<std::size_t>()];
    CHECK(ref["coords"]["predictor"] == "PI");
    CHECK(ref["coords"]["plant.theta"] == cell["coords"]["plant.theta"]);
    CHECK(r["ratio"].get<double>() == Approx(r["criterion"].get<double>() / r["reference_criterion"].get<double>()));
    if (r["setting"] == "exact_ms <= 1.4") {
      CHECK(r["criterion"].get<double>() == cell["criterion"]["value"].get<double>());
      CHECK(r["reference_criterion"].get<double>() == ref["criterion"]["value"].get<double>());
    }
  }
  CHECK(std::count(one.begin(), one.end(), fs::path("compare.png")) == 1);
  CHECK(std::count(one.begin(), one.end(), fs::path("comparison.csv")) == 1);
  // each cell's tuned file runs that cell
  const auto run = itest::delaylab({"run", (dir / "1" / "tuned" / "cell-2.toml").string(), "--out", (dir / "run").string(), "-q"});
  REQUIRE(run.exit_code == 0);
  CHECK(json_of(dir / "run" / "summary.json")["metrics"]["exact_ise_load"].get<double>() ==
        Approx(t["cells"][2]["criterion"]["value"].get<double>()).epsilon(1e-12));
}

TEST_CASE("tune cli: a Monte Carlo criterion: the same bytes for any --jobs, fresh seeds, a tuned file that runs to it",
          "[tune]") {
  const fs::path dir = itest::fresh_dir("tune_mc");
  for (const char* jobs : {"1", "2"}) {
    const auto r = itest::delaylab(
        {"tune", itest::experiment("tune_mc.toml").string(), "--out", (dir / jobs).string(), "--jobs", jobs});
    INFO(r.out << r.err);
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.out, Contains("(95%) over the replicates") && Contains("with fresh seeds"));
  }
  for (const char* f : {"tune.json", "tuned/cell-0.toml", "tuned/cell-1.toml", "index.html", "search-cell-0.png"})
    CHECK(itest::read_text(dir / "1" / f) == itest::read_text(dir / "2" / f));
  const auto t = json_of(dir / "1" / "tune.json");
  const auto& criterion = t["cells"][1]["criterion"];
  CHECK(criterion["fresh_seeds"].size() == 5);
  CHECK(criterion["ci95"].get<double>() > 0.0);
  // common random numbers: the tuned file's run (the experiment's seed, cell 0) is the candidate the search saw
  const auto run = itest::delaylab({"run", (dir / "1" / "tuned" / "cell-1.toml").string(), "--out", (dir / "run").string(), "-q"});
  REQUIRE(run.exit_code == 0);
  CHECK(json_of(dir / "run" / "summary.json")["metrics"]["var_e"].get<double>() == criterion["value"].get<double>());
}

TEST_CASE("tune cli: a bound no loop can meet is infeasible: exit 4, naming the constraint and the best reached", "[tune]") {
  const fs::path dir = itest::fresh_dir("tune_infeasible");
  const auto r = itest::delaylab({"tune", itest::experiment("tune_fopdt.toml").string(), "--set",
                                  "tune.subject_to=exact_ms <= 0.9", "--out", (dir / "t").string(), "-q"});
  INFO(r.out << r.err);
  CHECK(r.exit_code == 4);
  CHECK_THAT(r.out, Contains("INFEASIBLE") && Contains("'exact_ms <= 0.9' cannot be met") && Contains("smallest exact_ms"));
  const auto t = json_of(dir / "t" / "tune.json");
  CHECK(t["cells"][0]["status"] == "infeasible");
  CHECK_FALSE(fs::exists(dir / "t" / "tuned.toml"));  // no tuned loop to run
}

TEST_CASE("tune cli: bad input is exit 2 with file, line and what would be valid, and nothing is written", "[tune]") {
  const fs::path dir = itest::fresh_dir("tune_bad");
  const std::string file = itest::experiment("tune_fopdt.toml").string();
  auto tune = [&](const std::vector<std::string>& sets) {
    std::vector<std::string> args = {"tune", file, "--out", (dir / "t").string()};
    for (const auto& s : sets) args.insert(args.end(), {"--set", s});
    return itest::delaylab(args);
  };
  const auto knob = tune({"tune.vary={\"controller.kpp\" = [0.1, 1.0]}"});
  CHECK(knob.exit_code == 2);
  CHECK_THAT(knob.err, Contains("tune.vary \"controller.kpp\"") && Contains("controller 'pid' has no parameter 'kpp'") &&
                           Contains("did you mean 'kp'"));
  const auto metric = tune({"tune.minimize=exact_ise"});
  CHECK(metric.exit_code == 2);
  CHECK_THAT(metric.err, Contains("--set tune.minimize=exact_ise") && Contains("is no metric") &&
                             Contains("exact_ise_load"));
  const auto line = tune({"tune.tolerance=1.0"});
  CHECK(line.exit_code == 2);
  CHECK_THAT(line.err, Contains("tune.tolerance") && Contains("1e-12 … 0.1"));
  const auto compare = tune({"tune.compare={axis = \"predictor\", reference = \"PI\", along = \"plant.theta\"}"});
  CHECK(compare.exit_code == 2);
  CHECK_THAT(compare.err, Contains("tune.compare: 'predictor' is no axis of the grid"));
  const auto where = tune({"tune.vary={\"controller.kp\" = { min = 0.1, max = 1.0, where = { predictor = \"SP\" } }}"});
  CHECK(where.exit_code == 2);
  CHECK_THAT(where.err, Contains("matches no cell of the grid"));
  const auto none = itest::delaylab({"tune", itest::experiment("good.toml").string(), "--out", (dir / "t").string()});
  CHECK(none.exit_code == 2);
  CHECK_THAT(none.err, Contains("no [tune] section"));
  CHECK_FALSE(fs::exists(dir / "t"));
  // `run` and `validate` accept a file with [tune], and check it
  CHECK(itest::delaylab({"validate", file}).exit_code == 0);
  const auto checked = itest::delaylab({"validate", file, "--set", "tune.minimize=exact_ise"});
  CHECK(checked.exit_code == 2);
  CHECK_THAT(checked.err, Contains("tune.minimize") && Contains("is no metric"));
}

TEST_CASE("tune cli: the equal-robustness study, reduced to the shortest and longest dead time, shows what docs/studies.md says holds",
          "[tune][study]") {
  const fs::path dir = itest::fresh_dir("tune_study");
  const auto r = itest::delaylab({"tune", (itest::source_dir() / "../../experiments/studies/tuned-at-equal-robustness.toml").string(),
                                  "--reduced", "--out", (dir / "t").string(), "-q"});
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  const auto t = json_of(dir / "t" / "tune.json");
  REQUIRE(t["cells"].size() == 10);
  for (const auto& c : t["cells"]) CHECK(c["status"] == "optimum");
  // ratio[scheme][θ][bound]
  std::map<std::string, std::map<double, std::map<std::string, double>>> ratio;
  for (const auto& x : t["comparison"]["ratios"]) {
    const std::string scheme = x["choice"].get<std::string>().substr(0, x["choice"].get<std::string>().find(','));
    ratio[scheme][x["plant.theta"].get<double>()][x["setting"].get<std::string>()] = x["ratio"].get<double>();
  }
  const std::string tight = "exact_ms <= 1.4", loose = "exact_ms <= 2";
  for (const char* s : {"PID", "SP", "FSP", "MKFP"})
    for (double theta : {0.1, 5.0})
      for (const auto& b : {tight, loose}) {
        INFO(s << " θ/τ = " << theta << " " << b);
        CHECK(ratio[s][theta][b] < 1.0);  // at equal robustness every scheme beats PI
      }
  // PID's gain over PI shrinks as the dead time grows
  CHECK(ratio["PID"][0.1][tight] < ratio["PID"][5.0][tight]);
  // short dead time: PID beats the Smith predictor under either bound
  CHECK(ratio["PID"][0.1][tight] < ratio["SP"][0.1][tight]);
  CHECK(ratio["PID"][0.1][loose] < ratio["SP"][0.1][loose]);
  // long dead time: the Smith predictor beats PID only where the bound leaves room (Ms ≤ 2, not Ms ≤ 1.4)
  CHECK(ratio["SP"][5.0][loose] < ratio["PID"][5.0][loose]);
  CHECK(ratio["PID"][5.0][tight] < ratio["SP"][5.0][tight]);
}
