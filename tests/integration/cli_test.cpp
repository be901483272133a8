// The command line as a person first meets it: no command, an unknown word,
// `help` and `version` as words, what --help says, the machine-readable
// plugin descriptions, the installed examples, and a --set that replaces a
// whole section.
#include "cli_runner.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;

namespace {
fs::path example(const std::string& name) { return itest::source_dir() / ".." / ".." / "experiments" / "examples" / name; }
}  // namespace

TEST_CASE("cli: delaylab alone lists the commands and exits 2", "[cli]") {
  const auto r = itest::delaylab({});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, StartsWith("delaylab: a command is needed"));
  for (const char* c : {"run ", "validate ", "suite ", "analyze ", "plugins ", "describe ", "examples ", "help "})
    CHECK_THAT(r.err, Contains(std::string("\n  ") + c));
  CHECK_THAT(r.err, !Contains("A subcommand is required"));
}

TEST_CASE("cli: an unknown command is named, with a near miss and the commands", "[cli]") {
  auto r = itest::delaylab({"frobnicate"});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, StartsWith("delaylab: error: unknown command 'frobnicate'\n"));
  CHECK_THAT(r.err, Contains("\n  run "));
  r = itest::delaylab({"rnu", "x.toml"});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, StartsWith("delaylab: error: unknown command 'rnu'; did you mean 'run'?"));
}

TEST_CASE("cli: help and version as words, and what --help says", "[cli]") {
  const auto help = itest::delaylab({"help"});
  CHECK(help.exit_code == 0);
  CHECK_THAT(help.out, Contains("Usage: delaylab"));
  CHECK_THAT(help.out, Contains("Exit codes: 0 ok, 1 a run failed"));
  CHECK_THAT(help.out, Contains("3 an expectation failed"));
  CHECK_THAT(help.out, Contains("DELAYLAB_PLUGIN_PATH"));
  const auto dash = itest::delaylab({"--help"});
  CHECK(dash.exit_code == 0);
  CHECK(dash.out == help.out);

  const auto run_help = itest::delaylab({"help", "run"});
  CHECK(run_help.exit_code == 0);
  CHECK_THAT(run_help.out, Contains("Usage: delaylab run"));
  CHECK_THAT(run_help.out, Contains("--set"));
  const auto no_topic = itest::delaylab({"help", "frobnicate"});
  CHECK(no_topic.exit_code == 2);
  CHECK_THAT(no_topic.err, StartsWith("delaylab: error: no command 'frobnicate'"));

  const auto version = itest::delaylab({"version"});
  CHECK(version.exit_code == 0);
  CHECK_THAT(version.out, StartsWith("delaylab "));
  CHECK_THAT(version.out, Contains("(plugin ABI "));
  CHECK(version.out == itest::delaylab({"--version"}).out);
}

TEST_CASE("cli: plugins --json and describe --json give typed defaults", "[cli]") {
  const auto all = itest::delaylab({"plugins", "--json"});
  REQUIRE(all.exit_code == 0);
  const auto list = nlohmann::json::parse(all.out);
  const auto d = itest::delaylab({"describe", "pid", "--json"});
  REQUIRE(d.exit_code == 0);
  const auto pid = nlohmann::json::parse(d.out);
  CHECK(pid.at("name") == "pid");
  CHECK(pid.at("kind") == "controller");
  bool found = false;
  for (const auto& p : list)
    if (p.at("name") == "pid") {
      found = true;
      CHECK(p == pid);
    }
  CHECK(found);
  std::map<std::string, nlohmann::json> params;
  for (const auto& p : pid.at("parameters")) params[p.at("name").get<std::string>()] = p;
  CHECK(params.at("ti").at("default").is_number_float());
  CHECK(params.at("ti").at("default").get<double>() == 0.0);
  CHECK(params.at("lookahead").at("default").is_boolean());
  CHECK(!params.at("kp").contains("default"));
  CHECK(params.at("kp").at("required") == true);
  CHECK(params.at("kp").at("written") == "K_p");
  // JSON has no infinity: the open limits as TOML writes them
  CHECK(params.at("u_max").at("default") == "inf");
  for (const auto& p : list)
    if (p.at("name") == "step") {
      for (const auto& q : p.at("parameters"))
        if (q.at("name") == "at") CHECK(q.at("default").is_number_integer());
    }
}

TEST_CASE("cli: describe --all --markdown is the plugin reference, with no path of this machine", "[cli]") {
  const auto r = itest::delaylab({"describe", "--all", "--markdown"});
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, StartsWith("# Plugin reference\n"));
  for (const char* p : {"### arx ", "### smith ", "### kfp ", "### mkfp ", "### pid ", "### step "}) CHECK_THAT(r.out, Contains(p));
  CHECK_THAT(r.out, Contains("| `rw_over_rv` | Rw/Rv |"));
  CHECK_THAT(r.out, !Contains(itest::builtin_plugin_dir().string()));
  CHECK(itest::delaylab({"describe"}).exit_code == 2);
  CHECK(itest::delaylab({"describe", "pid", "--all"}).exit_code == 2);
}

TEST_CASE("cli: delaylab examples lists the examples beside the program, one line each", "[cli]") {
  const auto r = itest::delaylab({"examples"});
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Contains("share/delaylab/examples"));
  CHECK_THAT(r.out, Contains("\n  smith-pi "));
  CHECK_THAT(r.out, Contains("  The paper's first-order plant under the Smith predictor + PI (Fig. 7"));
  CHECK_THAT(r.out, Contains("\n  kfp-pi "));
  CHECK_THAT(r.out, Contains("Run one: delaylab run "));
}

TEST_CASE("cli: --set section={…} replaces the whole section, so plugins switch", "[cli][set]") {
  const fs::path work = itest::fresh_dir("set_section");
  const std::string file = example("smith-pi.toml").string();
  // the key the file gives the Smith predictor is unknown to the KFP: the message says how to switch
  const auto refused = itest::delaylab({"validate", file, "--set", "predictor.plugin=kfp"}, {}, work);
  CHECK(refused.exit_code == 2);
  CHECK_THAT(refused.err, Contains("predictor.alpha: unknown parameter of predictor 'kfp'"));
  CHECK_THAT(refused.err, Contains("replace the whole section: --set 'predictor={plugin = \"kfp\", …}'"));

  const fs::path out = work / "out";
  const auto r = itest::delaylab({"run", file, "--set", "predictor={plugin = \"kfp\", rw_over_rv = 0.02}", "--out",
                                  out.string(), "-q"},
                                 {}, work);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto s = nlohmann::json::parse(itest::read_text(out / "summary.json"));
  const auto& p = s.at("experiment").at("predictor");
  CHECK(p.at("plugin") == "kfp");
  CHECK(p.at("params").at("rw_over_rv").get<double>() == 0.02);
  CHECK(!p.at("params").contains("alpha"));

  // a later --set applies inside the new section; a mistake in it names the --set
  const auto later = itest::delaylab({"validate", file, "--set", "predictor={plugin = \"kfp\"}", "--set",
                                      "predictor.rw_over_rv=-1"},
                                     {}, work);
  CHECK(later.exit_code == 2);
  CHECK_THAT(later.err, StartsWith("delaylab: error: --set predictor.rw_over_rv=-1: predictor.rw_over_rv: "));
  const auto inner = itest::delaylab({"validate", file, "--set", "predictor={plugin = \"kfp\", alpha = 0.5}"}, {}, work);
  CHECK(inner.exit_code == 2);
  CHECK_THAT(inner.err, StartsWith("delaylab: error: --set predictor={plugin = \"kfp\", alpha = 0.5}: predictor.alpha: "
                                   "unknown parameter of predictor 'kfp'"));
  // [[disturbance]] entries are replaced one at a time
  const auto whole = itest::delaylab({"validate", file, "--set", "disturbance={plugin = \"ramp\"}"}, {}, work);
  CHECK(whole.exit_code == 2);
  CHECK_THAT(whole.err, Contains("replace one of them, e.g. disturbance[0]={…}"));
  const auto one = itest::delaylab({"validate", file, "--set", "disturbance[0]={plugin = \"ramp\", slope = 0.001}"}, {}, work);
  INFO(one.err);
  CHECK(one.exit_code == 0);
}

TEST_CASE("cli: the plugin guide's worked example loads, runs, and its realization agrees with its runs", "[cli][docs]") {
  const fs::path dir = itest::plugin_case_dir("smoothed");
  const fs::path example_dir = itest::source_dir() / ".." / ".." / "docs" / "examples" / "smoothed";
  const auto d = itest::delaylab({"describe", "smoothed", "--plugin-path", dir.string()});
  INFO(d.err);
  REQUIRE(d.exit_code == 0);
  CHECK_THAT(d.out, Contains("lambda [λ] (number) = 0.5"));

  const fs::path work = itest::fresh_dir("guide_example");
  const fs::path out = work / "out";
  const auto r = itest::delaylab(
      {"run", (example_dir / "smoothed.toml").string(), "--plugin-path", dir.string(), "--out", out.string(), "-q"}, {}, work);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto s = nlohmann::json::parse(itest::read_text(out / "summary.json"));
  const auto& exact = s.at("cells").at(0).at("exact");
  CHECK(exact.at("linear") == true);  // the host accepted the realization
  CHECK(exact.at("stable") == true);
  // a wrong realization puts the Monte Carlo means far from the exact values: Holm's test flags them
  const auto& check = s.at("exact").at("check");
  CHECK(check.at("compared").get<int>() >= 5);
  CHECK(check.at("flagged").get<int>() == 0);
  // the extra signal is recorded, and drawn under its label
  CHECK_THAT(itest::read_text(out / "trace.csv"), StartsWith("t,y,y_true,y_sp,u,xi,yhat,y_s\n"));
  CHECK(fs::is_regular_file(out / "response.png"));
}
