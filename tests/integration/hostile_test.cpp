// Hostile input through the CLI of this build: what issue 16 found crashing,
// allocating without bound, or accepted by `validate` and then failing `run`
// after it had written files. Each case must be refused at once by both
// `validate` and `run`, with exit code 2 and one message naming the file (and
// line) or the flag, the parameter and what is valid, and `run` must leave
// nothing behind. tests/hostile/hostile.py runs many more such cases (and
// mutated experiment files) against any delaylab binary and tallies them.
#include "cli_runner.hpp"

#include <catch2/catch.hpp>

#include <fstream>
#include <optional>
#include <sys/stat.h>

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;

namespace {

fs::path repo_file(const std::string& path) { return itest::source_dir() / ".." / ".." / path; }

struct Case {
  fs::path file;
  std::vector<std::string> args;  // after the file: --set …, --jobs …
  std::string starts;             // the message's start after "delaylab: error: "
  std::vector<std::string> says;  // phrases of the message
};

// validate and run both refuse, with one message; run writes nothing.
void check_refused(const Case& c, const std::string& scratch) {
  const fs::path work = itest::fresh_dir(scratch);
  auto args_for = [&](std::vector<std::string> a) {
    a.push_back(c.file.string());
    a.insert(a.end(), c.args.begin(), c.args.end());
    return a;
  };
  // validate takes neither --jobs nor --out
  const bool run_only = !c.args.empty() && (c.args.front() == "--jobs");
  std::optional<itest::CliResult> v;
  if (!run_only) {
    v = itest::delaylab(args_for({"validate"}), {}, work);
    INFO("validate: stdout: " << v->out << "\nstderr: " << v->err);
    CHECK(v->exit_code == 2);
    CHECK_THAT(v->err, StartsWith("delaylab: error: " + c.starts));
    for (const auto& s : c.says) CHECK_THAT(v->err, Contains(s));
    CHECK(std::count(v->err.begin(), v->err.end(), '\n') == 1);
  }
  const fs::path out = work / "out";
  auto run_args = args_for({"run"});
  run_args.insert(run_args.end(), {"--out", out.string(), "--quiet"});
  const auto r = itest::delaylab(run_args, {}, work);
  INFO("run: stdout: " << r.out << "\nstderr: " << r.err);
  CHECK(r.exit_code == 2);
  if (v) CHECK(r.err == v->err);
  for (const auto& s : c.says) CHECK_THAT(r.err, Contains(s));
  const auto left = itest::files_under(work);
  for (const auto& f : left) INFO("left behind: " << f.string());
  CHECK(left.empty());
}

// "<file>:<line>:" of the first line holding `needle`.
std::string at(const fs::path& file, const std::string& needle) {
  return file.string() + ":" + std::to_string(itest::line_of(file, needle)) + ":";
}

}  // namespace

// --------------------------------------------------------------------------
// Wrong results that looked right

TEST_CASE("hostile: a delay of 2^32 is refused at the --set (it ran as d = 0)", "[hostile]") {
  const fs::path f = itest::experiment("good.toml");
  check_refused({f, {"--set", "plant.delay=4294967296"}, "--set plant.delay=4294967296: plant.delay: ",
                 {"4294967296 is out of range", "an integer in [0, 300]"}},
                "delay_2_32");
  check_refused({f, {"--set", "model.delay=2000"}, "--set model.delay=2000: model.delay: ", {"in [-1, 300]"}},
                "model_delay");
}

TEST_CASE("hostile: two grid choices with one label are refused at both lines", "[hostile]") {
  const fs::path f = itest::bad_experiment("duplicate_choice_label.toml");
  const int first = itest::line_of(f, "[[grid.predictor]]");
  check_refused({f, {}, "", {"grid.predictor[1].label: a second choice labelled \"SP\"",
                             "the first is at " + f.string() + ":" + std::to_string(first) + ":"}},
                "duplicate_label");
}

// --------------------------------------------------------------------------
// Sizes: counted in checked arithmetic and refused before anything is allocated

TEST_CASE("hostile: replicates that overflow cells × replicates are refused (a segfault)", "[hostile]") {
  const fs::path f = repo_file("experiments/walgama1989/fig04-variance-pi.toml");
  REQUIRE(fs::exists(f));
  check_refused({f, {"--set", "experiment.replicates=922337203685477581"},
                 "--set experiment.replicates=922337203685477581: experiment.replicates: ",
                 {"out of range", "in [1, 1000000000]"}},
                "replicates_overflow");
}

TEST_CASE("hostile: a horizon beyond 10^7 samples is refused (bad_alloc)", "[hostile]") {
  const fs::path f = itest::experiment("good.toml");
  check_refused({f, {"--set", "experiment.samples=10000000000"}, "--set experiment.samples=10000000000: experiment.samples: ",
                 {"in [1, 10000000]"}},
                "samples_1e10");
  check_refused({f, {"--set", "experiment.samples=1e9"}, "--set experiment.samples=1e9: experiment.samples: ",
                 {"1000000000 is out of range"}},
                "samples_1e9");
}

TEST_CASE("hostile: --jobs 2^31 is refused by the option's range", "[hostile]") {
  check_refused({itest::experiment("good.toml"), {"--jobs", "2147483648"}, "", {}}, "jobs_2_31");
  const auto r = itest::delaylab({"run", itest::experiment("good.toml").string(), "--jobs", "2147483648", "-q"},
                                 {}, itest::fresh_dir("jobs_2_31_msg"));
  CHECK_THAT(r.err, Contains("--jobs") && Contains("2147483648"));
  CHECK(itest::delaylab({"validate", itest::experiment("good.toml").string(), "--max-runs", "0"}).exit_code == 2);
}

TEST_CASE("hostile: a 1000 × 1000 grid is refused from its axes' lengths, naming --max-runs", "[hostile]") {
  const fs::path f = itest::bad_experiment("grid_too_large.toml");
  check_refused({f, {}, f.string() + ": the grid has 1000000 cells × 1 replicates = 1000000 runs",
                 {"more than --max-runs 100000", "pass --max-runs 1000000"}},
                "grid_1e6");
  // cells whose count overflows 64 bits: no count to offer
  const fs::path big = itest::fresh_dir("grid_overflow_file") / "overflow.toml";
  std::ofstream(big) << itest::read_text(itest::experiment("good.toml"))
                     << "\n[grid]\n\"controller.kp\" = { linspace = [-0.5, -1.5, 10000000000] }\n"
                        "\"controller.ti\" = { linspace = [5.0, 20.0, 10000000000] }\n";
  check_refused({big, {}, big.string() + ": the grid has more than 2^64 cells", {"more than --max-runs"}}, "grid_overflow");
}

TEST_CASE("hostile: a run that would not fit in memory is refused before it allocates", "[hostile]") {
  // 20 000 cells of 10^7 samples: 1.6 TB of set points alone
  const fs::path f = itest::fresh_dir("memory_file") / "memory.toml";
  std::ofstream(f) << itest::read_text(itest::experiment("good.toml"))
                   << "\n[grid]\n\"controller.kp\" = { linspace = [-0.5, -1.5, 20000] }\n";
  check_refused({f, {"--set", "experiment.samples=10000000", "--max-runs", "20000"},
                 f.string() + ": the run would need about ", {"of memory", "more than this machine's"}},
                "memory");
}

TEST_CASE("hostile: files that are not experiment files are refused at once", "[hostile]") {
  const fs::path dir = itest::fresh_dir("not_files");
  const fs::path fifo = dir / "fifo.toml";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  const fs::path big = dir / "big.toml";
  { std::ofstream(big) << "[experiment]\n"; }
  fs::resize_file(big, 100'000'000);  // sparse: 100 MB that take no room
  // a small binary file of its own: the delaylab binary would do, but under
  // a sanitizer it is more than 1 MB and is refused for its size first
  const fs::path binary = dir / "binary.toml";
  { std::ofstream(binary, std::ios::binary) << std::string("\x7f" "ELF\x02\x01\x01\0\0\0[experiment]\n", 23); }
  struct File {
    fs::path path;
    std::string says;
  };
  const File files[] = {
      {"/dev/zero", "/dev/zero: not a regular file (a device)"},
      {fifo, fifo.string() + ": not a regular file (a FIFO)"},
      {dir, dir.string() + ": not a regular file (a folder)"},
      {binary, binary.string() + ": not a text file (a NUL byte"},
      {big, big.string() + ": 100 MB, more than an experiment file may be (1 MB)"},
  };
  for (const auto& f : files) {
    INFO(f.path.string());
    for (const char* command : {"validate", "run"}) {
      const fs::path work = itest::fresh_dir("not_files_run");
      const auto r = itest::delaylab({command, f.path.string()}, {}, work);
      INFO(command << ": " << r.err);
      CHECK(r.exit_code == 2);
      CHECK_THAT(r.err, StartsWith("delaylab: error: " + f.says));
      CHECK(itest::files_under(work).empty());
    }
  }
}

// --------------------------------------------------------------------------
// validate means it: what would fail after the runs is refused before them

TEST_CASE("hostile: plots that cannot be drawn are refused by validate (run wrote files, then failed)", "[hostile]") {
  for (const auto& [file, says] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"plot_unknown_signal.toml", {"plot 'response'.signals: 'y_hat' is not a signal", "did you mean 'yhat'?"}},
           {"plot_replicate_beyond.toml", {"plot 'response'.replicate: 99 is beyond the experiment's 2 replicate(s)"}},
           {"plot_reversed_range.toml", {"plot 'response'.range: [80, 20] must be finite and increasing"}},
       }) {
    INFO(file);
    const fs::path f = itest::bad_experiment(file);
    check_refused({f, {}, at(f, "[[plot]]"), says}, "plot_" + fs::path(file).stem().string());
  }
}

TEST_CASE("hostile: non-finite numbers are refused at their line, naming the parameter", "[hostile]") {
  struct File {
    std::string file, line, says;
  };
  for (const auto& c : std::vector<File>{
           {"kp_inf.toml", "kp = inf", "controller.kp: inf is not finite: expected a finite number"},
           {"variance_inf.toml", "measurement_noise_variance = inf", "plant.measurement_noise_variance: inf is not finite"},
           {"logspace_overflow.toml", "logspace", "grid.predictor.rw_over_rv: 10^400"},
           {"setpoint_nan.toml", "value = nan", "setpoint.steps[0].value: expected a finite number"},
           {"expect_value_nan.toml", "[[expect]]", "expect[0].value: expected a finite number"},
           {"expect_negative_tolerance.toml", "[[expect]]", "expect[0].tolerance: expected a number ≥ 0"},
       }) {
    INFO(c.file);
    const fs::path f = itest::bad_experiment(c.file);
    check_refused({f, {}, at(f, c.line), {c.says}}, "nonfinite_" + fs::path(c.file).stem().string());
  }
  // a NaN set point is the file's, not the controller's
  const auto r = itest::delaylab({"validate", itest::bad_experiment("setpoint_nan.toml").string()});
  CHECK_THAT(r.err, !Contains("controller"));
  // inf where the declaration means "no limit" stays valid
  CHECK(itest::delaylab({"validate", itest::experiment("good.toml").string(), "--set", "controller.u_max=inf"})
            .exit_code == 0);
  check_refused({itest::experiment("good.toml"), {"--set", "controller.u_min=inf"},
                 "--set controller.u_min=inf: controller.u_min: ", {"inf is not finite", "a finite number or -inf"}},
                "u_min_inf");
}

// Continuous plants and times in seconds: what they turn into samples, and
// how many, is checked like an integer parameter (a dead time of 10^5
// samples built a state space of 10^5 states; 1e300 s was converted to an
// int64 it does not fit, undefined behaviour).
TEST_CASE("hostile: continuous plants and times in seconds stay within what is simulated", "[hostile]") {
  const fs::path f = repo_file("experiments/examples/level-loop-load.toml");
  REQUIRE(fs::exists(f));
  check_refused({f, {"--set", "plant.theta=1000"}, "--set plant.theta=1000: plant.theta: ", {"1000.0 samples of Ts = 1.0 s", "at most 300 are simulated"}},
                "theta_1000");
  check_refused({f, {"--set", "plant.plugin=\"tf\"", "--set", "plant.den=" + [] {
                   std::string den = "[1.0";
                   for (int i = 0; i < 101; ++i) den += ", 1.0";
                   return den + "]";
                 }()},
                 "", {"plant.den: D(s) has degree 101; delaylab simulates orders n ≤ 100"}},
                "tf_order_101");
  for (const char* v : {"inf", "nan", "-inf"}) {
    INFO(v);
    check_refused({f, {"--set", std::string("experiment.horizon_s=") + v}, "", {"experiment.horizon_s: expected a finite number of seconds"}},
                  std::string("horizon_") + (v[0] == '-' ? "minf" : v));
  }
  check_refused({f, {"--set", "experiment.horizon_s=1e300"}, "",
                 {"experiment.horizon_s: 1e+300 s is 1e+300 samples", "at most the longest horizon, 10000000 samples"}},
                "horizon_1e300");
  check_refused({f, {"--set", "metrics.start_s=-1e300"}, "", {"metrics.start_s: -1e+300 s is -1e+300 samples"}},
                "start_minus_1e300");
}

TEST_CASE("hostile: the integer parameters of drift and the orders of arma are range-checked", "[hostile]") {
  // good.toml with its step disturbance replaced
  auto with_disturbance = [](const std::string& name, const std::string& section) {
    std::string text = itest::read_text(itest::experiment("good.toml"));
    const std::string step = "plugin = \"step\"\nat = 60\nsize = 0.4\n";
    REQUIRE(text.find(step) != std::string::npos);
    text.replace(text.find(step), step.size(), section);
    const fs::path f = itest::fresh_dir(name + "_file") / (name + ".toml");
    std::ofstream(f) << text;
    return f;
  };
  const fs::path drift = with_disturbance("drift", "plugin = \"drift\"\nearliest = 4294967296\n");
  check_refused({drift, {}, at(drift, "earliest = "), {"disturbance[0].earliest", "in [0, 10000000]"}}, "drift_earliest");
  std::string a = "a = [0.1";
  for (int i = 0; i < 100; ++i) a += ", 0.0";
  const fs::path arma = with_disturbance("arma", "plugin = \"arma\"\n" + a + "]\n");
  check_refused({arma, {}, "", {"disturbance[0].a: 101 coefficients; delaylab simulates orders ≤ 100"}}, "arma_order");
}

// --------------------------------------------------------------------------
// Found by tests/hostile/hostile.py

TEST_CASE("hostile: an index on a parameter is refused (plant.delay[0] set plant.delay)", "[hostile]") {
  check_refused({itest::experiment("good.toml"), {"--set", "plant.delay[0]=1"},
                 "--set plant.delay[0]=1: 'plant.delay[0]': a parameter is not indexed", {}},
                "indexed_parameter");
}

TEST_CASE("hostile: integer options are checked as written (2^63 read as 2^63 - 1)", "[hostile]") {
  for (const char* m : {"9223372036854775808", "0", "-5", "1e3", "abc"}) {
    INFO(m);
    const auto v = itest::delaylab({"validate", itest::experiment("good.toml").string(), "--max-runs", m});
    CHECK(v.exit_code == 2);
    CHECK_THAT(v.err, StartsWith(std::string("--max-runs: '") + m + "' is not a whole number in 1 … "));
  }
  check_refused({itest::experiment("good.toml"), {"--jobs", "257"}, "", {}}, "jobs_257");
}

TEST_CASE("hostile: a Ti whose inverse overflows is refused by the controller at validation", "[hostile]") {
  // its linear realization held an infinity, and run (not validate) refused it from the exact analysis
  check_refused({itest::experiment("good.toml"), {"--set", "controller.ti=1e-320"},
                 "--set controller.ti=1e-320: controller.ti: ", {"1/Ti overflows"}},
                "ti_denormal");
}

TEST_CASE("hostile: a frequency response on a log axis through a zero of |G_F| is refused at validation", "[hostile]") {
  // the KFP with Rw = 0 ignores the measurements: G_F = 0, which the log axis cannot draw (after the runs)
  const fs::path f = itest::fresh_dir("gf_zero_file") / "gf_zero.toml";
  std::string text = itest::read_text(itest::experiment("good.toml"));
  text.replace(text.find("plugin = \"smith\"\nalpha = 1.0"), 27, "plugin = \"kfp\"\nrw_over_rv = 0.0");
  std::ofstream(f) << text << "\n[[plot]]\nname = \"gf\"\nkind = \"frequency_response\"\n";
  check_refused({f, {}, at(f, "[[plot]]"), {"plot 'gf'.log_y: |G_F(e^jω)| = 0", "log_y = false draws it"}}, "gf_zero");
}

TEST_CASE("hostile: plots that failed runs leave nothing to draw are a failed run (exit 1), not bad input", "[hostile]") {
  const fs::path f = itest::fresh_dir("failed_plot_file") / "failed_plot.toml";
  std::ofstream(f) << itest::read_text(itest::experiment("good.toml"))
                   << "\n[[plot]]\nname = \"response\"\nkind = \"timeseries\"\n";
  const std::vector<std::string> diverge = {"--set", "plant.measurement_noise_variance=1e18"};
  std::vector<std::string> args = {"validate", f.string()};
  args.insert(args.end(), diverge.begin(), diverge.end());
  CHECK(itest::delaylab(args).exit_code == 0);
  const fs::path work = itest::fresh_dir("failed_plot");
  args = {"run", f.string(), "--out", (work / "out").string(), "--quiet"};
  args.insert(args.end(), diverge.begin(), diverge.end());
  const auto r = itest::delaylab(args, {}, work);
  INFO(r.err);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Contains("plot 'response'") && Contains("run(s) failed, so the plots above could not be drawn"));
  CHECK_FALSE(fs::exists(work / "out"));  // no generation committed (and no lock file: output_generation.hpp)
}
