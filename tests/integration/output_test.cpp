// The output folder through the CLI, with real signals: a run's outputs
// appear as one generation or not at all (core/src/host/output/output_generation.hpp),
// SIGINT and SIGTERM stop a grid and leave the previous outputs as they were
// (exit 130, 143), a second run on one folder is refused, an experiment's
// name is never a path, and an --out that cannot hold the outputs is refused
// before anything runs.
#include "child_process.hpp"

#include <nlohmann/json.hpp>

#include <catch2/catch.hpp>

#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <fstream>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace fs = std::filesystem;

using itest::appears;
using itest::Child;
using itest::entries;
using itest::others_can_reach;
using itest::generation_of;

namespace {

std::string exp_file(const std::string& name) { return itest::experiment(name).string(); }

void write_text(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary) << text;
}

const char* const minimal_experiment =
    "[plant]\nplugin = \"arx\"\na = [-0.9321]\nb = [-0.1717]\ndelay = 3\n"
    "[predictor]\nplugin = \"smith\"\n[controller]\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\n";

}  // namespace

TEST_CASE("output: an experiment's name is a name, never a path", "[output]") {
  const fs::path root = itest::fresh_dir("output_names");
  const fs::path work = root / "work";
  const std::string abs = (root / "absolute").string();
  for (const std::string& name : {std::string("../../x"), abs, std::string("a/b"), std::string(".."),
                                  std::string("."), std::string(""), std::string("a\\\\b"), std::string("tab\\there"),
                                  std::string(".hidden"), std::string(101, 'n')}) {
    fs::remove_all(work);
    const fs::path file = work / "x.toml";
    write_text(file, "[experiment]\nsamples = 20\nname = \"" + name + "\"\n" + minimal_experiment);
    const auto r = itest::delaylab({"run", file.string(), "--quiet"}, {}, work);  // default: out/<name>
    INFO("name = \"" << name << "\"\n" << r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Catch::Contains(file.string() + ":3:") && Catch::Contains("experiment.name") &&
                          Catch::Contains("is not a name") && Catch::Contains("not starting with '.'"));
    // nothing written anywhere: the scratch holds only the experiment file
    std::set<std::string> all;
    for (const auto& e : fs::recursive_directory_iterator(root)) all.insert(fs::relative(e.path(), root).string());
    CHECK(all == std::set<std::string>{"work", "work/x.toml"});
  }
  // from --set too, named as the origin
  const fs::path file = work / "x.toml";
  write_text(file, std::string("[experiment]\nsamples = 20\n") + minimal_experiment);
  const auto set = itest::delaylab({"run", file.string(), "--quiet", "--set", "experiment.name=../y"}, {}, work);
  CHECK(set.exit_code == 2);
  CHECK_THAT(set.err, Catch::Contains("--set experiment.name=../y: experiment.name: \"../y\" is not a name: it "
                                      "contains a path separator"));
  // a name with spaces and non-ASCII letters is a name
  const auto ok = itest::delaylab({"run", file.string(), "--quiet", "--set", "experiment.name=\"smith pi (α = 0.5)\""},
                                  {}, work);
  INFO(ok.err);
  CHECK(ok.exit_code == 0);
  CHECK(fs::is_regular_file(work / "out" / "smith pi (α = 0.5)" / "summary.json"));
}

TEST_CASE("output: a plot may not be named like one of the run's own files", "[output]") {
  const fs::path root = itest::fresh_dir("output_plot_names");
  for (const std::string name : {"cells", "trace"}) {
    const fs::path file = root / "p.toml";
    write_text(file, std::string("[experiment]\nsamples = 20\n") + minimal_experiment +
                         "[[plot]]\nname = \"" + name + "\"\nkind = \"timeseries\"\n");
    const auto r = itest::delaylab({"run", file.string(), "--out", (root / "out").string(), "--quiet"});
    INFO(r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Catch::Contains("plot[0].name: '" + name + "' is taken: " + name + ".csv is the run's own file"));
    CHECK_FALSE(fs::exists(root / "out"));
  }
}

TEST_CASE("output: an --out that cannot hold the outputs is refused before anything runs", "[output]") {
  const fs::path root = itest::fresh_dir("output_bad_out");
  const std::string good = exp_file("good.toml");
  write_text(root / "file", "a file");
  write_text(root / "papers" / "draft.tex", "precious");
  auto refused = [&](const std::string& out, const std::string& message) {
    const auto r = itest::delaylab({"run", good, "--out", out, "--quiet"});
    INFO("--out " << out << "\n" << r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Catch::StartsWith("delaylab: error: " + out + ": ") && Catch::Contains(message));
  };
  refused((root / "file").string(), "exists and is not a folder");
  refused((root / "file" / "x").string(), "lies under " + (root / "file").string() + ", which is not a folder");
  refused("/proc/delaylab-out", "lies on a kernel interface file system (/proc)");
  refused("/proc/self", "lies on a kernel interface file system");
  refused("/sys/kernel/delaylab-out", "lies on a kernel interface file system");
  refused((root / "papers").string(), "is not delaylab's output folder");
  CHECK(entries(root) == std::set<std::string>{"file", "papers"});
  CHECK(entries(root / "papers") == std::set<std::string>{"draft.tex"});

  // a folder it may not write in (root may write anywhere: then the run is nobody's)
  fs::create_directories(root / "ro");
  fs::permissions(root / "ro", fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                                   fs::perms::others_read | fs::perms::others_exec);
  const int uid = ::geteuid() == 0 ? 65534 : -1;
  if (uid < 0) fs::permissions(root / "ro", fs::perms::owner_write, fs::perm_options::remove);
  if (uid >= 0 && !(others_can_reach(root) && others_can_reach(itest::cli_path()))) {
    WARN("the unwritable folder skipped: nobody cannot reach " << root << " or the CLI (a private folder above)");
    return;
  }
  Child c({"run", good, "--out", (root / "ro" / "x").string(), "--quiet"}, root, uid);
  c.wait();
  INFO(c.err());
  CHECK(c.exit_code() == 2);
  CHECK_THAT(c.err(), Catch::Contains("cannot write in " + (root / "ro").string()) &&
                          Catch::Contains("Permission denied"));
  CHECK(fs::is_empty(root / "ro"));
}

TEST_CASE("output: a second run on one folder is refused, and a killed run's lock does not stick", "[output][signals]") {
  const fs::path root = itest::fresh_dir("output_lock");
  const fs::path out = root / "out" / "x";
  Child first({"run", exp_file("long_grid.toml"), "--out", out.string(), "--quiet", "--jobs", "1"}, root);
  REQUIRE(appears(root / "out" / ".x.partial"));
  const auto second = itest::delaylab({"run", exp_file("good.toml"), "--out", out.string(), "--quiet"});
  CHECK(second.exit_code == 2);
  CHECK_THAT(second.err, Catch::Contains(out.string() + ": another delaylab process (pid " + std::to_string(first.pid) +
                                         ") is writing this output folder"));
  first.signal(SIGKILL);
  first.wait();
  REQUIRE(WIFSIGNALED(first.status));
  CHECK(fs::exists(root / "out" / ".x.partial"));  // what the killed run left
  const auto third = itest::delaylab({"run", exp_file("good.toml"), "--out", out.string(), "--quiet"});
  INFO(third.err);
  CHECK(third.exit_code == 0);
  CHECK(entries(root / "out") == std::set<std::string>{"x"});  // the leftovers are gone, its lock file too
  CHECK(fs::is_regular_file(out / "trace.csv"));
}

TEST_CASE("output: SIGINT and SIGTERM stop the grid and leave the previous outputs as they were", "[output][signals]") {
  const fs::path root = itest::fresh_dir("output_stop");
  const fs::path out = root / "out" / "x";
  const auto earlier = itest::delaylab({"run", exp_file("good.toml"), "--out", out.string(), "--quiet"});
  REQUIRE(earlier.exit_code == 0);
  const auto before = generation_of(out);
  for (const int sig : {SIGINT, SIGTERM}) {
    const std::string name = sig == SIGINT ? "SIGINT" : "SIGTERM";
    INFO(name);
    Child c({"run", exp_file("long_grid.toml"), "--out", out.string(), "--quiet", "--jobs", "1"}, root);
    REQUIRE(appears(root / "out" / ".x.partial"));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // into the grid's runs
    c.signal(sig);
    const auto t0 = std::chrono::steady_clock::now();
    c.wait();
    const double stopping = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    INFO(c.err());
    // no new run started: the grid stops within a run (a millisecond here), not after its seconds of runs
    CHECK(stopping < 3.0);
    REQUIRE(WIFEXITED(c.status));
    CHECK(c.exit_code() == 128 + sig);
    CHECK_THAT(c.err(), Catch::Contains("delaylab: stopped by " + name + ": no new runs were started") &&
                            Catch::Contains("the output folder is as it was"));
    CHECK(generation_of(out) == before);
    // its staging folder keeps the result store, and only it, for --resume
    CHECK(entries(root / "out") == std::set<std::string>{".x.partial", "x"});  // the lock file removed
    CHECK(entries(root / "out" / ".x.partial") == std::set<std::string>{"results.sqlite"});
    CHECK_THAT(c.err(), Catch::Contains("chunk(s) are kept in " + (root / "out" / ".x.partial" / "results.sqlite").string()) &&
                            Catch::Contains("--resume --out " + out.string() + " finishes the grid"));
  }
}

// Two experiments of one name in turn into one folder, each run stopped at a
// random moment by SIGKILL, SIGTERM or SIGINT (from before its start-up to
// after its end): the folder always holds exactly the previous generation or
// the new one, complete, and a run that reports the signal left the previous.
TEST_CASE("output: killed at random moments, the folder holds one complete generation", "[output][signals]") {
  const fs::path root = itest::fresh_dir("output_random_kills");
  const fs::path out = root / "out" / "generation";
  const std::string files[2] = {exp_file("generation_a.toml"), exp_file("generation_b.toml")};
  auto args = [&](int which) { return std::vector<std::string>{"run", files[which], "--out", out.string(), "--quiet", "--jobs", "1"}; };

  // each generation as a complete run writes it, and how long that takes
  std::map<std::string, std::string> generation[2];
  double longest = 0;
  for (const int which : {1, 0}) {  // B first: A's run must remove B's files
    const auto t0 = std::chrono::steady_clock::now();
    Child c(args(which), root);
    c.wait();
    longest = std::max(longest, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    INFO(c.err());
    REQUIRE(c.exit_code() == 0);
    generation[which] = generation_of(out);
  }
  REQUIRE(generation[0] != generation[1]);
  REQUIRE(generation[0].count("a-variance.png") == 1);
  REQUIRE(generation[0].count("b-variance.png") == 0);  // no file of the other experiment mixed in
  REQUIRE(generation[0].count("traces/cell4_rep0.csv") == 1);

  std::mt19937 rng(16);
  std::uniform_real_distribution<double> when(0.0, 1.5 * longest);
  int current = 0, kept = 0, replaced = 0, reported = 0;
  // One run of the other generation, sent `sig` after `delay` seconds: whatever the moment, the folder
  // holds one complete generation, and a stop it reports leaves the folder as it was.
  auto round = [&](int sig, double delay) {
    const int next = 1 - current;
    const auto beside = entries(root / "out");  // with what an earlier killed run left
    Child c(args(next), root);
    std::this_thread::sleep_for(std::chrono::duration<double>(delay));
    c.signal(sig);
    c.wait();
    INFO("signal " << sig << " after " << delay << " s; stderr: " << c.err());
    // finished before the signal, stopped by it cleanly, or killed by it
    const bool finished = c.exit_code() == 0, stopped = c.exit_code() == 128 + sig;
    REQUIRE((finished || (stopped && sig != SIGKILL) || (WIFSIGNALED(c.status) && WTERMSIG(c.status) == sig)));
    const auto now = generation_of(out);
    const bool is_previous = now == generation[current], is_next = now == generation[next];
    REQUIRE((is_previous || is_next));
    if (stopped) {
      ++reported;
      CHECK(is_previous);
      CHECK_THAT(c.err(), Catch::Contains("stopped by SIG"));
      // it left nothing new but its staging folder with the result store, for --resume (a stop
      // before the run took its lock leaves an earlier run's leftovers to the next)
      for (const auto& e : entries(root / "out"))
        CHECK((beside.count(e) == 1 || e == ".generation.lock" || e == ".generation.partial"));
    }
    if (finished) CHECK(is_next);
    if (is_next) {
      ++replaced;
      current = next;
    } else {
      ++kept;
    }
  };
  const int signals[3] = {SIGKILL, SIGTERM, SIGINT};
  for (int r = 0; r < 24; ++r) {
    INFO("round " << r);
    round(signals[r % 3], when(rng));
  }
  // The kills must fall on both sides of the swap, and some stops must be reported. The moments
  // above were drawn from the time a run took before them; on a machine whose load grew since,
  // runs take longer: then more rounds, with later signals for a replaced generation and a
  // reported stop, and an immediate kill for a kept one (a few each).
  for (int extra = 0; replaced == 0 && extra < 6; ++extra) round(SIGTERM, longest * double(2 << extra));
  for (int extra = 0; reported == 0 && extra < 8; ++extra) round(SIGTERM, 0.1 * longest * double(1 + extra));
  for (int extra = 0; kept == 0 && extra < 8; ++extra) round(SIGKILL, 0.0);
  // what killed runs left, the next complete run removes
  Child last(args(1 - current), root);
  last.wait();
  REQUIRE(last.exit_code() == 0);
  CHECK(generation_of(out) == generation[1 - current]);
  CHECK(entries(root / "out") == std::set<std::string>{"generation"});
  CHECK(kept > 0);
  CHECK(replaced > 0);
  CHECK(reported > 0);
}

TEST_CASE("output: a suite's folder is one generation, and a refused experiment leaves no folder in it", "[output]") {
  const fs::path root = itest::fresh_dir("output_suite");
  const fs::path suite = root / "suite", out = root / "out" / "s";
  fs::create_directories(suite);
  fs::copy_file(itest::experiment("good.toml"), suite / "a-good.toml");
  fs::copy_file(itest::experiment("good.toml"), suite / "b-old.toml");
  write_text(suite / ".hidden.toml", "not an experiment");  // skipped
  const auto first = itest::delaylab({"suite", suite.string(), "--out", out.string(), "--quiet"});
  INFO(first.err);
  REQUIRE(first.exit_code == 0);
  CHECK(entries(out) == std::set<std::string>{".delaylab-output", "a-good", "b-old", "index.html", "summary.md"});

  // the next generation: b-old is gone; c-bad fails when it draws its plot, after its runs
  fs::remove(suite / "b-old.toml");
  write_text(suite / "c-bad.toml", itest::read_text(itest::experiment("good.toml")) +
                                       "\n[[plot]]\nname = \"late\"\nkind = \"timeseries\"\nreplicate = 99\n");
  const auto second = itest::delaylab({"suite", suite.string(), "--out", out.string(), "--quiet"});
  INFO(second.err);
  CHECK(second.exit_code == 2);
  CHECK(entries(out) == std::set<std::string>{".delaylab-output", "a-good", "index.html", "summary.md"});
  CHECK(entries(root / "out") == std::set<std::string>{"s"});
}

// issue 24 §1: a user's files are the user's. A folder is delaylab's only with
// its marker and nothing in it that the marker does not list.
TEST_CASE("output: a folder that is not delaylab's output is refused and left as it was", "[output][ownership]") {
  const fs::path root = itest::fresh_dir("output_foreign");
  const fs::path mine = root / "mine";
  fs::create_directories(mine / "data");
  fs::copy_file(itest::source_dir().parent_path().parent_path() / "experiments" / "examples" / "smith-pi.toml", mine / "my_experiment.toml");
  write_text(mine / "summary.json", "{}\n");
  write_text(mine / "measurements.csv", "t,level\n");
  const auto before = generation_of(mine);
  const auto r = itest::delaylab({"run", (mine / "my_experiment.toml").string(), "--out", mine.string(), "-q"}, {}, root);
  INFO(r.err);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Contains(mine.string() + ": the folder is not delaylab's output folder") &&
                        Catch::Contains("would be lost: data/, measurements.csv, my_experiment.toml, summary.json"));
  CHECK(generation_of(mine) == before);
  CHECK(fs::is_directory(mine / "data"));
  CHECK(entries(root) == std::set<std::string>{"mine"});  // no lock, no staging folder beside it

  // delaylab's own folder is replaced; once the user adds a file to it, it is not
  const fs::path out = root / "out";
  const std::string good = exp_file("good.toml");
  REQUIRE(itest::delaylab({"run", good, "--out", out.string(), "-q"}).exit_code == 0);
  const auto marker = nlohmann::json::parse(itest::read_text(out / ".delaylab-output"));
  CHECK(marker["format"] == "delaylab-output 2");
  std::size_t listed = 0;  // every entry but the marker, traces/ included
  for (const auto& e : fs::recursive_directory_iterator(out)) listed += e.path().filename() != ".delaylab-output";
  CHECK(marker["files"].size() == listed);
  REQUIRE(itest::delaylab({"run", good, "--out", out.string(), "-q"}).exit_code == 0);
  write_text(out / "traces" / "my-notes.txt", "mine");
  const auto added = itest::delaylab({"run", good, "--out", out.string(), "-q"});
  CHECK(added.exit_code == 2);
  CHECK_THAT(added.err, Catch::Contains("holds files that delaylab did not write") &&
                            Catch::Contains("would be lost: traces/my-notes.txt;"));
  CHECK(itest::read_text(out / "traces" / "my-notes.txt") == "mine");

  // a suite and a merge follow the same rule
  const fs::path suite = root / "suite";
  fs::create_directories(suite);
  fs::copy_file(itest::experiment("good.toml"), suite / "a.toml");
  const auto s = itest::delaylab({"suite", suite.string(), "--out", mine.string(), "-q"});
  CHECK(s.exit_code == 2);
  CHECK_THAT(s.err, Catch::Contains("would be lost: data/, measurements.csv"));
  const fs::path shard = root / "shard";
  REQUIRE(itest::delaylab({"run", good, "--shard", "0/1", "--out", shard.string(), "-q"}).exit_code == 0);
  const auto m = itest::delaylab({"merge", mine.string(), (shard / "results.sqlite").string(), "-q"});
  CHECK(m.exit_code == 2);
  CHECK_THAT(m.err, Catch::Contains("would be lost: data/, measurements.csv"));
  CHECK(generation_of(mine) == before);
}

TEST_CASE("output: a lock file planted as a link is refused, and a finished run leaves no lock", "[output][ownership]") {
  const fs::path root = itest::fresh_dir("output_lock_link");
  const std::string good = exp_file("good.toml");
  write_text(root / "victim.txt", "precious\n");
  const fs::path shard = root / "shard";
  REQUIRE(itest::delaylab({"run", good, "--shard", "0/1", "--out", shard.string(), "-q"}).exit_code == 0);
  CHECK_FALSE(fs::exists(fs::symlink_status(root / ".shard.lock")));  // removed by the run that held it
  fs::create_symlink(root / "victim.txt", root / ".x.lock");
  fs::create_symlink(root / "victim.txt", root / ".x.partial");
  for (const auto& args : {std::vector<std::string>{"run", good, "--out", (root / "x").string(), "-q"},
                           std::vector<std::string>{"merge", (root / "x").string(), (shard / "results.sqlite").string(), "-q"}}) {
    const auto r = itest::delaylab(args);
    INFO(args[0] << ": " << r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Catch::Contains("the lock file " + (root / ".x.lock").string() + " is a symbolic link"));
    CHECK(itest::read_text(root / "victim.txt") == "precious\n");
  }
  // the lock taken, a staging folder planted as a link is refused too
  fs::remove(root / ".x.lock");
  const auto r = itest::delaylab({"run", good, "--out", (root / "x").string(), "-q"});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Contains((root / ".x.partial").string() + " is a symbolic link"));
  CHECK(itest::read_text(root / "victim.txt") == "precious\n");
  fs::remove(root / ".x.partial");
  CHECK(entries(root) == std::set<std::string>{"shard", "victim.txt"});
  const auto ok = itest::delaylab({"run", good, "--out", (root / "x").string(), "-q"});
  CHECK(ok.exit_code == 0);
  CHECK(entries(root) == std::set<std::string>{"shard", "victim.txt", "x"});
}

// issue 24 §4: from a deleted working folder, a relative or default output
// never resolves: refused at once, not a loop at 100 % CPU that ignores SIGTERM.
TEST_CASE("output: from a deleted working folder, run, merge and suite stop at once", "[output][signals]") {
  const fs::path root = itest::fresh_dir("output_deleted_cwd");
  const std::string good = exp_file("good.toml");
  const fs::path shard = root / "shard";
  REQUIRE(itest::delaylab({"run", good, "--shard", "0/1", "--out", shard.string(), "-q"}).exit_code == 0);
  const fs::path suite = root / "suite";
  fs::create_directories(suite);
  fs::copy_file(itest::experiment("good.toml"), suite / "a.toml");
  int n = 0;
  for (const auto& args : {std::vector<std::string>{"run", good, "-q"},
                           std::vector<std::string>{"run", good, "--out", "rel", "-q"},
                           std::vector<std::string>{"merge", "rel", (shard / "results.sqlite").string(), "-q"},
                           std::vector<std::string>{"suite", suite.string(), "-q"}}) {
    const fs::path gone = root / ("gone" + std::to_string(n++));
    fs::create_directories(gone);
    std::vector<std::string> sh = {"-c", "d=$1; shift; cd \"$d\" && rmdir \"$d\" && exec timeout -s KILL 10 \"$@\"", "sh",
                                   gone.string(), itest::cli_path().string()};
    sh.insert(sh.end(), args.begin(), args.end());
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = itest::run("/bin/sh", sh);
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    INFO(args[0] << " " << args.back() << ": " << r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Catch::Contains("the working folder no longer exists"));
    CHECK(took < 5.0);
  }
  CHECK(entries(root) == std::set<std::string>{"shard", "suite"});
}

// issue 24 §4: a signal ends a run within a second, even while it is busy
// with what no grid loop checks (here the exact analysis of 160 000 cells,
// tens of seconds before the first run).
TEST_CASE("output: SIGTERM ends a run within a second, whatever it is doing", "[output][signals]") {
  const fs::path root = itest::fresh_dir("output_signal_second");
  std::string text = itest::read_text(itest::source_dir() / ".." / ".." / "experiments" / "walgama1989" /
                                      "fig17-stability-boundary.toml");
  const std::string axis = "logspace = [-4, 4, 33]";
  REQUIRE(text.find(axis) != std::string::npos);
  text.replace(text.find(axis), axis.size(), "logspace = [-4, 4, 40000]");
  write_text(root / "big.toml", text);
  Child c({"run", (root / "big.toml").string(), "--out", (root / "out").string(), "--quiet", "--max-runs",
           "1000000000"}, root);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  c.signal(SIGTERM);
  const auto t0 = std::chrono::steady_clock::now();
  c.wait();
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  INFO(c.err());
  CHECK(took < 1.5);  // 0.8 s of grace for a clean stop, then at once (and a loaded machine)
  REQUIRE(WIFEXITED(c.status));
  CHECK(c.exit_code() == 143);
  CHECK_THAT(c.err(), Catch::Contains("stopped by SIGTERM"));
  CHECK_FALSE(fs::exists(root / "out"));
}

TEST_CASE("output: a file the user puts into the folder during a run is not lost, nor are the run's results",
          "[output][ownership]") {
  const fs::path root = itest::fresh_dir("output_added_during_run");
  const fs::path out = root / "out";
  REQUIRE(itest::delaylab({"run", exp_file("good.toml"), "--out", out.string(), "-q"}).exit_code == 0);
  const std::vector<std::string> args = {"run", exp_file("long_grid.toml"), "--out", out.string(), "-q", "--jobs", "1"};
  Child c(args, root);
  REQUIRE(appears(root / ".out.partial"));
  write_text(out / "mine.txt", "mine");
  c.wait();
  INFO(c.err());
  CHECK(c.exit_code() == 2);
  CHECK_THAT(c.err(), Catch::Contains("would be lost: mine.txt;") &&
                          Catch::Contains("this run's results are kept in " + (root / ".out.partial").string()));
  CHECK(itest::read_text(out / "mine.txt") == "mine");
  CHECK(fs::exists(root / ".out.partial" / "results.sqlite"));
  fs::rename(out / "mine.txt", root / "mine.txt");
  std::vector<std::string> resume = args;
  resume.push_back("--resume");
  const auto r = itest::delaylab(resume);
  INFO(r.err);
  CHECK(r.exit_code == 0);
  CHECK_FALSE(fs::exists(root / ".out.partial"));
  CHECK_FALSE(fs::exists(root / ".out.lock"));
  CHECK(fs::exists(out / "cells.csv"));
}

TEST_CASE("output: a run's folder holds exactly the files the command-line reference lists", "[output][docs]") {
  // the list is the code's (run_output_files, outputs.hpp), printed by describe --docs output-files for
  // docs/command-line.md: a file a run writes and the list omits (results.sqlite once) fails here
  const auto table = itest::delaylab({"describe", "--docs", "output-files"});
  REQUIRE(table.exit_code == 0);
  std::vector<std::pair<std::string, std::regex>> patterns;
  const std::regex row("^\\| `([^`]+)` \\|");
  std::istringstream lines(table.out);
  for (std::string line; std::getline(lines, line);) {
    std::smatch m;
    if (!std::regex_search(line, m, row)) continue;
    // <plot>, C and R stand for a plot's name, a cell and a replicate; the rest is literal
    std::string re;
    const std::string p = m[1];
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.compare(i, 6, "<plot>") == 0) {
        re += "[A-Za-z0-9_-]+";
        i += 5;
      } else if (p.compare(i, 5, "cellC") == 0) {
        re += "cell[0-9]+";
        i += 4;
      } else if (p.compare(i, 4, "repR") == 0) {
        re += "rep[0-9]+";
        i += 3;
      } else {
        if (std::string("\\^$.|?*+()[]{}").find(p[i]) != std::string::npos) re += '\\';
        re += p[i];
      }
    }
    patterns.emplace_back(p, std::regex(re));
  }
  REQUIRE(patterns.size() >= 8);
  const fs::path root = itest::fresh_dir("output_files_listed");
  const fs::path file = root / "listed.toml";
  write_text(file, std::string("[experiment]\nsamples = 40\n") + minimal_experiment +
                       "[[plot]]\nname = \"response_plot\"\nkind = \"timeseries\"\n");
  const auto r = itest::delaylab({"run", file.string(), "--out", (root / "out").string(), "--quiet"});
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  std::set<std::string> matched;
  for (const fs::path& f : itest::files_under(root / "out")) {
    const std::string rel = fs::relative(f, root / "out").generic_string();
    bool listed = false;
    for (const auto& [p, re] : patterns)
      if (std::regex_match(rel, re)) listed = true, matched.insert(p);
    INFO(rel);
    CHECK(listed);
  }
  for (const auto& [p, re] : patterns) {
    INFO("listed, not written: " << p);
    CHECK(matched.count(p) == 1);
  }
}

TEST_CASE("output: the plots, drawn in parallel, are the same bytes on one thread or two", "[output]") {
  // three plots of three kinds: write_plots() draws them at once, each with the fonts of its own
  // thread; what it writes (PNGs, their CSVs, index.html) must not depend on which thread drew what
  const fs::path root = itest::fresh_dir("output_plots_any_jobs");
  std::map<std::string, std::string> first;
  for (const char* jobs : {"1", "2", "1", "2"}) {
    const fs::path out = root / (std::string("jobs") + jobs);
    fs::remove_all(out);
    const auto r = itest::delaylab({"run", exp_file("csv_quoting.toml"), "--out", out.string(), "--quiet", "--jobs", jobs});
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const auto files = generation_of(out);
    REQUIRE(files.count("response.png") == 1);
    REQUIRE(files.count("variance.png") == 1);
    REQUIRE(files.count("filters.png") == 1);
    if (first.empty()) {
      first = files;
      continue;
    }
    REQUIRE(files.size() == first.size());
    for (const auto& [name, bytes] : files) {
      INFO(name << " with --jobs " << jobs);
      REQUIRE(first.count(name) == 1);
      CHECK(bytes == first.at(name));
    }
  }
}
