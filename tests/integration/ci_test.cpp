// What a CI job reads besides the exit code (core/cli/ci_formats.hpp):
// `run` and `suite` with --junit FILE, checked by a real XML parser against
// the common JUnit schema's structure (check_junit.py), and summary.md
// beside index.html, listed in the output folder's marker.
#include "cli_runner.hpp"

#include <nlohmann/json.hpp>

#include <catch2/catch.hpp>

#include <fstream>

namespace fs = std::filesystem;

namespace {

// The JUnit file as check_junit.py read it: {"suites": [{"name", "cases": [{name, classname, result, message, text}]}]}.
nlohmann::json parsed_junit(const fs::path& file) {
  const auto r = itest::run(DELAYLAB_PYTHON, {(itest::source_dir() / "check_junit.py").string(), file.string()});
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  return nlohmann::json::parse(r.out);
}

const nlohmann::json& case_named(const nlohmann::json& suite, const std::string& name) {
  for (const auto& c : suite["cases"])
    if (c["name"] == name) return c;
  FAIL("no test case '" << name << "' in " << suite.dump());
  throw;
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

}  // namespace

TEST_CASE("ci: run --junit writes one test case per claim and one for the runs", "[ci]") {
  const fs::path root = itest::fresh_dir("ci_junit_run");
  const fs::path out = root / "out", xml = root / "junit.xml";
  const auto r = itest::delaylab({"run", itest::experiment("ci_claims.toml").string(), "--out", out.string(), "--quiet",
                                  "--junit", xml.string()});
  INFO(r.err);
  REQUIRE(r.exit_code == 3);  // the claim 'impossible' fails; the deviation does not count
  const nlohmann::json j = parsed_junit(xml);
  REQUIRE(j["suites"].size() == 1);
  const auto& suite = j["suites"][0];
  CHECK(suite["name"] == "ci-claims");
  CHECK(suite["cases"].size() == 4);
  CHECK(case_named(suite, "ci-claims: runs")["result"] == "pass");
  CHECK(case_named(suite, "bounded")["result"] == "pass");
  CHECK(case_named(suite, "documented")["result"] == "skipped");
  const auto& failed = case_named(suite, "impossible");
  CHECK(failed["result"] == "failure");
  CHECK(failed["classname"] == "delaylab.ci-claims");
  // the claim's own text (its & " < > survive the XML), its numbers, where it is declared, the report
  const std::string message = failed["message"], text = failed["text"];
  CHECK(contains(message, "var(e) < 0 & \"negative\" <by design>"));
  CHECK(contains(text, "measured: "));
  CHECK(contains(text, "var_e"));
  CHECK(contains(text, "ci_claims.toml:"));
  CHECK(contains(text, "report: " + (out / "index.html").string()));
}

TEST_CASE("ci: run --junit on a refused experiment is a JUnit error, and a --junit that cannot be written runs nothing",
          "[ci]") {
  const fs::path root = itest::fresh_dir("ci_junit_refused");
  const fs::path xml = root / "junit.xml";
  auto r = itest::delaylab({"run", itest::experiment("ci_claims.toml").string(), "--out", (root / "out").string(),
                            "--quiet", "--set", "controller.kq=1", "--junit", xml.string()});
  CHECK(r.exit_code == 2);
  const nlohmann::json j = parsed_junit(xml);
  REQUIRE(j["suites"].size() == 1);
  REQUIRE(j["suites"][0]["cases"].size() == 1);
  const auto& c = j["suites"][0]["cases"][0];
  CHECK(c["result"] == "error");
  CHECK(contains(c["message"].get<std::string>(), "kq"));
  CHECK(contains(c["text"].get<std::string>(), "ci_claims.toml"));
  CHECK_FALSE(fs::exists(root / "out"));

  r = itest::delaylab({"run", itest::experiment("ci_claims.toml").string(), "--out", (root / "out2").string(),
                       "--quiet", "--junit", (root / "missing" / "junit.xml").string()});
  CHECK(r.exit_code == 2);
  CHECK(contains(r.err, "--junit"));
  CHECK(contains(r.err, "does not exist"));
  CHECK_FALSE(fs::exists(root / "out2"));
}

TEST_CASE("ci: run --junit with failed runs: the experiment's runs case fails with the first failure", "[ci]") {
  const fs::path root = itest::fresh_dir("ci_junit_failed_runs");
  const fs::path xml = root / "junit.xml";
  // the wrong sign of the gain: every run diverges
  const auto r = itest::delaylab({"run", itest::experiment("ci_claims.toml").string(), "--out", (root / "out").string(),
                                  "--quiet", "--set", "controller.kp=2", "--junit", xml.string()});
  CHECK(r.exit_code == 1);
  const nlohmann::json j = parsed_junit(xml);
  const auto& runs = case_named(j["suites"][0], "ci-claims: runs");
  CHECK(runs["result"] == "failure");
  CHECK(runs["message"] == "36 of 36 run(s) failed");
  CHECK(contains(runs["text"].get<std::string>(), "diverged at sample"));
  CHECK(contains(runs["text"].get<std::string>(), "(cell 0 {\"predictor.alpha\":1.0})"));
}

TEST_CASE("ci: summary.md beside index.html: status, claims, figures, and in the folder's marker", "[ci]") {
  const fs::path root = itest::fresh_dir("ci_summary_md");
  const fs::path out = root / "out";
  const auto r =
      itest::delaylab({"run", itest::experiment("ci_claims.toml").string(), "--out", out.string(), "--quiet"});
  REQUIRE(r.exit_code == 3);
  REQUIRE(fs::exists(out / "summary.md"));
  const std::string md = itest::read_text(out / "summary.md");
  CHECK(contains(md, "ci-claims: fail"));
  CHECK(contains(md, "| verdict | claim | measured |"));
  CHECK(contains(md, "| FAIL | **impossible**"));
  CHECK(contains(md, "| PASS | **bounded**"));
  CHECK(contains(md, "| DEVIATION | **documented**"));
  CHECK(contains(md, "1 of 3 claim(s) hold"));
  CHECK(contains(md, "![variance.png](variance.png)"));
  CHECK(fs::exists(out / "variance.png"));
  CHECK(contains(md, "[index.html](index.html)"));
  // the table's cells stay cells: the pipe-free claim text is there verbatim
  CHECK(contains(md, "var(e) < 0 & \"negative\" <by design>"));
  const nlohmann::json marker = nlohmann::json::parse(itest::read_text(out / ".delaylab-output"));
  CHECK(std::find(marker["files"].begin(), marker["files"].end(), "summary.md") != marker["files"].end());
  // a second run replaces the folder: summary.md is delaylab's own
  const auto again =
      itest::delaylab({"run", itest::experiment("ci_claims.toml").string(), "--out", out.string(), "--quiet"});
  CHECK(again.exit_code == 3);
}

TEST_CASE("ci: suite --junit and the suite's summary.md: every experiment, the refused one as an error", "[ci]") {
  const fs::path root = itest::fresh_dir("ci_suite");
  const fs::path folder = root / "experiments", out = root / "out", xml = root / "suite.xml";
  fs::create_directories(folder);
  fs::copy_file(itest::experiment("ci_claims.toml"), folder / "a_claims.toml");
  fs::copy_file(itest::experiment("good.toml"), folder / "b_good.toml");
  std::ofstream(folder / "c_broken.toml") << "[experiment]\nsamples = \"many\"\n";
  const auto r = itest::delaylab({"suite", folder.string(), "--out", out.string(), "--quiet", "--junit", xml.string()});
  INFO(r.err);
  CHECK(r.exit_code == 2);  // the worst: a refused file
  const nlohmann::json j = parsed_junit(xml);
  REQUIRE(j["suites"].size() == 3);
  CHECK(j["suites"][0]["name"] == "ci-claims");
  CHECK(case_named(j["suites"][0], "impossible")["result"] == "failure");
  CHECK(contains(case_named(j["suites"][0], "impossible")["text"].get<std::string>(),
                 "report: " + (out / "a_claims" / "index.html").string()));
  CHECK(j["suites"][1]["cases"].size() == 1);
  CHECK(j["suites"][1]["cases"][0]["result"] == "pass");
  CHECK(j["suites"][2]["cases"][0]["result"] == "error");
  CHECK(contains(j["suites"][2]["cases"][0]["message"].get<std::string>(), "samples"));

  const std::string md = itest::read_text(out / "summary.md");
  CHECK(contains(md, "1 of 3 experiment(s) pass"));
  CHECK(contains(md, "[a_claims](a_claims/index.html) | fail | 1/3 |"));
  CHECK(contains(md, "[b_good](b_good/index.html) | pass | 0/0"));
  CHECK(contains(md, "c_broken | error"));
  CHECK(contains(md, "**a_claims** FAIL impossible"));
  CHECK(contains(md, "![a_claims](a_claims/variance.png)"));
  CHECK(fs::exists(out / "a_claims" / "summary.md"));
  const nlohmann::json marker = nlohmann::json::parse(itest::read_text(out / ".delaylab-output"));
  for (const char* f : {"summary.md", "a_claims/summary.md"})
    CHECK(std::find(marker["files"].begin(), marker["files"].end(), f) != marker["files"].end());
}

// ---------------------------------------------------------------------------
// delaylab diff BASELINE NEW

namespace {

// ci_claims.toml run into `out` with extra arguments; the exit code must be `expect`.
void run_claims(const fs::path& out, const std::vector<std::string>& extra = {}, int expect = 3,
                const fs::path& file = itest::experiment("ci_claims.toml")) {
  std::vector<std::string> args = {"run", file.string(), "--out", out.string(), "--quiet"};
  args.insert(args.end(), extra.begin(), extra.end());
  const auto r = itest::delaylab(args);
  INFO(r.err);
  REQUIRE(r.exit_code == expect);
}

nlohmann::json diff_json(const fs::path& report) {
  return nlohmann::json::parse(itest::read_text(report / "diff.json"));
}

std::string with_replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  REQUIRE(at != std::string::npos);
  return text.replace(at, from.size(), to);
}

}  // namespace

TEST_CASE("diff: a run against a run of the same file: no significant change, exit 0, a report with overlays",
          "[ci][diff]") {
  const fs::path root = itest::fresh_dir("diff_same");
  run_claims(root / "a");
  run_claims(root / "b");
  const auto r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--out", (root / "d").string()});
  INFO(r.out << r.err);
  CHECK(r.exit_code == 0);
  CHECK(contains(r.out, "no significant change"));
  const nlohmann::json j = diff_json(root / "d");
  REQUIRE(j["experiments"].size() == 1);
  const auto& e = j["experiments"][0];
  CHECK(e["significant"] == 0);
  CHECK(e["changes"].size() > 3 * 5);  // every metric of the three cells
  CHECK(e["claims_changed"].empty());
  CHECK(e["overlays"] == nlohmann::json::array({"variance.png"}));
  CHECK(fs::file_size(root / "d" / "variance.png") > 1000);
  CHECK(contains(itest::read_text(root / "d" / "index.html"), "<img src=\"variance.png\""));
  CHECK(contains(itest::read_text(root / "d" / "summary.md"), "no significant change"));
  // a store is a side too: beside its summary.json, and alone (rebuilt from the experiment it keeps)
  fs::create_directories(root / "alone");
  fs::copy_file(root / "b" / "results.sqlite", root / "alone" / "results.sqlite");
  const auto s = itest::delaylab({"diff", (root / "a" / "results.sqlite").string(),
                                  (root / "alone" / "results.sqlite").string(), "--out", (root / "d2").string()});
  INFO(s.out << s.err);
  CHECK(s.exit_code == 0);
  const nlohmann::json js = diff_json(root / "d2");
  CHECK(js["experiments"][0]["changes"].size() == e["changes"].size());
  CHECK(js["experiments"][0]["significant"] == 0);
}

TEST_CASE("diff: a changed controller: significant changes (exit 1), a tolerance exceeded (exit 3)", "[ci][diff]") {
  const fs::path root = itest::fresh_dir("diff_changed");
  run_claims(root / "a");
  run_claims(root / "b", {"--set", "controller.kp=-0.7"});
  auto r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--out", (root / "d").string(),
                            "--tolerance", "var_u=1000%"});
  INFO(r.out << r.err);
  CHECK(r.exit_code == 1);
  nlohmann::json j = diff_json(root / "d");
  const auto& e = j["experiments"][0];
  CHECK(e["significant"].get<int>() > 0);
  CHECK(e["beyond_tolerance"] == 0);
  CHECK(contains(e["settings_differ"].dump(), "controller.params.kp"));
  // sorted by size: the significant first, each at least as large as the next
  const auto& ch = e["changes"];
  REQUIRE(ch[0]["significant"] == true);
  for (std::size_t i = 1; i < ch.size() && ch[i]["significant"] == true; ++i)
    CHECK(std::abs(ch[i - 1]["relative"].get<double>()) >= std::abs(ch[i]["relative"].get<double>()));
  // the same seeds on both sides: each Monte Carlo change has the paired interval, and is significant beyond it
  for (const auto& c : ch) {
    CHECK(c["interval_kind"] == "paired");
    if (c["significant"] == true) CHECK(std::abs(c["change"].get<double>()) > c["interval"].get<double>());
  }
  r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--out", (root / "d").string(),
                       "--tolerance", "var_u=1%", "-q"});
  CHECK(r.exit_code == 3);
  CHECK(diff_json(root / "d")["experiments"][0]["beyond_tolerance"].get<int>() > 0);
  // a tolerance on a metric the runs do not have, or not a percentage
  r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--tolerance", "varu=2%"});
  CHECK(r.exit_code == 2);
  CHECK(contains(r.err, "no metric 'varu'"));
  CHECK(contains(r.err, "did you mean 'var_u'"));
  r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--tolerance", "var_u=lots"});
  CHECK(r.exit_code == 2);
  CHECK(contains(r.err, "METRIC=P%"));
}

TEST_CASE("diff: an exact metric changes beyond --exact-tolerance, relative to the larger value", "[ci][diff]") {
  const fs::path root = itest::fresh_dir("diff_exact");
  run_claims(root / "a", {"--set", "experiment.method=\"both\""});
  run_claims(root / "b", {"--set", "experiment.method=\"both\"", "--set", "controller.kp=-1.3"});
  // exact_var_e of each cell, as diff.json reports it
  const auto exact_var_e = [&](const fs::path& report) {
    std::vector<nlohmann::json> found;
    const nlohmann::json j = diff_json(report);
    for (const auto& c : j["experiments"][0]["changes"])
      if (c["metric"] == "exact_var_e") found.push_back(c);
    return found;
  };
  auto r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--out", (root / "d").string(), "-q"});
  CHECK(r.exit_code == 1);
  auto found = exact_var_e(root / "d");
  REQUIRE(found.size() == 3);
  for (const auto& c : found) {
    CHECK(c["kind"] == "exact");
    CHECK(c["interval_kind"] == "relative tolerance");
    CHECK(c["significant"] == true);  // kp −1.36 → −1.3 moves it by far more than 1e-9
    const double larger = std::max(std::abs(c["baseline"].get<double>()), std::abs(c["new"].get<double>()));
    CHECK(c["interval"].get<double>() == Approx(1e-9 * larger));
  }
  // a relative change of a few per cent is not one beyond 50%
  r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--out", (root / "d").string(), "-q",
                       "--exact-tolerance", "0.5"});
  for (const auto& c : exact_var_e(root / "d")) CHECK(c["significant"] == false);
}

TEST_CASE("diff: a heat map's picture is the relative change of each cell", "[ci][diff]") {
  const fs::path root = itest::fresh_dir("diff_heatmap");
  const std::string text = itest::read_text(itest::experiment("ci_claims.toml"));
  std::ofstream(root / "heat.toml") << with_replaced(text, "\"predictor.alpha\" = [1.0, 0.6, 0.3]",
                                                      "\"predictor.alpha\" = [1.0, 0.6, 0.3]\n\"controller.kp\" = [-1.36, -1.0]")
                                    << "\n[[plot]]\nname = \"heat\"\nkind = \"heatmap\"\nmetric = \"var_u\"\n"
                                       "x = \"predictor.alpha\"\ny = \"controller.kp\"\n";
  run_claims(root / "a", {}, 3, root / "heat.toml");
  run_claims(root / "b", {"--set", "controller.ti=10"}, 3, root / "heat.toml");
  const auto r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--out", (root / "d").string()});
  INFO(r.out << r.err);
  CHECK(r.exit_code == 1);
  const nlohmann::json j = diff_json(root / "d");
  CHECK(j["experiments"][0]["overlays"] == nlohmann::json::array({"heat.png", "variance.png"}));
  CHECK(fs::file_size(root / "d" / "heat.png") > 1000);
}

TEST_CASE("diff: a claim that flipped exits 3", "[ci][diff]") {
  const fs::path root = itest::fresh_dir("diff_flipped");
  const std::string text = itest::read_text(itest::experiment("ci_claims.toml"));
  std::ofstream(root / "flipped.toml") << with_replaced(text, "op = \"<\"\nvalue = 100", "op = \">\"\nvalue = 100");
  run_claims(root / "a");
  run_claims(root / "b", {}, 3, root / "flipped.toml");
  const auto r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--out", (root / "d").string()});
  INFO(r.out << r.err);
  CHECK(r.exit_code == 3);
  CHECK(contains(r.out, "claim bounded: PASS → FAIL"));
  const nlohmann::json j = diff_json(root / "d");
  const auto& claims = j["experiments"][0]["claims_changed"];
  REQUIRE(claims.size() == 1);
  CHECK(claims[0]["name"] == "bounded");
  CHECK(j["experiments"][0]["significant"] == 0);  // the runs themselves are the same
}

TEST_CASE("diff: a cell that became unstable exits 3 and is named", "[ci][diff]") {
  const fs::path root = itest::fresh_dir("diff_unstable");
  // a design model of half the plant's gain: a larger |kp| makes the cell without filter (α = 1) unstable
  run_claims(root / "a", {"--set", "model.gain_factor=0.5"});
  run_claims(root / "b", {"--set", "model.gain_factor=0.5", "--set", "controller.kp=-11"});
  const auto r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--out", (root / "d").string()});
  INFO(r.out << r.err);
  CHECK(r.exit_code == 3);
  CHECK(contains(r.out, "cell 0 {\"predictor.alpha\":1.0}: ok → unstable"));
  const nlohmann::json j = diff_json(root / "d");
  const auto& statuses = j["experiments"][0]["status_changed"];
  REQUIRE(statuses.size() == 1);
  CHECK(statuses[0]["new"] == "unstable");
  CHECK(statuses[0]["worse"] == true);
  CHECK(contains(itest::read_text(root / "d" / "index.html"), "Cells whose status changed"));
}

TEST_CASE("diff: cells whose runs failed exit 3 and are named", "[ci][diff]") {
  const fs::path root = itest::fresh_dir("diff_failed_runs");
  run_claims(root / "a");
  // a divergence bound the set-point kick passes in some runs
  run_claims(root / "b", {"--set", "experiment.divergence_bound=2.2"}, 1);
  const auto r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--out", (root / "d").string()});
  INFO(r.out << r.err);
  CHECK(r.exit_code == 3);
  CHECK(contains(r.out, ": ok → failed runs ("));
  const nlohmann::json j = diff_json(root / "d");
  REQUIRE_FALSE(j["experiments"][0]["status_changed"].empty());
  for (const auto& s : j["experiments"][0]["status_changed"]) CHECK(s["worse"] == true);
}

TEST_CASE("diff: another plant is refused, naming the difference, unless --allow-different", "[ci][diff]") {
  const fs::path root = itest::fresh_dir("diff_different");
  run_claims(root / "a");
  run_claims(root / "b", {"--set", "plant.delay=2"});
  auto r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--out", (root / "d").string()});
  CHECK(r.exit_code == 2);
  CHECK(contains(r.err, "not runs of the same experiment"));
  CHECK(contains(r.err, "plant.params.delay: 3 → 2"));
  CHECK(contains(r.err, "--allow-different"));
  CHECK_FALSE(fs::exists(root / "d"));
  r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--out", (root / "d").string(),
                       "--allow-different"});
  INFO(r.out << r.err);
  CHECK((r.exit_code == 1 || r.exit_code == 3));  // never 0: not the same experiment
  CHECK(contains(diff_json(root / "d")["experiments"][0]["not_the_same"].dump(), "plant.params.delay"));
  CHECK(contains(itest::read_text(root / "d" / "index.html"), "Not the same experiment"));
  // other axes: cells on one side only
  run_claims(root / "c", {"--set", "grid={\"predictor.alpha\" = [1.0, 0.6]}"});
  r = itest::delaylab({"diff", (root / "a").string(), (root / "c").string(), "--out", (root / "d3").string()});
  CHECK(r.exit_code == 2);
  CHECK(contains(r.err, "1 in the baseline only"));
}

TEST_CASE("diff: two suites, experiment by experiment", "[ci][diff]") {
  const fs::path root = itest::fresh_dir("diff_suites");
  const fs::path folder = root / "experiments";
  fs::create_directories(folder);
  fs::copy_file(itest::experiment("ci_claims.toml"), folder / "a_claims.toml");
  fs::copy_file(itest::experiment("good.toml"), folder / "b_good.toml");
  for (const char* side : {"main", "new"}) {
    const auto r = itest::delaylab({"suite", folder.string(), "--out", (root / side).string(), "--quiet"});
    REQUIRE(r.exit_code == 3);
  }
  auto r = itest::delaylab({"diff", (root / "main").string(), (root / "new").string(), "--out", (root / "d").string()});
  INFO(r.out << r.err);
  CHECK(r.exit_code == 0);
  const nlohmann::json j = diff_json(root / "d");
  REQUIRE(j["experiments"].size() == 2);
  CHECK(j["experiments"][0]["folder"] == "a_claims");
  CHECK(fs::exists(root / "d" / "a_claims" / "variance.png"));
  CHECK(fs::exists(root / "d" / "b_good" / "response.png"));
  // an experiment on one side only: listed, exit 1
  fs::remove(folder / "b_good.toml");
  REQUIRE(itest::delaylab({"suite", folder.string(), "--out", (root / "fewer").string(), "--quiet"}).exit_code == 3);
  r = itest::delaylab({"diff", (root / "main").string(), (root / "fewer").string(), "--out", (root / "d2").string()});
  CHECK(r.exit_code == 1);
  CHECK(contains(r.out, "experiment b_good: in the baseline only"));
  CHECK(diff_json(root / "d2")["experiments_only_in_baseline"] == nlohmann::json::array({"b_good"}));
  // a suite against one experiment is refused
  r = itest::delaylab({"diff", (root / "main").string(), (root / "new" / "a_claims").string()});
  CHECK(r.exit_code == 2);
  CHECK(contains(r.err, "is a suite's output"));
}

TEST_CASE("ci: a suite file whose outputs would be the suite's summary.md is refused before running", "[ci]") {
  const fs::path root = itest::fresh_dir("ci_suite_summary_name");
  fs::create_directories(root / "suite");
  fs::copy_file(itest::experiment("good.toml"), root / "suite" / "summary.md.toml");
  const auto r = itest::delaylab({"suite", (root / "suite").string(), "--out", (root / "out").string(), "-q"});
  CHECK(r.exit_code == 2);
  CHECK(contains(r.err, "its outputs would go to the folder 'summary.md'"));
  CHECK_FALSE(fs::exists(root / "out"));
}

TEST_CASE("diff: a side that is no output is refused with exit 2, naming it and what would be valid", "[ci][diff]") {
  const fs::path root = itest::fresh_dir("diff_bad_input");
  run_claims(root / "a");
  fs::create_directories(root / "empty");
  fs::create_directories(root / "torn");
  std::ofstream(root / "torn" / "summary.json") << "{\"experiment\": {";
  for (const auto& [side, why] : std::vector<std::pair<fs::path, std::string>>{
           {root / "missing", "does not exist"},
           {root / "empty", "holds no summary.json"},
           {root / "torn", "not the summary.json of a delaylab run"}}) {
    const auto r = itest::delaylab({"diff", (root / "a").string(), side.string(), "--out", (root / "d").string()});
    INFO(r.err);
    CHECK(r.exit_code == 2);
    CHECK(contains(r.err, side.string()));
    CHECK(contains(r.err, why));
    CHECK(contains(r.err, "a run's output folder"));
    CHECK_FALSE(fs::exists(root / "d"));
  }
  // the report never replaces a run it compares, nor the folder around one
  run_claims(root / "b");
  for (const fs::path& out : {root / "b", root / "b" / "report", root}) {
    const auto r = itest::delaylab({"diff", (root / "a").string(), (root / "b").string(), "--out", out.string()});
    INFO(r.err);
    CHECK(r.exit_code == 2);
    CHECK(contains(r.err, "which it compares"));
  }
  CHECK(fs::exists(root / "b" / "summary.json"));
  CHECK_FALSE(fs::exists(root / "b" / "report"));
}
