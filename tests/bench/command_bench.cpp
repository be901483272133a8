// The whole `delaylab run` command, timed as a user times it: the process
// from its start to its exit, with every output written (cells.csv,
// summary.json, the plot's PNG and CSV, index.html). The experiment is
// exact_bench's Fig. 4 loop, KFP (steady state) + PI, over a log-spaced
// Rw/Rv axis with method = "exact":
//
//   BM_run_exact_curve/points:31      the W1-size sweep
//   BM_run_exact_curve/points:10000   a 10 000-point Fig. 4 curve (target: well under a second)
//
// and W1 of issue 29, the Fig. 4 grid simulated: experiments/walgama1989/
// fig04-variance-pi.toml with replicates = 50 on one thread (33 cells × 50
// runs × 2000 samples, three figures). Its counters split the process's
// wall time into the grid's (summary.json "seconds") and the rest (start-up,
// the exact analysis, the store, cells.csv, summary.json, the PNGs and
// index.html), medians over the iterations:
//
//   BM_run_w1   process_ms, grid_ms, outside_grid_ms, cpu_ms (the process's user + system time)
//
// With DELAYLAB_BENCH_BASELINE=/path/to/another/delaylab (another build's,
// e.g. main's), each iteration runs that binary too, alternating which goes
// first, so that both see the same load: baseline_* counters and the ratios
// outside_grid_ratio, process_ratio and cpu_ratio (this build / the baseline),
// each the median of the iterations' ratios.
//
//   build/bin/bench_command --benchmark_min_time=2
//   DELAYLAB_BENCH_BASELINE=../main/build/bin/delaylab build/bin/bench_command --benchmark_filter=w1
#include "test_support.hpp"

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <spawn.h>
#include <string>
#include <sys/resource.h>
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

// Runs the command with its output streams on /dev/null; its exit status,
// and the CPU time (user + system) it took, if asked.
int spawn_and_wait(const std::vector<std::string>& args, double* cpu_seconds = nullptr) {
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
  rusage usage{};
  if (wait4(pid, &status, 0, &usage) != pid) return -1;
  if (cpu_seconds)
    *cpu_seconds = double(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                   1e-6 * double(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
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

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// One W1 process of `cli`: its wall time, the grid's (summary.json) and the process's CPU time, in
// seconds; false if it failed.
bool run_w1(const std::string& cli, const fs::path& out, double& process, double& grid, double& cpu) {
  fs::remove_all(out);
  const std::vector<std::string> args = {cli, "run", DELAYLAB_SOURCE_DIR "/experiments/walgama1989/fig04-variance-pi.toml",
                                         "--set", "experiment.replicates=50", "--jobs", "1", "--out", out.string()};
  const auto t0 = std::chrono::steady_clock::now();
  if (spawn_and_wait(args, &cpu) != 0) return false;
  process = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ifstream in(out / "timings.json");
  const auto timings = nlohmann::json::parse(in, nullptr, false);
  if (!timings.is_object() || !timings.contains("seconds")) return false;
  grid = timings["seconds"].get<double>();
  return true;
}

void BM_run_w1(benchmark::State& state) {
  const fs::path dir = fs::temp_directory_path() / ("delaylab-bench-w1-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const char* baseline = std::getenv("DELAYLAB_BENCH_BASELINE");
  const bool compare = baseline != nullptr && *baseline != '\0';
  std::vector<double> process, grid, outside, cpu, base_process, base_outside, base_cpu, process_ratio, outside_ratio,
      cpu_ratio;
  bool first_ours = true;
  for (auto _ : state) {
    double p = 0, g = 0, c = 0, bp = 0, bg = 0, bc = 0;
    bool ok = true;
    if (compare && !first_ours) ok = run_w1(baseline, dir / "baseline", bp, bg, bc);
    ok = ok && run_w1(DELAYLAB_CLI, dir / "out", p, g, c);
    if (compare && first_ours) ok = ok && run_w1(baseline, dir / "baseline", bp, bg, bc);
    first_ours = !first_ours;
    state.SetIterationTime(p);
    if (!ok) {
      state.SkipWithError("a W1 run failed or wrote no timings.json");
      break;
    }
    process.push_back(p * 1e3);
    grid.push_back(g * 1e3);
    outside.push_back((p - g) * 1e3);
    cpu.push_back(c * 1e3);
    if (compare) {
      base_process.push_back(bp * 1e3);
      base_outside.push_back((bp - bg) * 1e3);
      base_cpu.push_back(bc * 1e3);
      process_ratio.push_back(p / bp);
      outside_ratio.push_back((p - g) / (bp - bg));
      cpu_ratio.push_back(c / bc);
    }
  }
  state.counters["process_ms"] = median(process);
  state.counters["grid_ms"] = median(grid);
  state.counters["outside_grid_ms"] = median(outside);
  state.counters["cpu_ms"] = median(cpu);
  if (compare) {
    state.counters["baseline_process_ms"] = median(base_process);
    state.counters["baseline_outside_grid_ms"] = median(base_outside);
    state.counters["baseline_cpu_ms"] = median(base_cpu);
    state.counters["cpu_ratio"] = median(cpu_ratio);
    state.counters["process_ratio"] = median(process_ratio);
    state.counters["outside_grid_ratio"] = median(outside_ratio);
  }
  fs::remove_all(dir);
}
BENCHMARK(BM_run_w1)->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(15);

}  // namespace

BENCHMARK_MAIN();
