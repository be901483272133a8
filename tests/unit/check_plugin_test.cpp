// `delaylab check-plugin`: the verdicts on the built-in plugins, on test
// plugins that break what the engine relies on (a realization that lies by
// 1e-7, a crash on a NaN input), and the refusal of bad input (exit 2).
#include "cli_support.hpp"

#include <catch2/catch.hpp>

using namespace delaylab::test;

namespace {

std::string plugin(const std::string& name) { return "'" + std::string(DELAYLAB_PLUGIN_DIR) + "/delaylab_" + name + ".so'"; }
std::string test_plugin(const std::string& name) {
  return "'" + std::string(DELAYLAB_TEST_PLUGIN_DIR) + "/delaylab_test_" + name + ".so'";
}

// The verdict of each check, from --json.
std::map<std::string, std::string> verdicts(const CliResult& r) {
  std::map<std::string, std::string> v;
  const nlohmann::json report = nlohmann::json::parse(r.out);  // kept: the loop reads into it
  for (const auto& c : report.at("checks")) v[c.at("check").get<std::string>()] = c.at("verdict").get<std::string>();
  return v;
}

}  // namespace

TEST_CASE("a linear built-in passes every check, with its realization compared", "[check-plugin]") {
  Scratch s("check-plugin-smith");
  const CliResult r = run_cli(s, "check-plugin " + plugin("smith") + " --set alpha=0.4");
  INFO(r.out << r.err);
  CHECK(r.code == 0);
  for (const char* line : {"PASS parameters:", "PASS determinism:", "PASS restart:", "PASS realization:", "PASS lanes:",
                           "PASS bad-inputs:"})
    CHECK(r.out.find(line) != std::string::npos);
  CHECK(r.out.find("alpha = 0.4") != std::string::npos);  // the --set value applied
  CHECK(r.out.find("first-order plant") != std::string::npos);  // the context is stated
  const CliResult j = run_cli(s, "check-plugin " + plugin("smith") + " --json");
  REQUIRE(j.code == 0);
  CHECK(nlohmann::json::parse(j.out).at("passed") == true);
  CHECK(verdicts(j) == std::map<std::string, std::string>{{"parameters", "PASS"}, {"determinism", "PASS"},
                                                          {"restart", "PASS"}, {"realization", "PASS"},
                                                          {"lanes", "PASS"}, {"bad-inputs", "PASS"}});
}

TEST_CASE("a noisy plant's realization is compared by differencing two runs of one seed", "[check-plugin]") {
  Scratch s("check-plugin-arx");
  const CliResult r = run_cli(s, "check-plugin " + plugin("arx") +
                                     " --set process_noise_variance=0.1 --set measurement_noise_variance=0.2 --json");
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  CHECK(verdicts(r).at("realization") == "PASS");
  CHECK(r.out.find("differencing") != std::string::npos);
}

TEST_CASE("a noisy disturbance's realization is driven by the plugin's own draws", "[check-plugin]") {
  Scratch s("check-plugin-white");
  const CliResult r = run_cli(s, "check-plugin " + plugin("white") + " --set variance=2.0 --set mean=0.3 --json");
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  CHECK(verdicts(r).at("realization") == "PASS");
  CHECK(r.out.find("the plugin's own draws") != std::string::npos);
}

TEST_CASE("a realization off by 1e-7 fails the realization check, and only it (exit 1)", "[check-plugin]") {
  Scratch s("check-plugin-wrong");
  const CliResult r = run_cli(s, "check-plugin " + test_plugin("wrong_realization"));
  INFO(r.out << r.err);
  CHECK(r.code == 1);
  CHECK(r.out.find("FAIL realization:") != std::string::npos);
  CHECK(r.out.find("1 of 6 checks failed") != std::string::npos);
  const CliResult j = run_cli(s, "check-plugin " + test_plugin("wrong_realization") + " --json");
  CHECK(j.code == 1);
  const auto v = verdicts(j);
  CHECK(v.at("realization") == "FAIL");
  CHECK(v.at("determinism") == "PASS");
  CHECK(v.at("bad-inputs") == "PASS");
  CHECK(nlohmann::json::parse(j.out).at("passed") == false);
}

TEST_CASE("lanes that reorder the scalar arithmetic fail the lanes check, and only it (exit 1)", "[check-plugin]") {
  Scratch s("check-plugin-wrong-lanes");
  const CliResult j = run_cli(s, "check-plugin " + test_plugin("wrong_lanes") + " --json");
  INFO(j.out << j.err);
  CHECK(j.code == 1);
  const auto v = verdicts(j);
  CHECK(v.at("lanes") == "FAIL");
  for (const char* other : {"parameters", "determinism", "restart", "bad-inputs"}) CHECK(v.at(other) == "PASS");
  CHECK(j.out.find("lane 0 differs from an instance run alone: yhat") != std::string::npos);
  // a plugin without lanes of its own is a SKIP, not a FAIL
  const CliResult none = run_cli(s, "check-plugin " + test_plugin("wrong_realization") + " --json");
  CHECK(verdicts(none).at("lanes") == "SKIP");
}

TEST_CASE("every built-in plugin has lanes of its own, and passes the lanes check", "[check-plugin]") {
  Scratch s("check-plugin-all-lanes");
  for (const char* name : {"arx", "fopdt", "sopdt", "ipdt", "tf", "none", "smith", "imc", "filtered_smith", "kfp",
                           "mkfp", "pid", "predictive", "incremental_predictive", "gpc", "lqg", "minimum_variance",
                           "white", "ar1", "arma", "random_walk", "random_steps", "drift", "ramp", "sine", "step"}) {
    const CliResult j = run_cli(s, "check-plugin " + plugin(name) + " --json");
    INFO(name << ": " << j.out << j.err);
    CHECK(verdicts(j).at("lanes") == "PASS");
  }
}

TEST_CASE("a plugin that crashes on NaN is a FAIL naming the input, not a crash of check-plugin",
          "[check-plugin]") {
  Scratch s("check-plugin-crash");
  const CliResult r = run_cli(s, "check-plugin " + test_plugin("crash_on_nan"));
  INFO(r.out << r.err);
  CHECK(r.code == 1);
  CHECK(r.out.find("FAIL bad-inputs: the plugin crashed (") != std::string::npos);
  CHECK(r.out.find("on NaN in y at sample") != std::string::npos);
  CHECK(r.out.find("1 of 6 checks failed") != std::string::npos);  // it went on to its summary
}

TEST_CASE("a plugin that does not repeat itself fails determinism and restart (exit 1)", "[check-plugin]") {
  Scratch s("check-plugin-unrepeatable");
  const CliResult r = run_cli(s, "check-plugin " + test_plugin("unrepeatable") + " --json");
  INFO(r.out << r.err);
  CHECK(r.code == 1);
  const auto v = verdicts(r);
  CHECK(v.at("parameters") == "PASS");
  CHECK(v.at("determinism") == "FAIL");
  CHECK(v.at("restart") == "FAIL");
  CHECK(v.at("realization") == "SKIP");  // no realization claimed
  CHECK(v.at("bad-inputs") == "SKIP");   // a disturbance reads no input
  CHECK(r.out.find("xi at sample 0") != std::string::npos);  // where the runs first differ
}

TEST_CASE("a default outside its own declaration fails the parameters check, naming it", "[check-plugin]") {
  Scratch s("check-plugin-bad-default");
  const CliResult r = run_cli(s, "check-plugin " + test_plugin("bad_default"));
  INFO(r.out << r.err);
  if (r.code == 2) {
    // a loader that checks declarations when it loads a library refuses it first: bad input, naming the parameter
    CHECK(r.err.find("gain") != std::string::npos);
  } else {
    CHECK(r.code == 1);
    CHECK(r.out.find("FAIL parameters: gain: its default 2.0 is outside its declaration") != std::string::npos);
  }
}

TEST_CASE("the context's design model changes with --set model.KEY", "[check-plugin]") {
  Scratch s("check-plugin-context");
  const CliResult r = run_cli(s, "check-plugin " + plugin("kfp") + " --set model.delay=6 --set rw_over_rv=1.0");
  INFO(r.out << r.err);
  CHECK(r.code == 0);
  CHECK(r.out.find("changed by --set: model.delay=6") != std::string::npos);
  CHECK(r.out.find("PASS realization:") != std::string::npos);
}

TEST_CASE("bad input is refused with exit 2, naming what is wrong", "[check-plugin]") {
  Scratch s("check-plugin-bad");
  SECTION("a missing file") {
    const CliResult r = run_cli(s, "check-plugin '" + (s.dir / "nothing.so").string() + "'");
    CHECK(r.code == 2);
    CHECK(r.err.find("nothing.so: no such file") != std::string::npos);
  }
  SECTION("a file that is not a delaylab plugin") {
    const fs::path text = s.write("text.so", "not a library\n");
    const CliResult r = run_cli(s, "check-plugin '" + text.string() + "'");
    CHECK(r.code == 2);
    CHECK(r.err.find("text.so") != std::string::npos);
    CHECK(r.out.empty());
  }
  SECTION("a library that is not a delaylab plugin") {
    const fs::path core = fs::path(DELAYLAB_PLUGIN_DIR).parent_path().parent_path() / "libdelaylab_core.so";
    REQUIRE(fs::exists(core));
    const CliResult r = run_cli(s, "check-plugin '" + core.string() + "'");
    CHECK(r.code == 2);
    CHECK(r.err.find("not a delaylab plugin") != std::string::npos);
    CHECK(r.out.empty());
  }
  SECTION("an unknown parameter") {
    const CliResult r = run_cli(s, "check-plugin " + plugin("smith") + " --set alfa=0.4");
    CHECK(r.code == 2);
    CHECK(r.err.find("alfa") != std::string::npos);
    CHECK(r.err.find("alpha") != std::string::npos);  // did you mean
  }
  SECTION("a value outside its range") {
    const CliResult r = run_cli(s, "check-plugin " + plugin("smith") + " --set alpha=2.0");
    CHECK(r.code == 2);
    CHECK(r.err.find("predictor.alpha") != std::string::npos);
  }
  SECTION("a required parameter without an example, not given") {
    const CliResult r = run_cli(s, "check-plugin " + test_plugin("needs_gain"));
    CHECK(r.code == 2);
    CHECK(r.err.find("gain (a finite number)") != std::string::npos);
    CHECK(r.err.find("--set NAME=VALUE") != std::string::npos);
  }
  SECTION("required parameters with examples: built with them, as it stands") {
    const CliResult r = run_cli(s, "check-plugin " + plugin("fopdt"));
    INFO(r.out << r.err);
    CHECK(r.code == 0);
    CHECK(r.out.find("its declared examples: gain = 2.0, tau = ") != std::string::npos);
    CHECK(r.out.find(", theta = 7.5, ts = 1.0;") != std::string::npos);
    // a value given wins over the example
    const CliResult given = run_cli(s, "check-plugin " + plugin("fopdt") + " --set tau=4.0");
    CHECK(given.code == 0);
    CHECK(given.out.find("tau = 4.0") != std::string::npos);
    CHECK(given.out.find("examples: gain = 2.0, theta = 7.5, ts = 1.0") != std::string::npos);
  }
}
