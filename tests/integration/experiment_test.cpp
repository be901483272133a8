// Validation of experiment files and --set overrides, through the CLI of this
// build. Each malformed file in tests/integration/bad_experiments/ has one
// fault; `delaylab validate` and `delaylab run` must both refuse it with exit
// code 2 and the same message, naming the file, the line of the fault (found
// in the file itself, not hard-coded), the parameter path and what is wrong,
// and a refused `run` must leave nothing behind.
#include <fstream>
#include "cli_runner.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <map>
#include <optional>

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;

namespace {

struct Refusal {
  std::string file;                 // in bad_experiments/
  std::optional<std::string> line;  // text on the line the message must point to; nullopt: no line (file only)
  std::string path;                 // the parameter path the message must name
  std::vector<std::string> says;    // further phrases of the message
  std::vector<std::string> sets = {};  // --set overrides to pass
};

// `delaylab validate` and `delaylab run` on `file`: both exit 2 with the same
// message; the run leaves neither its output folder nor a file in its working folder.
void check_refused(const fs::path& file, const std::string& expected_prefix, const std::string& path,
                   const std::vector<std::string>& says, const std::vector<std::string>& sets,
                   const std::string& scratch_name) {
  std::vector<std::string> set_args;
  for (const auto& s : sets) set_args.insert(set_args.end(), {"--set", s});

  const fs::path work = itest::fresh_dir(scratch_name);
  std::vector<std::string> validate{"validate", file.string()};
  validate.insert(validate.end(), set_args.begin(), set_args.end());
  const auto v = itest::delaylab(validate, {}, work);
  {
    INFO("delaylab validate: stdout: " << v.out << "\nstderr: " << v.err);
    CHECK(v.exit_code == 2);
    CHECK_THAT(v.err, StartsWith("delaylab: error: " + expected_prefix));
    if (!path.empty()) CHECK_THAT(v.err, Contains(": " + path + ": "));
    for (const auto& s : says) CHECK_THAT(v.err, Contains(s));
    CHECK_THAT(v.out, !Contains(": ok"));
  }

  const fs::path out = work / "out";
  std::vector<std::string> run{"run", file.string(), "--out", out.string(), "--quiet"};
  run.insert(run.end(), set_args.begin(), set_args.end());
  const auto r = itest::delaylab(run, {}, work);
  INFO("delaylab run: stdout: " << r.out << "\nstderr: " << r.err);
  CHECK(r.exit_code == 2);
  CHECK(r.err == v.err);
  // nothing half-written: no output folder content, no stray file in the working folder
  const auto left = itest::files_under(work);
  for (const auto& f : left) INFO("left behind: " << f.string());
  CHECK(left.empty());
}

void check_refused(const Refusal& c) {
  const fs::path file = itest::bad_experiment(c.file);
  REQUIRE(fs::exists(file));
  const std::string prefix =
      c.line ? file.string() + ":" + std::to_string(itest::line_of(file, *c.line)) + ":" : file.string() + ": ";
  check_refused(file, prefix, c.path, c.says, c.sets, "bad_" + fs::path(c.file).stem().string());
}

nlohmann::json run_ok(const fs::path& file, const std::vector<std::string>& sets, const std::string& scratch_name) {
  const fs::path work = itest::fresh_dir(scratch_name);
  const fs::path out = work / "out";
  std::vector<std::string> args{"run", file.string(), "--out", out.string(), "--quiet"};
  for (const auto& s : sets) args.insert(args.end(), {"--set", s});
  const auto r = itest::delaylab(args, {}, work);
  INFO("delaylab run: stdout: " << r.out << "\nstderr: " << r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.err.empty());
  REQUIRE(fs::is_regular_file(out / "trace.csv"));
  REQUIRE(fs::is_regular_file(out / "summary.json"));
  return nlohmann::json::parse(itest::read_text(out / "summary.json"));
}

}  // namespace

// --------------------------------------------------------------------------
// Malformed files

TEST_CASE("experiment: unknown section, with did-you-mean", "[experiment]") {
  check_refused({"unknown_section.toml", "[predicter]", "predicter",
                 {"unknown section; did you mean [predictor]?", "valid: experiment, plant"}});
}

TEST_CASE("experiment: unknown key in [predictor], near miss alpah", "[experiment]") {
  check_refused({"unknown_key_near_miss.toml", "alpah = 0.5", "predictor.alpah",
                 {"unknown parameter of predictor 'smith'; did you mean 'alpha'?", "(valid: plugin, alpha)"}});
}

TEST_CASE("experiment: a string where a number is declared", "[experiment]") {
  check_refused({"wrong_type.toml", "kp = \"-1.36\"", "controller.kp", {"expected a finite number"}});
}

TEST_CASE("experiment: a fractional number where an integer is declared", "[experiment]") {
  check_refused({"float_for_integer.toml", "samples = 100.5", "experiment.samples", {"expected an integer"}});
}

TEST_CASE("experiment: out of range, alpha = 1.5", "[experiment]") {
  check_refused({"out_of_range.toml", "alpha = 1.5", "predictor.alpha", {"1.5 is out of range", "expected a number in [0"}});
}

TEST_CASE("experiment: a continuous plant that cannot be sampled to double precision, naming den", "[experiment]") {
  check_refused({"tf_not_sampleable.toml", "den = [", "plant.den",
                 {"static gain", "when sampled at Ts = 1.0 s", "double precision"}});
}

TEST_CASE("experiment: missing required parameter kp, reported at [controller]", "[experiment]") {
  check_refused({"missing_required_parameter.toml", "[controller]", "controller.kp",
                 {"missing required parameter of controller 'pid'", "a finite number"}});
}

TEST_CASE("experiment: missing [plant] section", "[experiment]") {
  check_refused({"missing_section.toml", std::nullopt, "plant", {"missing required section [plant]"}});
}

TEST_CASE("experiment: missing samples, reported at [experiment]", "[experiment]") {
  check_refused({"missing_samples.toml", "[experiment]", "experiment.samples",
                 {"missing required parameter of [experiment]", "an integer"}});
}

TEST_CASE("experiment: unknown plugin name lists the available ones", "[experiment]") {
  check_refused({"unknown_plugin.toml", "plugin = \"smtih\"", "predictor.plugin",
                 {"unknown predictor plugin 'smtih'; available predictor plugins: ", "smith", "did you mean 'smith'?"}});
}

TEST_CASE("experiment: a plugin name of another kind says which kind it is", "[experiment]") {
  check_refused({"plugin_of_another_kind.toml", "# a predictor, not a disturbance",
                 "disturbance[0].plugin",
                 {"unknown disturbance plugin 'smith' ('smith' is a predictor plugin)", "available disturbance plugins: ",
                  "step"}});
}

TEST_CASE("experiment: TOML syntax error, with line and column", "[experiment]") {
  const fs::path file = itest::bad_experiment("syntax_error.toml");
  const int line = itest::line_of(file, "kp =");
  // toml++ reports the error where the value should start: line of `kp =`, column 5
  check_refused(file, file.string() + ":" + std::to_string(line) + ":5: TOML syntax error: ", "",
                {"expected value"}, {}, "bad_syntax_error");
}

TEST_CASE("experiment: a string in a list of numbers", "[experiment]") {
  check_refused({"wrong_type_in_list.toml", "a = [\"x\"]", "plant.a", {"expected a list of numbers"}});
}

TEST_CASE("experiment: a set-point step at a negative sample", "[experiment]") {
  check_refused({"bad_setpoint_step.toml", "at = -5", "setpoint.steps[1].at", {"expected an integer sample index in [0, 10000000]"}});
}

TEST_CASE("experiment: an unknown key in [setpoint]", "[experiment]") {
  check_refused({"setpoint_unknown_key.toml", "step = [", "setpoint.step",
                 {"unknown key; did you mean 'steps'?", "(valid: initial, steps)"}});
}

TEST_CASE("experiment: a negative plant delay", "[experiment]") {
  check_refused({"negative_delay.toml", "delay = -1", "plant.delay", {"-1 is out of range", "an integer in [0, 300]"}});
}

TEST_CASE("experiment: integers written as floats far out of range (a sample count, a step's time)", "[experiment]") {
  // refused with the range, and never converted: toml++'s float-to-integer
  // conversion of 1e300 is undefined behaviour (the sanitizer stage runs this)
  check_refused({"huge_float_samples.toml", "samples = 1e300", "experiment.samples", {"expected an integer in [1, "}});
  check_refused({"huge_float_step_time.toml", "steps = [{ at = 1e300", "setpoint.steps[0].at",
                 {"expected an integer sample index"}});
}

TEST_CASE("experiment: an unknown key in the second [[disturbance]]", "[experiment]") {
  check_refused({"disturbance_unknown_key.toml", "sise = -0.4", "disturbance[1].sise",
                 {"unknown parameter of disturbance 'step'; did you mean 'size'?"}});
}

TEST_CASE("experiment: a metrics window outside the horizon", "[experiment]") {
  check_refused({"metrics_window_outside_horizon.toml", "[metrics]", "metrics",
                 {"the window [start, end) = [20, 150)", "within the horizon of 100 samples"}});
}

TEST_CASE("experiment: the plant's own check, b longer than a, at the line of b", "[experiment]") {
  check_refused({"b_longer_than_a.toml", "b = [-0.1717, 0.05, 0.01]", "plant.b",
                 {"has 3 coefficients but the order n = 1"}});
}

TEST_CASE("experiment: a design-model override longer than the order, at the line of model.b", "[experiment]") {
  check_refused({"model_override_inconsistent.toml", "b = [-0.1717, 0.02]", "model.b",
                 {"has 2 coefficients but the order n = 1"}});
}

TEST_CASE("experiment: the pid controller's own check, u_min >= u_max, at the line of u_max", "[experiment]") {
  check_refused({"pid_limits_inverted.toml", "u_max = -1.0", "controller.u_max", {"u_max must be greater than u_min"}});
}

TEST_CASE("experiment: the smith predictor's own check, alpha = 0, at the line of alpha", "[experiment]") {
  check_refused({"smith_alpha_zero.toml", "alpha = 0.0", "predictor.alpha", {"never updates the filter"}});
}

TEST_CASE("experiment: a file that does not exist", "[experiment]") {
  const fs::path file = itest::bad_experiment("no_such_file.toml");
  check_refused(file, file.string() + ": ", "", {"cannot read the experiment file"}, {}, "bad_no_such_file");
}

// --------------------------------------------------------------------------
// Valid files (controls)

TEST_CASE("experiment: integers where numbers are declared are accepted as numbers", "[experiment]") {
  const fs::path file = itest::experiment("integers_for_numbers.toml");
  const auto v = itest::delaylab({"validate", file.string()});
  INFO("stderr: " << v.err);
  CHECK(v.exit_code == 0);
  CHECK_THAT(v.out, Contains(file.string() + ": ok"));

  const auto s = run_ok(file, {}, "ok_integers");
  const auto& x = s.at("experiment");
  for (const auto& [section, key, value] : std::vector<std::tuple<std::string, std::string, double>>{
           {"predictor", "alpha", 1.0}, {"controller", "kp", -1.0}, {"controller", "ti", 14.0},
           {"plant", "disturbance_gain", 1.0}}) {
    INFO(section << "." << key);
    const auto& p = x.at(section).at("params").at(key);
    CHECK(p.is_number_float());
    CHECK(p.get<double>() == value);
  }
  CHECK(x.at("disturbance").at(0).at("params").at("size").is_number_float());
  CHECK(x.at("disturbance").at(0).at("params").at("at") == 40);
  CHECK(x.at("setpoint").at("steps").at(0).at("value").get<double>() == 2.0);
  CHECK(s.at("status").at("failed") == 0);
}

TEST_CASE("experiment: the valid base file of the --set tests runs", "[experiment][set]") {
  const auto s = run_ok(itest::experiment("good.toml"), {}, "ok_good");
  CHECK(s.at("experiment").at("plant").at("params").at("measurement_noise_variance").get<double>() == 0.1);
  CHECK(s.at("experiment").at("predictor").at("params").at("alpha").get<double>() == 1.0);
}

// --------------------------------------------------------------------------
// --set overrides

namespace {
void check_set_refused(const std::string& assignment, const std::string& path, const std::vector<std::string>& says,
                       const std::string& scratch_name) {
  const fs::path file = itest::experiment("good.toml");
  // the message names the --set, not a line of the file (even where the file sets the same key)
  check_refused(file, "--set " + assignment + ": ", path, says, {assignment}, scratch_name);
}
}  // namespace

TEST_CASE("experiment: --set out of range names the --set", "[experiment][set]") {
  check_set_refused("predictor.alpha=2", "predictor.alpha", {"is out of range", "expected a number in [0"}, "set_alpha");
}

TEST_CASE("experiment: --set with a near-miss key suggests the declared one", "[experiment][set]") {
  check_set_refused("predictor.alpah=0.5", "predictor.alpah",
                    {"unknown parameter of predictor 'smith'; did you mean 'alpha'?"}, "set_alpah");
}

TEST_CASE("experiment: --set on a [[disturbance]] entry that does not exist", "[experiment][set]") {
  check_set_refused("disturbance[5].size=1", "",
                    {"'disturbance[5]' does not exist (the file has 1 [[disturbance]] entries)"}, "set_disturbance5");
}

TEST_CASE("experiment: --set with a bare word where a number is declared", "[experiment][set]") {
  check_set_refused("controller.kp=fast", "controller.kp", {"expected a finite number"}, "set_bare_word");
}

TEST_CASE("experiment: --set without '='", "[experiment][set]") {
  check_set_refused("predictor.alpha", "", {"expected path=value"}, "set_no_equals");
}

TEST_CASE("experiment: --set of a path without a key", "[experiment][set]") {
  check_set_refused("predictor=0.5", "", {"needs a section and a key"}, "set_no_key");
}

TEST_CASE("experiment: --set of a section the file does not have names the --set", "[experiment][set]") {
  // The section comes from the --set alone, so the message must blame the --set, not the file.
  check_set_refused("predictorr.alpha=1", "predictorr", {"unknown section; did you mean [predictor]?"},
                    "set_new_section");
}

TEST_CASE("experiment: --set that makes the metrics window invalid names the --set", "[experiment][set]") {
  check_set_refused("metrics.end=500", "metrics", {"within the horizon of 120 samples"}, "set_metrics_end");
}

TEST_CASE("experiment: a valid --set is applied and echoed in summary.json", "[experiment][set]") {
  const auto s = run_ok(itest::experiment("good.toml"), {"plant.measurement_noise_variance=0"}, "set_noise_zero");
  const auto& v = s.at("experiment").at("plant").at("params").at("measurement_noise_variance");
  CHECK(v.is_number());
  CHECK(v.get<double>() == 0.0);
  // the other parameters keep the file's values
  CHECK(s.at("experiment").at("plant").at("params").at("process_noise_variance").get<double>() == 0.001);
}

TEST_CASE("experiment: a --set fixes a bad value of the file before validation", "[experiment][set]") {
  const auto s = run_ok(itest::bad_experiment("out_of_range.toml"), {"predictor.alpha=0.5"}, "set_fixes_file");
  CHECK(s.at("experiment").at("predictor").at("params").at("alpha").get<double>() == 0.5);
}

TEST_CASE("experiment: a refused run leaves earlier results in its --out folder untouched", "[experiment]") {
  const fs::path work = itest::fresh_dir("refused_run_keeps_old");
  const fs::path out = work / "out";
  const auto ok = itest::delaylab({"run", itest::experiment("good.toml").string(), "--out", out.string(), "--quiet"}, {}, work);
  REQUIRE(ok.exit_code == 0);
  auto snapshot = [&] {
    std::map<std::string, std::string> files;
    for (const auto& f : itest::files_under(work)) files[f.string()] = itest::read_text(f);
    return files;
  };
  const auto before = snapshot();
  REQUIRE(before.count((out / "trace.csv").string()) == 1);
  REQUIRE(before.count((out / "summary.json").string()) == 1);

  const auto bad = itest::delaylab({"run", itest::experiment("good.toml").string(), "--out", out.string(), "--quiet",
                                    "--set", "predictor.alpha=2"},
                                   {}, work);
  INFO("stderr: " << bad.err);
  CHECK(bad.exit_code == 2);
  const auto after = snapshot();
  // the same files (no temporary left over, none removed) with the same contents
  CHECK(after.size() == before.size());
  for (const auto& [name, text] : before) {
    INFO("file " << name);
    REQUIRE(after.count(name) == 1);
    CHECK(after.at(name) == text);
  }
}

TEST_CASE("experiment: a controller refuses a predictor that lacks the horizon it reads", "[experiment][cli]") {
  const fs::path dir = itest::fresh_dir("partial_horizon");
  const fs::path file = dir / "partial.toml";
  {
    std::ofstream f(file);
    f << "[experiment]\nname = \"partial\"\nsamples = 50\n"
         "[plant]\nplugin = \"arx\"\na = [-1.8954, 0.8981]\nb = [0.7975, -0.7758]\ndelay = 3\n"
         "[predictor]\nplugin = \"partial_horizon\"\n"
         "[controller]\nplugin = \"predictive\"\n";
  }
  const std::string path = itest::plugin_case_dir("partial_horizon").string();
  const fs::path out = dir / "out";
  // Eq. 31 reads ŷ(t+d+1−k|t), k = 1 … n: refused before anything runs
  const auto bad = itest::delaylab({"run", file.string(), "--out", out.string(), "--plugin-path", path});
  INFO(bad.err);
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.err, Catch::Contains("controller 'predictive' needs the predictions") &&
                          Catch::Contains("predictor 'partial_horizon' provides only"));
  CHECK(itest::files_under(out).empty());
  // the incremental law (Eq. 32) reads only ŷ(t+d|t): accepted
  const auto ok = itest::delaylab({"validate", file.string(), "--plugin-path", path, "--set",
                                   "controller.plugin=incremental_predictive"});
  INFO(ok.err);
  CHECK(ok.exit_code == 0);
}
