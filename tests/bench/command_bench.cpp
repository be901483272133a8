// The whole `delaylab run` command, timed as a user times it: the process
// from its start to its exit, with every output written (cells.csv,
// summary.json, the plot's PNG and CSV, index.html). The experiment is
// exact_bench's Fig. 4 loop, KFP (steady state) + PI, over a log-spaced
// Rw/Rv axis with method = "exact":
//
//   BM_run_exact_curve/points:31      the W1-size sweep
//   BM_run_exact_curve/points:10000   a 10 000-point Fig. 4 curve (target: well under a second)
//
//   build/bin/bench_command --benchmark_min_time=2
#include "test_support.hpp"

#include <benchmark/benchmark.h>

#include <chrono>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <spawn.h>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

extern char** environ;

namespace {

namespace fs = std::filesystem;

std::string curve(long points) {
  return std::string("[experiment]\nname = \"curve\"\nsamples = 2000\nmethod = \"exact\"\n") + delaylab::test::first_order_plant +
         "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n"
         "[predictor]\nplugin = \"kfp\"\nmode = \"steady-state\"\nrw_over_rv = 0.01\n[controller]\n" +
         delaylab::test::pi_controller + delaylab::test::setpoint_step + "[metrics]\nstart = 100\n" +
         "[grid]\n\"predictor.rw_over_rv\" = { logspace = [-4, 2, " + std::to_string(points) + "] }\n"
         "[[plot]]\nname = \"var\"\nkind = \"metric_vs_param\"\nmetric = \"exact_var_e\"\n"
         "x = \"predictor.rw_over_rv\"\nlog_x = true\n";
}

// Runs the command with its output streams on /dev/null; its exit status.
int spawn_and_wait(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

void BM_run_exact_curve(benchmark::State& state) {
  const fs::path dir = fs::temp_directory_path() / ("delaylab-bench-command-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / "curve.toml";
  std::ofstream(file) << curve(state.range(0));
  const std::vector<std::string> args = {DELAYLAB_CLI, "run", file.string(), "--out", (dir / "out").string(), "-q"};
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const int code = spawn_and_wait(args);
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (code != 0) {
      state.SkipWithError(("delaylab run exited with " + std::to_string(code)).c_str());
      break;
    }
  }
  state.counters["cells"] = static_cast<double>(state.range(0));
  fs::remove_all(dir);
}
BENCHMARK(BM_run_exact_curve)->Arg(31)->Arg(10000)->ArgName("points")->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
