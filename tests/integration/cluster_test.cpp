// Grids beyond one process, through the CLI with real signals: a run killed
// (SIGKILL) or stopped (SIGTERM) half way and then --resume'd, shards run one
// after the other and merged, MPI ranks (with delaylab-mpi), all give the
// outputs of one uninterrupted run, byte for byte (timings.json aside); a store or
// shard of another experiment, a missing, duplicated or unfinished shard, and
// a failing MPI rank are refused and named.
#include "child_process.hpp"

#include "result_store.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <regex>
#include <thread>

namespace fs = std::filesystem;

using itest::Child;
using itest::entries;
using itest::generation_of;

namespace {

const std::string grid_file = itest::experiment("cluster_grid.toml").string();

// The outputs of the uninterrupted run every other way of running the grid is compared with.
struct Reference {
  std::map<std::string, std::string> outputs;
  fs::path dir;  // the run's folder
};

const Reference& reference() {
  static const Reference ref = [] {
    // one per test process: ctest -j runs the cases of this file at once
    const fs::path root = itest::fresh_dir("cluster_reference_" + std::to_string(::getpid()));
    const auto r = itest::delaylab({"run", grid_file, "--out", (root / "ref").string(), "--quiet", "--jobs", "1"});
    REQUIRE(r.exit_code == 0);
    return Reference{generation_of(root / "ref"), root / "ref"};
  }();
  return ref;
}

// Waits until the store a running child writes holds `at_least` chunks (at
// most a minute); returns how many it holds.
std::size_t committed_chunks(const fs::path& store, std::size_t at_least) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  std::size_t n = 0;
  while (n < at_least && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    try {
      n = delaylab::ResultStore::open(store, false).chunks().size();
    } catch (const std::exception&) {  // not there yet, or its first transaction not yet committed
    }
  }
  return n;
}

// "resuming from FILE: D chunk(s) done, T to run" -> {D, T}
std::pair<int, int> resumed(const std::string& err) {
  std::smatch m;
  if (!std::regex_search(err, m, std::regex(R"(: (\d+) chunk\(s\) done, (\d+) to run)"))) return {-1, -1};
  return {std::stoi(m[1]), std::stoi(m[2])};
}

}  // namespace

TEST_CASE("cluster: killed or stopped half way, --resume gives the outputs of an uninterrupted run",
          "[cluster][signals]") {
  const Reference& ref = reference();
  REQUIRE(ref.outputs.count("cells.csv") == 1);
  REQUIRE(ref.outputs.count("traces/cell3_rep0.csv") == 1);
  for (const int sig : {SIGKILL, SIGTERM}) {
    INFO((sig == SIGKILL ? "SIGKILL" : "SIGTERM"));
    const fs::path root = itest::fresh_dir(std::string("cluster_resume_") + (sig == SIGKILL ? "kill" : "term"));
    const fs::path out = root / "out" / "x";
    // half way: once the store, read as the run writes it, holds half of the 12 chunks
    Child c({"run", grid_file, "--out", out.string(), "--quiet", "--jobs", "1"}, root);
    const fs::path store = root / "out" / ".x.partial" / "results.sqlite";
    REQUIRE(committed_chunks(store, 6) >= 6);
    c.signal(sig);
    c.wait();
    if (sig == SIGKILL) {
      REQUIRE(WIFSIGNALED(c.status));
    } else {
      REQUIRE(c.exit_code() == 143);
      CHECK_THAT(c.err(), Catch::Contains("chunk(s) are kept in " + (root / "out" / ".x.partial" / "results.sqlite").string()));
    }
    CHECK(!fs::exists(out));  // no outputs yet: the staging folder holds what was done
    REQUIRE(fs::exists(root / "out" / ".x.partial" / "results.sqlite"));

    // another experiment does not continue it, and leaves it as it was
    const auto foreign = itest::delaylab(
        {"run", grid_file, "--out", out.string(), "--resume", "--set", "experiment.seed=12", "--jobs", "2"});
    CHECK(foreign.exit_code == 2);
    CHECK_THAT(foreign.err, Catch::Contains(out.string() + ": cannot resume from " +
                                            (root / "out" / ".x.partial" / "results.sqlite").string() +
                                            ": it holds another experiment"));
    REQUIRE(fs::exists(root / "out" / ".x.partial" / "results.sqlite"));

    // on two threads: the chunks, not the threads, decide the results
    const auto resume = itest::delaylab({"run", grid_file, "--out", out.string(), "--resume", "--jobs", "2"});
    INFO(resume.err);
    REQUIRE(resume.exit_code == 0);
    const auto [done, todo] = resumed(resume.err);
    CHECK(done >= 6);  // it continued where the first run stopped
    CHECK(todo > 0);
    CHECK(generation_of(out) == ref.outputs);
    CHECK(entries(root / "out") == std::set<std::string>{"x"});
  }
}

TEST_CASE("cluster: --resume without a killed run runs the whole grid", "[cluster]") {
  const fs::path root = itest::fresh_dir("cluster_resume_fresh");
  const auto r = itest::delaylab({"run", grid_file, "--out", (root / "x").string(), "--resume", "--jobs", "2"});
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.err, Catch::Contains("--resume: no unfinished run to continue"));
  CHECK(generation_of(root / "x") == reference().outputs);
}

TEST_CASE("cluster: shards run one after the other and merged give the outputs of one process", "[cluster]") {
  const fs::path root = itest::fresh_dir("cluster_shards");
  std::vector<std::string> stores;
  for (int k = 0; k < 3; ++k) {
    const fs::path dir = root / ("s" + std::to_string(k));
    const auto r = itest::delaylab(
        {"run", grid_file, "--shard", std::to_string(k) + "/3", "--out", dir.string(), "--quiet", "--jobs", "1"});
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(entries(dir) == std::set<std::string>{".delaylab-output", "results.sqlite"});
    stores.push_back((dir / "results.sqlite").string());
  }
  const auto other = itest::delaylab({"run", grid_file, "--shard", "2/3", "--out", (root / "other").string(), "--quiet",
                                      "--set", "experiment.seed=12"});
  REQUIRE(other.exit_code == 0);
  const std::string foreign = (root / "other" / "results.sqlite").string();

  const fs::path merged = root / "merged";
  const auto m = itest::delaylab({"merge", merged.string(), stores[2], stores[0], stores[1], "--quiet"});
  INFO(m.err);
  REQUIRE(m.exit_code == 0);
  CHECK(generation_of(merged) == reference().outputs);

  // refused, named, and nothing written
  const fs::path bad = root / "bad";
  const auto missing = itest::delaylab({"merge", bad.string(), stores[0], stores[2]});
  CHECK(missing.exit_code == 2);
  CHECK_THAT(missing.err, Catch::Contains("1 of the grid's 3 shards are missing: 1/3"));
  const auto twice = itest::delaylab({"merge", bad.string(), stores[0], stores[1], stores[1], stores[2]});
  CHECK(twice.exit_code == 2);
  CHECK_THAT(twice.err, Catch::Contains(stores[1] + ": shard 1/3 is given twice"));
  const auto alien = itest::delaylab({"merge", bad.string(), stores[0], stores[1], foreign});
  CHECK(alien.exit_code == 2);
  CHECK_THAT(alien.err, Catch::Contains(foreign + ": not a shard of this grid: it holds another experiment"));
  const auto whole = itest::delaylab({"merge", bad.string(), stores[0], (merged / "results.sqlite").string()});
  CHECK(whole.exit_code == 2);
  CHECK_THAT(whole.err, Catch::Contains("shard 0/1, and " + stores[0] + " is shard 0/3"));
  CHECK(!fs::exists(bad));
}

TEST_CASE("cluster: --lanes off gives the outputs of lanes on, byte for byte, on one thread and two and in shards",
          "[cluster][lanes]") {
  const fs::path root = itest::fresh_dir("cluster_lanes");
  for (const std::string jobs : {"1", "2"}) {
    INFO("--jobs " << jobs);
    const fs::path out = root / ("off-j" + jobs);
    const auto r = itest::delaylab({"run", grid_file, "--out", out.string(), "--quiet", "--jobs", jobs, "--lanes", "off"});
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(generation_of(out) == reference().outputs);
  }
  // shards, one with lanes and one without, merged
  std::vector<std::string> stores;
  for (int k = 0; k < 2; ++k) {
    const fs::path dir = root / ("s" + std::to_string(k));
    const auto r = itest::delaylab({"run", grid_file, "--shard", std::to_string(k) + "/2", "--out", dir.string(), "--quiet",
                                    "--lanes", k == 0 ? "off" : "on"});
    REQUIRE(r.exit_code == 0);
    stores.push_back((dir / "results.sqlite").string());
  }
  const auto m = itest::delaylab({"merge", (root / "merged").string(), stores[0], stores[1], "--quiet"});
  INFO(m.err);
  REQUIRE(m.exit_code == 0);
  CHECK(generation_of(root / "merged") == reference().outputs);
  // a value --lanes does not take
  const auto bad = itest::delaylab({"run", grid_file, "--out", (root / "bad").string(), "--lanes", "4"});
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.err, Catch::Contains("--lanes"));
  CHECK(!fs::exists(root / "bad"));
}

TEST_CASE("cluster: summary.json is the same file from run to run, and the run's times are in timings.json", "[cluster][lanes]") {
  const fs::path root = itest::fresh_dir("cluster_timings");
  const auto r = itest::delaylab({"run", grid_file, "--out", (root / "a").string(), "--quiet", "--jobs", "2", "--lanes", "off"});
  REQUIRE(r.exit_code == 0);
  CHECK(itest::read_text(root / "a" / "summary.json") == itest::read_text(reference().dir / "summary.json"));
  CHECK(itest::read_text(root / "a" / "cells.csv") == itest::read_text(reference().dir / "cells.csv"));
  const auto summary = nlohmann::json::parse(itest::read_text(root / "a" / "summary.json"));
  CHECK(!summary.contains("timings"));
  const auto timings = nlohmann::json::parse(itest::read_text(root / "a" / "timings.json"));
  for (const char* key : {"seconds", "exact_seconds", "runs_per_second", "samples_per_second"}) {
    INFO(key);
    REQUIRE(timings.contains(key));
    CHECK(timings[key].get<double>() >= 0.0);
  }
  CHECK(timings["seconds"].get<double>() > 0.0);
}

TEST_CASE("cluster: without keep_runs, cells.csv has a row per cell, the same from shards as from one process",
          "[cluster]") {
  const fs::path root = itest::fresh_dir("cluster_aggregates");
  const std::vector<std::string> set{"--set", "experiment.keep_runs=false", "--set", "experiment.replicates=200"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), set.begin(), set.end());
    args.insert(args.end(), {"--quiet", "--jobs", "1"});
    return itest::delaylab(args);
  };
  REQUIRE(with({"run", grid_file, "--out", (root / "one").string()}).exit_code == 0);
  const std::string cells = itest::read_text(root / "one" / "cells.csv");
  CHECK(cells.starts_with("cell,plant.delay,predictor.rw_over_rv,runs,failed,var_e,var_e_std,var_e_ci95,var_e_n,"));
  CHECK(std::count(cells.begin(), cells.end(), '\n') == 5);  // a header and 4 cells
  REQUIRE(with({"run", grid_file, "--shard", "0/2", "--out", (root / "s0").string()}).exit_code == 0);
  REQUIRE(with({"run", grid_file, "--shard", "1/2", "--out", (root / "s1").string()}).exit_code == 0);
  const auto m = itest::delaylab({"merge", (root / "merged").string(), (root / "s0" / "results.sqlite").string(),
                                  (root / "s1" / "results.sqlite").string(), "--quiet"});
  INFO(m.err);
  REQUIRE(m.exit_code == 0);
  CHECK(generation_of(root / "merged") == generation_of(root / "one"));
}

TEST_CASE("cluster: merge refuses a shard killed half way, naming its store and the chunks it lacks", "[cluster][signals]") {
  const fs::path root = itest::fresh_dir("cluster_unfinished_shard");
  // 40 chunks: shard 1/3 has 13, a few seconds on one thread, killed after 2
  const std::vector<std::string> args{"run", grid_file, "--shard", "1/3", "--out", (root / "s1").string(), "--quiet",
                                      "--jobs", "1", "--set", "experiment.replicates=5000"};
  Child c(args, root);
  const fs::path store = root / ".s1.partial" / "results.sqlite";
  REQUIRE(committed_chunks(store, 2) >= 2);
  c.signal(SIGKILL);
  c.wait();
  REQUIRE(WIFSIGNALED(c.status));
  const std::size_t held = delaylab::ResultStore::open(store, false).chunks().size();
  REQUIRE(held < 13);

  const fs::path bad = root / "bad";
  const auto m = itest::delaylab({"merge", bad.string(), store.string()});
  CHECK(m.exit_code == 2);
  CHECK_THAT(m.err, Catch::Contains(store.string() + ": shard 1/3 is not finished: " + std::to_string(13 - held) +
                                    " of its 13 chunks are missing; finish it with `delaylab run " + grid_file +
                                    " --shard 1/3 --resume`"));
  CHECK(!fs::exists(bad));
}

#ifdef DELAYLAB_MPI_CLI
namespace {

// mpirun's arguments: what a container's root without a network needs
// (shared memory between the ranks), then the app contexts: {"-n", "2",
// program, args...}, ":" between them.
std::vector<std::string> mpirun_args(const std::vector<std::string>& contexts) {
  std::vector<std::string> args{"--allow-run-as-root", "--oversubscribe", "--bind-to", "none", "--mca", "btl", "self,vader"};
  args.insert(args.end(), contexts.begin(), contexts.end());
  return args;
}

itest::CliResult mpirun(const std::vector<std::string>& contexts) { return itest::run(DELAYLAB_MPIRUN, mpirun_args(contexts)); }

// Rank 0 with `args`, and rank 1 with `args` and `rank1_extra` (app contexts for mpirun_args()).
std::vector<std::string> two_contexts(const std::vector<std::string>& args, const std::vector<std::string>& rank1_prefix,
                                      const std::vector<std::string>& rank1_extra) {
  std::vector<std::string> c{"-n", "1", DELAYLAB_MPI_CLI};
  c.insert(c.end(), args.begin(), args.end());
  c.insert(c.end(), {":", "-n", "1"});
  c.insert(c.end(), rank1_prefix.begin(), rank1_prefix.end());
  c.push_back(DELAYLAB_MPI_CLI);
  c.insert(c.end(), args.begin(), args.end());
  c.insert(c.end(), rank1_extra.begin(), rank1_extra.end());
  return c;
}

// `mpirun -n N delaylab-mpi ARGS...`
itest::CliResult mpi(int ranks, const std::vector<std::string>& args) {
  std::vector<std::string> contexts{"-n", std::to_string(ranks), DELAYLAB_MPI_CLI};
  contexts.insert(contexts.end(), args.begin(), args.end());
  return mpirun(contexts);
}

}  // namespace

TEST_CASE("cluster: mpirun -n 1, 2 and 3 give the outputs of --jobs 1, with one or two threads a rank", "[cluster][mpi]") {
  const fs::path root = itest::fresh_dir("cluster_mpi");
  // rank 0 alone; rank 0 and one rank; and two ranks taking chunks as they finish
  for (const auto& [ranks, jobs] : std::vector<std::pair<int, std::string>>{{1, "1"}, {2, "1"}, {3, "1"}, {2, "2"}}) {
    INFO(ranks << " ranks, --jobs " << jobs);
    const fs::path out = root / ("n" + std::to_string(ranks) + "-j" + jobs);
    const auto r = mpi(ranks, {"run", grid_file, "--out", out.string(), "--quiet", "--jobs", jobs});
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(generation_of(out) == reference().outputs);
  }
}

TEST_CASE("cluster: mpirun -n 2 delaylab run, as a user types it, is delaylab-mpi's run: the outputs of --jobs 1", "[cluster][mpi]") {
  const fs::path out = itest::fresh_dir("cluster_mpi_plain") / "out";
  const auto r = mpirun({"-n", "2", itest::cli_path().string(), "run", grid_file, "--out", out.string(), "--quiet", "--jobs", "1"});
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(generation_of(out) == reference().outputs);
}

TEST_CASE("cluster: delaylab-mpi run refuses bad options with delaylab run's message and exit 2", "[cluster][mpi]") {
  const fs::path root = itest::fresh_dir("cluster_mpi_options");
  const std::string out = (root / "x").string();
  for (const auto& bad : std::vector<std::vector<std::string>>{
           {"--jobs", "-3"}, {"--jobs", "2147483648"}, {"--max-runs", "0"}, {"--shard", "3/2"}, {"--shard", "1"}}) {
    std::vector<std::string> args{"run", grid_file, "--out", out};
    args.insert(args.end(), bad.begin(), bad.end());
    INFO(args[4] << " " << args[5]);
    const auto one = itest::delaylab(args);
    REQUIRE(one.exit_code == 2);
    const auto ranks = mpi(2, args);
    CHECK(ranks.exit_code == 2);
    // the same words, after the program's name
    const std::string first_line = one.err.substr(0, one.err.find('\n'));
    const std::string said = first_line.starts_with("delaylab: ") ? first_line.substr(10) : first_line;
    CHECK_THAT(ranks.err, Catch::Contains(said));
  }
  CHECK(!fs::exists(out));
}

TEST_CASE("cluster: a shard run over MPI ranks merges with the others into the outputs of one process", "[cluster][mpi]") {
  const fs::path root = itest::fresh_dir("cluster_mpi_shards");
  const std::string s0 = (root / "s0").string(), s1 = (root / "s1").string();
  const auto ranks = mpi(2, {"run", grid_file, "--shard", "0/2", "--out", s0, "--quiet", "--jobs", "1"});
  INFO(ranks.err);
  REQUIRE(ranks.exit_code == 0);
  CHECK(entries(s0) == std::set<std::string>{".delaylab-output", "results.sqlite"});
  CHECK(delaylab::ResultStore::open(root / "s0" / "results.sqlite", false).chunks() ==
        std::vector<std::size_t>{0, 2, 4, 6, 8, 10});
  const auto one = itest::delaylab({"run", grid_file, "--shard", "1/2", "--out", s1, "--quiet", "--jobs", "1"});
  REQUIRE(one.exit_code == 0);
  const auto m = itest::delaylab(
      {"merge", (root / "merged").string(), s0 + "/results.sqlite", s1 + "/results.sqlite", "--quiet"});
  INFO(m.err);
  REQUIRE(m.exit_code == 0);
  CHECK(generation_of(root / "merged") == reference().outputs);
}

TEST_CASE("cluster: a failing MPI rank is named, the previous outputs stay, and --resume finishes the grid",
          "[cluster][mpi]") {
  const Reference& ref = reference();
  const fs::path root = itest::fresh_dir("cluster_mpi_failure");
  const fs::path out = root / "out" / "x";
  fs::create_directories(out.parent_path());
  fs::copy(ref.dir, out, fs::copy_options::recursive);  // the previous generation
  // rank 1 is given another seed: its grid is not rank 0's, as with other
  // plugins or another copy of the file on its machine, and it fails every chunk it is given
  const std::vector<std::string> args{"run", grid_file, "--out", out.string(), "--quiet", "--jobs", "1"};
  const auto failed = mpirun(two_contexts(args, {}, {"--set", "experiment.seed=12"}));
  INFO(failed.err);
  CHECK(failed.exit_code == 1);
  CHECK_THAT(failed.err, Catch::Contains("delaylab-mpi: rank 1 failed: it prepared another grid than rank 0 (its identity is "));
  const fs::path store = root / "out" / ".x.partial" / "results.sqlite";
  CHECK_THAT(failed.err, Catch::Contains(" chunk(s) are kept in " + store.string() + "; delaylab run " + grid_file +
                                         " --resume --out " + out.string() + " finishes the grid"));
  CHECK(generation_of(out) == ref.outputs);  // untouched
  // rank 1 held chunks 0 and 1 and ran neither: the store lacks them, and keeps what rank 0 finished
  const std::vector<std::size_t> kept = delaylab::ResultStore::open(store, false).chunks();
  CHECK(kept.size() <= 10);
  CHECK(std::find(kept.begin(), kept.end(), std::size_t{0}) == kept.end());

  const auto resume = itest::delaylab({"run", grid_file, "--out", out.string(), "--resume", "--jobs", "2"});
  INFO(resume.err);
  REQUIRE(resume.exit_code == 0);
  const auto [done, todo] = resumed(resume.err);
  CHECK(done == static_cast<int>(kept.size()));
  CHECK(done + todo == 12);
  CHECK(generation_of(out) == ref.outputs);
  CHECK(entries(root / "out") == std::set<std::string>{"x"});
}
TEST_CASE("cluster: an MPI rank killed half way is named by mpirun, the store keeps what was committed, --resume finishes",
          "[cluster][mpi][signals]") {
  const Reference& ref = reference();
  const fs::path root = itest::fresh_dir("cluster_mpi_killed_rank");
  const fs::path out = root / "out" / "x", pid_file = root / "rank1.pid";
  const std::vector<std::string> args{"run", grid_file, "--out", out.string(), "--quiet", "--jobs", "1"};
  // rank 1 leaves its process id (sh execs delaylab-mpi in the same process)
  Child c(mpirun_args(two_contexts(args, {"sh", "-c", "echo $$ > '" + pid_file.string() + "'; exec \"$0\" \"$@\""}, {})),
          root, -1, DELAYLAB_MPIRUN);
  const fs::path store = root / "out" / ".x.partial" / "results.sqlite";
  REQUIRE(committed_chunks(store, 4) >= 4);
  const pid_t rank1 = static_cast<pid_t>(std::stol(itest::read_text(pid_file)));
  REQUIRE(rank1 > 0);
  ::kill(rank1, SIGKILL);  // as a node that fails, or the kernel's OOM killer
  c.wait();
  CHECK(c.exit_code() != 0);
  CHECK_THAT(c.err(), Catch::Contains("process rank 1") && Catch::Contains("signal 9"));
  CHECK(!fs::exists(out));  // the chunks rank 1 held never came
  const std::size_t kept = delaylab::ResultStore::open(store, false).chunks().size();
  CHECK(kept >= 4);

  const auto resume = itest::delaylab({"run", grid_file, "--out", out.string(), "--resume", "--jobs", "2"});
  INFO(resume.err);
  REQUIRE(resume.exit_code == 0);
  const auto [done, todo] = resumed(resume.err);
  CHECK(done == static_cast<int>(kept));
  CHECK(done + todo == 12);
  CHECK(generation_of(out) == ref.outputs);
}
#endif
