// The grid runner (runner.hpp) and its outputs (outputs.hpp): results that do
// not depend on --jobs, common random numbers, runs that fail without failing
// the grid (real plugin libraries that throw or return NaN, from
// tests/plugins/throwing), the aggregates against hand computation, and the
// CLI's --max-runs refusal.
#include "test_support.hpp"

#include "grid.hpp"
#include "metrics.hpp"
#include "outputs.hpp"
#include "runner.hpp"

#include "cli_support.hpp"

#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <dlfcn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

using namespace delaylab;
using namespace delaylab::test;
namespace fs = std::filesystem;

namespace {

constexpr double NaN = std::numeric_limits<double>::quiet_NaN();

// The build's plugins plus the misbehaving test plugins.
const PluginRegistry& test_registry() {
  static const PluginRegistry reg = PluginRegistry::discover({DELAYLAB_PLUGIN_DIR, DELAYLAB_TEST_PLUGIN_DIR});
  return reg;
}

// The paper's first-order plant with process and measurement noise, Smith + PI,
// a set-point step and a load step; `tail` adds [grid] and more.
std::string noisy(const std::string& experiment_keys, const std::string& tail,
                  const std::string& disturbance = "plugin = \"step\"\nat = 100\nsize = 0.4\n") {
  return "[experiment]\nname = \"r\"\nsamples = 200\nseed = 7\n" + experiment_keys + "\n" + first_order_plant +
         "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.1\n"
         "\n[predictor]\nplugin = \"smith\"\n"
         "\n[controller]\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\n"
         "\n[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n"
         "\n[[disturbance]]\n" + disturbance + "\n" + tail;
}

struct Run {
  Grid grid;
  std::vector<ResolvedCell> cells;
  long replicates = 1;
};

// Grid + resolved cells; the cells point into run.grid, so build in place.
std::unique_ptr<Run> prepare(const std::string& text) {
  auto r = std::make_unique<Run>();
  r->grid = expand_grid(ExperimentDocument::parse_string(text, "test.toml"));
  r->cells = resolve_cells(r->grid, test_registry());
  r->replicates = r->cells.front().experiment->replicates;
  return r;
}

GridResult run(const Run& r, unsigned jobs, RunnerOptions opt = {}) {
  opt.jobs = jobs;
  return run_grid(r.cells, r.replicates, opt);
}

// Every trace a grid produces, by (cell, replicate), copied from the workers.
struct TraceSink {
  std::mutex m;
  std::map<std::pair<std::size_t, long>, Trace> traces;
  RunnerOptions options() {
    RunnerOptions o;
    o.keep_trace = [](std::size_t, long) { return true; };
    o.on_trace = [this](std::size_t c, long r, const Trace& t) {
      std::lock_guard<std::mutex> lock(m);
      traces[{c, r}] = t;
    };
    return o;
  }
  // y − y_true: the measurement noise v(t) of one run
  std::vector<double> noise(std::size_t c, long r) const {
    const Trace& t = traces.at({c, r});
    const auto& y = t.column("y");
    const auto& yt = t.column("y_true");
    std::vector<double> v(y.size());
    for (std::size_t i = 0; i < y.size(); ++i) v[i] = y[i] - yt[i];
    return v;
  }
};

double mean_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += std::fabs(a[i] - b[i]);
  return s / double(a.size());
}

std::size_t lines(const std::string& text) { return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')); }

}  // namespace

TEST_CASE("cells.csv and the cells aggregates are byte-identical for jobs = 1 and jobs = 2") {
  const auto r = prepare(noisy("replicates = 5", "[grid]\n\"predictor.alpha\" = [1.0, 0.6, 0.3]\n"
                                                  "\"model.gain_factor\" = [0.9, 1.1]\n"));
  REQUIRE(r->cells.size() == 6);
  const GridResult one = run(*r, 1), two = run(*r, 2), again = run(*r, 2);
  REQUIRE(one.runs.size() == 30);
  CHECK(one.failures() == 0);
  const std::string csv1 = cells_csv(r->grid, one);
  CHECK(csv1 == cells_csv(r->grid, two));
  CHECK(csv1 == cells_csv(r->grid, again));
  const auto agg1 = aggregate(one, 6), agg2 = aggregate(two, 6);
  CHECK(cells_json(r->grid, one, agg1).dump() == cells_json(r->grid, two, agg2).dump());

  // not trivially equal: replicates see different noise, cells differ
  std::set<std::uint64_t> keys;
  for (const auto& rec : one.runs) keys.insert(rec.key);
  CHECK(keys.size() == 30);
  CHECK(one.runs[0].metrics.at("var_e") != one.runs[1].metrics.at("var_e"));
  CHECK(agg1[0].at("var_e").mean != agg1[5].at("var_e").mean);
  CHECK(lines(csv1) == 31);

  // the run at index cell·R + replicate is that cell's replicate, as one run of its engine gives it
  const RunRecord& rec = one.runs[4 * 5 + 3];
  CHECK(rec.cell == 4);
  CHECK(rec.replicate == 3);
  const Engine& engine = *r->cells[4].engine;
  CHECK(rec.key == engine.run_key(4, 3));
  const RunResult alone = engine.run(rec.key);
  REQUIRE(alone.status.ok());
  const Metrics m = compute_metrics(alone.trace, metrics_window(engine.experiment()));
  for (const auto& name : metric_names()) {
    INFO(name);
    if (std::isnan(m.at(name)))
      CHECK(std::isnan(rec.metrics.at(name)));
    else
      CHECK(rec.metrics.at(name) == m.at(name));
  }
}

TEST_CASE("common random numbers: a replicate has the same noise in every cell") {
  const std::string grid = "[grid]\n\"predictor.alpha\" = [1.0, 0.3]\n";
  SECTION("on") {
    const auto r = prepare(noisy("replicates = 2\ncommon_random_numbers = true", grid));
    TraceSink sink;
    const GridResult res = run(*r, 2, sink.options());
    REQUIRE(res.failures() == 0);
    REQUIRE(sink.traces.size() == 4);
    CHECK(res.runs[0].key == res.runs[2].key);  // (cell 0, rep 0) and (cell 1, rep 0)
    CHECK(res.runs[1].key == res.runs[3].key);
    CHECK(res.runs[0].key != res.runs[1].key);
    for (long rep = 0; rep < 2; ++rep) {
      const auto a = sink.noise(0, rep), b = sink.noise(1, rep);
      REQUIRE(a.size() == 200);
      // y − y_true recovers v(t) up to the rounding of the sum
      for (std::size_t t = 0; t < a.size(); ++t) REQUIRE(a[t] == Approx(b[t]).margin(1e-12));
    }
    // and yet the cells differ (α changes the loop), and the replicates differ
    CHECK(mean_abs_diff(sink.traces.at({0, 0}).column("y"), sink.traces.at({1, 0}).column("y")) > 1e-3);
    CHECK(mean_abs_diff(sink.noise(0, 0), sink.noise(0, 1)) > 0.1);
  }
  SECTION("off: every cell has its own noise") {
    const auto r = prepare(noisy("replicates = 2", grid));
    TraceSink sink;
    const GridResult res = run(*r, 2, sink.options());
    REQUIRE(res.failures() == 0);
    CHECK(res.runs[0].key != res.runs[2].key);
    // E|v1 − v2| = 2·sqrt(0.1/π) ≈ 0.357 for independent v of variance 0.1
    CHECK(mean_abs_diff(sink.noise(0, 0), sink.noise(1, 0)) == Approx(0.357).margin(0.08));
  }
}

TEST_CASE("a plugin that throws fails its runs with its message and sample — the other cells finish") {
  // 400 samples: ξ is asked for in blocks of 256 (engine.hpp), so a throw at
  // t = 50 fails the run at sample 0 and one at t = 300 at sample 256
  std::string text = noisy("replicates = 2", "[grid]\n\"disturbance[0].at\" = [-1, 50, 300]\n",
                           "plugin = \"test_throw_at\"\nat = -1\n");
  text.replace(text.find("samples = 200"), 13, "samples = 400");
  const auto r = prepare(text);
  REQUIRE(r->cells.size() == 3);
  TraceSink sink;
  const GridResult res = run(*r, 2, sink.options());
  REQUIRE(res.runs.size() == 6);
  CHECK(res.failures() == 4);
  for (long rep = 0; rep < 2; ++rep) {
    const RunRecord& ok = res.runs[static_cast<std::size_t>(rep)];
    CHECK(ok.status.ok());
    CHECK(std::isfinite(ok.metrics.at("var_e")));
    CHECK(sink.traces.at({0, rep}).samples == 400);
    for (std::size_t c = 1; c < 3; ++c) {
      const long at = c == 1 ? 50 : 300, block = c == 1 ? 0 : 256;
      const RunRecord& bad = res.runs[c * 2 + static_cast<std::size_t>(rep)];
      INFO("cell " << c << " replicate " << rep << ": " << bad.status.message);
      CHECK(bad.status.code == RunStatus::Code::failed);
      CHECK(bad.status.sample == block);
      CHECK_THAT(bad.status.message, Catch::Contains("test_throw_at: deliberate failure at t = " + std::to_string(at)));
      CHECK_THAT(bad.status.message,
                 Catch::Contains("for samples " + std::to_string(block) + "…" + std::to_string(c == 1 ? 255 : 399)));
      CHECK(bad.status.plugin == "disturbance 'test_throw_at'");  // the plugin that threw
      CHECK(sink.traces.at({c, rep}).samples == block);  // the samples before the block
      // a failed run has no metrics (not metrics of the part that ran)
      for (const auto& name : metric_names()) CHECK(std::isnan(bad.metrics.at(name)));
    }
  }
  const auto agg = aggregate(res, 3);
  CHECK(agg[0].at("var_e").n == 2);
  CHECK(agg[1].at("var_e").n == 0);
  CHECK(std::isnan(agg[1].at("var_e").mean));

  const std::string csv = cells_csv(r->grid, res);
  std::istringstream rows(csv);
  std::string header, row;
  std::getline(rows, header);
  CHECK_THAT(header, Catch::StartsWith("cell,replicate,disturbance[0].at,seed,status,var_e,"));
  std::vector<std::string> status;
  while (std::getline(rows, row)) status.push_back(row);
  REQUIRE(status.size() == 6);
  CHECK_THAT(status[0], Catch::StartsWith("0,0,-1,"));
  CHECK_THAT(status[0], Catch::Contains(",ok,"));
  CHECK_THAT(status[2], Catch::StartsWith("1,0,50,"));
  CHECK_THAT(status[2], Catch::Contains(",failed,nan,nan,"));

  const nlohmann::json failures = failures_json(r->grid, res);
  REQUIRE(failures.size() == 4);
  CHECK(failures[0]["cell"] == 1);
  CHECK(failures[0]["replicate"] == 0);
  CHECK(failures[0]["status"] == "failed");
  CHECK(failures[0]["sample"] == 0);
  CHECK(failures[0]["axes"] == nlohmann::json{{"disturbance[0].at", 50}});
  const nlohmann::json cells = cells_json(r->grid, res, agg);
  CHECK(cells[0]["failed"] == 0);
  CHECK(cells[1]["failed"] == 2);
  CHECK(cells[1]["metrics"]["var_e"]["mean"].is_null());

  // summary.json's cells, dumped cell by cell in parallel, are the bytes of one dump
  nlohmann::json summary = {{"axes", r->grid.axes}, {"zeta", "after the cells"}, {"status", {{"runs", 6}}}};
  summary["note"] = "a user's string that looks like the member: \n  \"cells\": \"\u0001delaylab cells\u0001\"";
  nlohmann::json whole = summary;
  whole["cells"] = cells;
  nlohmann::json parts = cells;
  CHECK(dump_summary(summary, parts) == whole.dump(2));
  CHECK(parts.empty());
  CHECK(dump_summary(summary, dumped_cells(r->grid, res, agg)) == whole.dump(2));  // as `run` writes them
  nlohmann::json none = nlohmann::json::array();
  whole["cells"] = none;
  CHECK(dump_summary(summary, none) == whole.dump(2));
  CHECK(dump_summary(summary, std::vector<std::string>{}) == whole.dump(2));
}

TEST_CASE("lanes on and off give the same runs, bit for bit, failures and their messages included") {
  // 9 replicates: two groups of four in lanes and one run alone a cell; a
  // throw at t = 50 or 300 fails every run of its cell, in lanes (which then
  // run each alone) and alone
  std::string text = noisy("replicates = 9", "[grid]\n\"disturbance[0].at\" = [-1, 50, 300]\n",
                           "plugin = \"test_throw_at\"\nat = -1\n");
  text.replace(text.find("samples = 200"), 13, "samples = 400");
  const auto r = prepare(text);
  TraceSink on_sink, off_sink;
  RunnerOptions off = off_sink.options();
  off.lanes = false;
  for (const unsigned jobs : {1u, 2u}) {
    INFO("jobs " << jobs);
    const GridResult on = run(*r, jobs, on_sink.options()), alone = run(*r, jobs, off);
    REQUIRE(on.runs.size() == 27);
    CHECK(on.failures() == 18);
    for (std::size_t i = 0; i < on.runs.size(); ++i) {
      const RunRecord &a = on.runs[i], &b = alone.runs[i];
      INFO("run " << i << ": " << a.status.message);
      CHECK(a.key == b.key);
      CHECK(a.status.code == b.status.code);
      CHECK(a.status.sample == b.status.sample);
      CHECK(a.status.message == b.status.message);
      CHECK(a.status.plugin == b.status.plugin);
      for (const auto& name : metric_names())
        CHECK(std::bit_cast<std::uint64_t>(a.metrics.at(name)) == std::bit_cast<std::uint64_t>(b.metrics.at(name)));
    }
    CHECK(cells_csv(r->grid, on) == cells_csv(r->grid, alone));
    REQUIRE(on_sink.traces.size() == off_sink.traces.size());
    for (const auto& [at, trace] : on_sink.traces) {
      const Trace& other = off_sink.traces.at(at);
      CHECK(trace.names == other.names);
      CHECK(trace.samples == other.samples);
      for (std::size_t c = 0; c < trace.columns.size(); ++c) {  // a run that failed at sample 0 has empty columns
        REQUIRE(trace.columns[c].size() == other.columns[c].size());
        CHECK((trace.columns[c].empty() ||
               std::memcmp(trace.columns[c].data(), other.columns[c].data(), trace.columns[c].size() * sizeof(double)) == 0));
      }
    }
  }
}

TEST_CASE("a plugin that returns NaN ends its runs as non_finite, naming the signal and the plugin") {
  const auto r = prepare(noisy("replicates = 3", "[grid]\n\"disturbance[0].at\" = [-1, 50]\n",
                               "plugin = \"test_nan_at\"\nat = -1\n"));
  TraceSink sink;
  const GridResult res = run(*r, 2, sink.options());
  REQUIRE(res.runs.size() == 6);
  CHECK(res.failures() == 3);
  for (long rep = 0; rep < 3; ++rep) {
    CHECK(res.runs[static_cast<std::size_t>(rep)].status.ok());
    const RunStatus& st = res.runs[3 + static_cast<std::size_t>(rep)].status;
    INFO(st.message);
    CHECK(st.code == RunStatus::Code::non_finite);
    CHECK(st.sample == 50);
    CHECK(st.signal == "xi");
    CHECK(st.plugin == "disturbance 'test_nan_at'");
    CHECK_THAT(st.message, Catch::Contains("xi"));
    CHECK_THAT(st.message, Catch::Contains("disturbance 'test_nan_at'"));
    CHECK_THAT(st.message, Catch::Contains("sample 50"));
    const Trace& t = sink.traces.at({1, rep});
    CHECK(t.samples == 50);
    for (const auto& col : t.columns) {
      REQUIRE(col.size() == 50);
      for (double v : col) REQUIRE(std::isfinite(v));  // nothing non-finite was recorded
    }
  }
  CHECK_THAT(cells_csv(r->grid, res), Catch::Contains("\n1,0,50,"));
  CHECK(failures_json(r->grid, res)[0]["status"] == "non_finite");
}

TEST_CASE("a predictor's extra signal that turns non-finite ends the run at its own sample") {
  // 600 samples, three blocks of 256: the NaN in the second block is found
  // when that block is recorded, and must win over a later failure
  auto status = [](const std::string& predictor_keys) {
    std::string text = noisy("", "", "plugin = \"step\"\nat = 100\nsize = 0.4\n");
    text.replace(text.find("samples = 200"), 13, "samples = 600");
    text.replace(text.find("plugin = \"smith\""), 16, "plugin = \"test_bad_extra\"\n" + predictor_keys);
    const Experiment e = ExperimentDocument::parse_string(text, "t.toml").resolve(test_registry());
    const Engine engine(e);
    Workspace ws;
    const RunStatus st = engine.run_into(engine.run_key(0, 0), ws);
    CHECK(ws.trace().samples == (st.ok() ? 600 : st.sample));
    return st;
  };
  CHECK(status("").ok());
  const RunStatus one = status("first_at = 300");
  CHECK(one.code == RunStatus::Code::non_finite);
  CHECK(one.sample == 300);
  CHECK(one.signal == "first");
  CHECK(one.plugin == "predictor 'test_bad_extra'");
  // the earlier of two signals, and at one sample the first listed
  CHECK(status("first_at = 420\nsecond_at = 301").signal == "second");
  CHECK(status("first_at = 301\nsecond_at = 301").signal == "first");
  // a NaN before a throw in the same block ends the run at the NaN
  const RunStatus before_throw = status("second_at = 270\nthrow_at = 290");
  CHECK(before_throw.code == RunStatus::Code::non_finite);
  CHECK(before_throw.sample == 270);
  const RunStatus thrown = status("second_at = 295\nthrow_at = 290");
  CHECK(thrown.code == RunStatus::Code::failed);
  CHECK(thrown.sample == 290);
  CHECK_THAT(thrown.message, Catch::Contains("deliberate failure at t = 290"));
}

TEST_CASE("a non-finite ξ, ŷ or u ends the run at its own sample, with the trace before it intact") {
  // 600 samples, three blocks of 256; the failures at sample 300, inside the
  // second block. ξ = a load step plus test_nan_at; ŷ from test_bad_extra
  // (ŷ(t+i|t) = y(t)); u from test_nan_control, a P controller.
  auto text = [](const std::string& nan_at, const std::string& predictor_keys, const std::string& control_at,
                 const std::string& other = "") {
    std::string t = noisy("", "[[disturbance]]\nplugin = \"test_nan_at\"\nat = " + nan_at + "\n");
    t.replace(t.find("samples = 200"), 13, other.empty() ? "samples = 600" : "samples = 280");
    if (!other.empty()) {  // another set point, load and length
      t.replace(t.find("value = 1.0"), 11, "value = 2.0");
      t.replace(t.find("size = 0.4"), 10, "size = 0.9");
    }
    t.replace(t.find("plugin = \"smith\""), 16, "plugin = \"test_bad_extra\"\n" + predictor_keys);
    t.replace(t.find("plugin = \"pid\"\nkp = -1.36\nti = 14.2"), 36, "plugin = \"test_nan_control\"\nat = " + control_at);
    return ExperimentDocument::parse_string(t, "t.toml").resolve(test_registry());
  };
  const Experiment reference = text("-1", "", "-1");
  const Engine reference_engine(reference);
  const RunResult full = reference_engine.run(reference_engine.run_key(0, 0));
  REQUIRE(full.status.ok());

  auto stopped = [&](const Experiment& e, long at = 300) {
    // The workspace last held another experiment's full run, so a column not
    // recorded up to the stop would show that run's values.
    const Experiment other = text("-1", "", "-1", "other");
    Workspace ws;
    const Engine other_engine(other);
    REQUIRE(other_engine.run_into(other_engine.run_key(3, 9), ws).ok());
    const Engine engine(e);
    const RunStatus st = engine.run_into(engine.run_key(0, 0), ws);
    CHECK(st.code == RunStatus::Code::non_finite);
    CHECK(st.sample == at);
    CHECK(ws.trace().samples == at);
    REQUIRE(ws.trace().names == full.trace.names);
    for (std::size_t c = 0; c < full.trace.names.size(); ++c) {
      INFO("column " << full.trace.names[c]);
      REQUIRE(ws.trace().columns[c].size() == static_cast<std::size_t>(at));
      CHECK(std::equal(ws.trace().columns[c].begin(), ws.trace().columns[c].end(), full.trace.columns[c].begin()));
    }
    return st;
  };
  const RunStatus xi = stopped(text("300", "", "-1"));
  CHECK(xi.signal == "xi");
  CHECK(xi.plugin == "disturbance 'test_nan_at'");
  const RunStatus yhat = stopped(text("-1", "yhat_at = 300", "-1"));
  CHECK(yhat.signal == "yhat");
  CHECK(yhat.plugin == "predictor 'test_bad_extra'");
  const RunStatus u = stopped(text("-1", "", "300"));
  CHECK(u.signal == "u");
  CHECK(u.plugin == "controller 'test_nan_control'");
  CHECK_THAT(u.message, Catch::Contains("non-finite u at sample 300"));
  // at one sample the order of tests is ξ, y, ŷ, the extra signals, u
  CHECK(stopped(text("300", "yhat_at = 300\nfirst_at = 300", "300")).signal == "xi");
  CHECK(stopped(text("-1", "yhat_at = 300\nfirst_at = 300", "300")).signal == "yhat");
  CHECK(stopped(text("-1", "first_at = 300", "300")).signal == "first");
  // an earlier failure wins
  CHECK(stopped(text("-1", "second_at = 300", "301")).signal == "second");
  // a throw later in the block: the extra signal's NaN before it ends the run
  CHECK(stopped(text("-1", "second_at = 290\nthrow_at = 300", "-1"), 290).signal == "second");
}

TEST_CASE("what a grid's worker builds, it destroys itself, grid after grid") {
  // test_owner_thread counts its instances destroyed on a thread other than
  // their builder's; with `meet`, a grid's first run waits until the other
  // thread has started one, so that both threads take runs on any machine.
  auto grid = [](const std::string& seed) {
    std::string t = noisy("replicates = 60", "", "plugin = \"test_owner_thread\"\nsleep_us = 300\nmeet = true\n");
    t.replace(t.find("seed = 7"), 8, "seed = " + seed);
    return prepare(t);
  };
  const auto first = grid("1"), second = grid("2");  // two engines: the second grid rebuilds every plugin
  void* lib = dlopen(DELAYLAB_TEST_PLUGIN_DIR "/delaylab_test_owner_thread.so", RTLD_NOW | RTLD_NOLOAD);
  REQUIRE(lib != nullptr);  // loaded by the registry
  const auto foreign = reinterpret_cast<long (*)()>(dlsym(lib, "delaylab_test_foreign_destructions"));
  const auto reset_meeting = reinterpret_cast<void (*)()>(dlsym(lib, "delaylab_test_reset_meeting"));
  REQUIRE(foreign != nullptr);
  REQUIRE(reset_meeting != nullptr);
  for (const auto* r : {first.get(), second.get(), first.get()}) {
    std::mutex m;
    std::set<std::thread::id> threads;  // that ran runs of this grid
    RunnerOptions opt;
    opt.keep_trace = [](std::size_t, long) { return true; };
    opt.on_trace = [&](std::size_t, long, const Trace&) {
      std::lock_guard<std::mutex> lock(m);
      threads.insert(std::this_thread::get_id());
    };
    reset_meeting();
    const GridResult result = run(*r, 2, opt);
    CHECK(result.failures() == 0);
    CHECK(threads.size() == 2);
    CHECK(foreign() == 0);
  }
  dlclose(lib);
}

TEST_CASE("aggregate: mean, sample std, Student-t 95% CI and n over a cell's finite, successful runs") {
  // A grid of 3 cells, results written by hand.
  const Grid grid = expand_grid(
      ExperimentDocument::parse_string(noisy("", "[grid]\n\"predictor.alpha\" = [1.0, 0.5, 0.25]\n"), "test.toml"));
  REQUIRE(grid.cells.size() == 3);
  GridResult res;
  res.replicates = 4;
  res.runs.resize(12);
  // cell 0: var_e = 1, 2, 4, 5; iae = 10 everywhere
  // cell 1: var_e = 3, NaN, 7, <failed run: 1000>; iae only in one run
  // cell 2: every run failed
  const double var_e[3][4] = {{1, 2, 4, 5}, {3, NaN, 7, 1000}, {9, 9, 9, 9}};
  for (std::size_t c = 0; c < 3; ++c)
    for (std::size_t k = 0; k < 4; ++k) {
      RunRecord& rec = res.runs[c * 4 + k];
      rec.cell = c;
      rec.replicate = static_cast<long>(k);
      for (const auto& name : metric_names()) rec.metrics[name] = NaN;
      rec.metrics["var_e"] = var_e[c][k];
      rec.metrics["iae"] = c == 0 ? 10.0 : (k == 0 ? 2.5 : NaN);
      if ((c == 1 && k == 3) || c == 2) rec.status.code = RunStatus::Code::failed;
    }
  CHECK(res.failures() == 5);
  const auto agg = aggregate(res, 3);
  REQUIRE(agg.size() == 3);
  for (const auto& name : metric_names()) CHECK(agg[0].count(name) == 1);

  const Aggregate& a = agg[0].at("var_e");
  CHECK(a.n == 4);
  CHECK(a.mean == Approx(3.0));
  // Σ(x − 3)² = 4 + 1 + 1 + 4 = 10; s = sqrt(10/3)
  CHECK(a.std == Approx(std::sqrt(10.0 / 3.0)));
  CHECK(a.ci95 == Approx(3.182 * std::sqrt(10.0 / 3.0) / 2.0));
  const Aggregate& flat = agg[0].at("iae");
  CHECK(flat.n == 4);
  CHECK(flat.mean == 10.0);
  CHECK(flat.std == 0.0);
  CHECK(flat.ci95 == 0.0);

  const Aggregate& b = agg[1].at("var_e");  // the NaN and the failed run are left out
  CHECK(b.n == 2);
  CHECK(b.mean == Approx(5.0));
  CHECK(b.std == Approx(std::sqrt(8.0)));
  CHECK(b.ci95 == Approx(12.706 * std::sqrt(8.0) / std::sqrt(2.0)));
  const Aggregate& single = agg[1].at("iae");
  CHECK(single.n == 1);
  CHECK(single.mean == 2.5);
  CHECK(single.std == 0.0);
  CHECK(single.ci95 == 0.0);

  const Aggregate& none = agg[2].at("var_e");
  CHECK(none.n == 0);
  CHECK(std::isnan(none.mean));
  CHECK(std::isnan(agg[0].at("overshoot").mean));
  CHECK(agg[0].at("overshoot").n == 0);

  // summary.json: NaN becomes null, n stays
  const nlohmann::json cells = cells_json(grid, res, agg);
  CHECK(cells[0]["metrics"]["var_e"]["mean"].get<double>() == Approx(3.0));
  CHECK(cells[0]["metrics"]["var_e"]["n"] == 4);
  CHECK(cells[1]["failed"] == 1);
  CHECK(cells[2]["failed"] == 4);
  CHECK(cells[2]["metrics"]["var_e"]["mean"].is_null());
  CHECK(cells[0]["axes"] == nlohmann::json{{"predictor.alpha", 1.0}});
}

TEST_CASE("student_t975: the table and the large-dof expansion") {
  CHECK(std::isnan(student_t975(0)));
  CHECK(student_t975(1) == Approx(12.706).margin(5e-4));
  CHECK(student_t975(2) == Approx(4.303).margin(5e-4));
  CHECK(student_t975(5) == Approx(2.571).margin(5e-4));
  CHECK(student_t975(10) == Approx(2.228).margin(5e-4));
  CHECK(student_t975(30) == Approx(2.042).margin(5e-4));
  // reference quantiles t(0.975; ν)
  CHECK(student_t975(31) == Approx(2.0395).margin(5e-4));
  CHECK(student_t975(40) == Approx(2.0211).margin(5e-4));
  CHECK(student_t975(60) == Approx(2.0003).margin(5e-4));
  CHECK(student_t975(120) == Approx(1.9799).margin(5e-4));
  CHECK(student_t975(1000000) == Approx(1.95996).margin(1e-4));
  // decreasing towards z = 1.96 across the table's end
  double prev = student_t975(1);
  for (std::size_t dof = 2; dof <= 200; ++dof) {
    INFO(dof);
    const double t = student_t975(dof);
    CHECK(t < prev);
    CHECK(t > 1.959963984540054);
    prev = t;
  }
}

TEST_CASE("the CLI refuses a grid larger than --max-runs, naming the run count and the flag") {
  const Scratch s("max-runs");
  const fs::path file = s.write("grid.toml", noisy("replicates = 4", "[grid]\n\"predictor.alpha\" = [1.0, 0.6, 0.3]\n"));
  const fs::path out = s.dir / "out";
  const CliResult refused = run_cli(s, "run '" + file.string() + "' --out '" + out.string() + "' -q --max-runs 11");
  INFO(refused.err);
  CHECK(refused.code == 2);
  CHECK_THAT(refused.err, Catch::Contains("3 cells × 4 replicates = 12 runs"));
  CHECK_THAT(refused.err, Catch::Contains("--max-runs 11"));
  CHECK_THAT(refused.err, Catch::Contains("--max-runs 12"));  // how to run it anyway
  CHECK_FALSE(fs::exists(out / "cells.csv"));

  const CliResult ran = run_cli(s, "run '" + file.string() + "' --out '" + out.string() + "' -q --max-runs 12 --jobs 2");
  INFO(ran.err);
  CHECK(ran.code == 0);
  CHECK(lines(slurp(out / "cells.csv")) == 13);
}

TEST_CASE("the CLI: a grid with failing runs exits 1, reports the first failure, and still writes its outputs") {
  const Scratch s("failing");
  const fs::path file = s.write("fail.toml", noisy("replicates = 2", "[grid]\n\"disturbance[0].at\" = [-1, 30]\n",
                                                   "plugin = \"test_throw_at\"\nat = -1\n"));
  const fs::path out = s.dir / "out";
  const CliResult r = run_cli(s, "run '" + file.string() + "' --out '" + out.string() + "' -q --plugin-path '" +
                           DELAYLAB_TEST_PLUGIN_DIR + "'");
  INFO(r.err);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Catch::Contains("2 of 4 run(s) failed"));
  CHECK_THAT(r.err, Catch::Contains("test_throw_at: deliberate failure at t = 30"));
  const nlohmann::json summary = nlohmann::json::parse(slurp(out / "summary.json"));
  CHECK(summary["status"]["failed"] == 2);
  REQUIRE(summary["failures"].size() == 2);
  CHECK(summary["failures"][1]["replicate"] == 1);
  CHECK(summary["cells"][0]["failed"] == 0);
  CHECK(summary["cells"][0]["metrics"]["var_e"]["n"] == 2);
}

TEST_CASE("the CLI: a plugin that throws anything (an int, a C string) from update, restart or its constructor fails "
          "its runs, named, and the grid finishes and exits 1") {
  const Scratch s("throw_any");
  for (const std::string in : {"update", "restart", "constructor"}) {
    for (const std::string thrown : {"int", "text"}) {
      DYNAMIC_SECTION("from " << in << ", thrown: " << thrown) {
        // 2 cells: the check builds the predictor twice (builds_ok), the runs build it again and throw
        std::string text = noisy("replicates = 3", "[grid]\n\"controller.kp\" = [-1.36, -1.0]\n");
        text.replace(text.find("plugin = \"smith\""), 16,
                     "plugin = \"test_throw_any\"\nin = \"" + in + "\"\nthrown = \"" + thrown + "\"\nbuilds_ok = 2");
        const fs::path file = s.write("throw_any.toml", text);
        const fs::path out = s.dir / ("out_" + in + "_" + thrown);
        const CliResult r = run_cli(s, "run '" + file.string() + "' --out '" + out.string() + "' -q --jobs 1 --plugin-path '" +
                                           DELAYLAB_TEST_PLUGIN_DIR + "'");
        INFO(r.err);
        CHECK(r.code == 1);
        CHECK_THAT(r.err, !Catch::Contains("terminate"));
        CHECK_THAT(r.err, Catch::Contains("(predictor 'test_throw_any'): "));
        CHECK_THAT(r.err, Catch::Contains(thrown == "int" ? "not a std::exception" : "test_throw_any: a C string"));
        const nlohmann::json summary = nlohmann::json::parse(slurp(out / "summary.json"));
        CHECK(summary["failures"].size() >= 1);
        CHECK_THAT(summary["failures"][0]["message"].get<std::string>(), Catch::Contains("(predictor 'test_throw_any')"));
      }
    }
  }
}

TEST_CASE("the CLI: a one-cell experiment whose plugin fails at construction in its runs, or is built for another delay, reports that failure, exit 1") {
  const Scratch s("one_cell_build_fails");
  std::string text = noisy("replicates = 2", "");
  text.replace(text.find("plugin = \"smith\""), 16, "plugin = \"test_throw_any\"\nin = \"constructor\"\nthrown = \"std\"");
  const fs::path file = s.write("one.toml", text);
  const CliResult v = run_cli(s, "validate '" + file.string() + "' --plugin-path '" + DELAYLAB_TEST_PLUGIN_DIR + "'");
  CHECK(v.code == 0);  // its one check build succeeds (builds_ok = 1)
  const CliResult r = run_cli(s, "run '" + file.string() + "' --out '" + (s.dir / "out").string() + "' -q --plugin-path '" +
                                     DELAYLAB_TEST_PLUGIN_DIR + "'");
  INFO(r.err);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, !Catch::Contains("has no column"));
  CHECK_THAT(r.err, Catch::Contains("2 of 2 run(s) failed"));
  CHECK_THAT(r.err, Catch::Contains("test_throw_any: deliberate failure in the constructor"));

  // a predictor built for another delay than the design model's: every run fails, and says why
  std::string other = noisy("replicates = 2", "");
  other.replace(other.find("plugin = \"smith\""), 16, "plugin = \"test_throw_any\"\nin = \"nowhere\"\ndelay_offset = 2");
  const fs::path file2 = s.write("other_delay.toml", other);
  const CliResult d = run_cli(s, "run '" + file2.string() + "' --out '" + (s.dir / "out2").string() + "' -q --plugin-path '" +
                                     DELAYLAB_TEST_PLUGIN_DIR + "'");
  INFO(d.err);
  CHECK(d.code == 1);
  CHECK_THAT(d.err, !Catch::Contains("has no column"));
  CHECK_THAT(d.err, Catch::Contains("predictor 'test_throw_any' was built for delay"));
}

TEST_CASE("the CLI: a loop of more states than the exact analysis's bound is simulated only, and says so") {
  const Scratch s("many_states");
  const std::string text = noisy("", "", "plugin = \"test_many_states\"\nstates = 3000\n");
  const fs::path file = s.write("many.toml", text);
  const std::string plugins = " --plugin-path '" + std::string(DELAYLAB_TEST_PLUGIN_DIR) + "'";
  const CliResult a = run_cli(s, "analyze '" + file.string() + "'" + plugins);
  INFO(a.err);
  CHECK(a.code == 0);
  CHECK_THAT(a.out, Catch::Contains("the closed loop would have 30"));  // 3000, u(t−1), d = 3 and the plugins'
  CHECK_THAT(a.out, Catch::Contains("states (disturbance 'test_many_states': 3000)"));
  CHECK_THAT(a.out, Catch::Contains("beyond the exact analysis's bound of 2000 states (max_analysis_states"));
  CHECK(run_cli(s, "validate '" + file.string() + "'" + plugins).code == 0);
  // below the bound, the same plugin is analysed
  const fs::path small = s.write("small.toml", noisy("", "", "plugin = \"test_many_states\"\nstates = 10\n"));
  const CliResult b = run_cli(s, "analyze '" + small.string() + "'" + plugins);
  CHECK(b.code == 0);
  CHECK_THAT(b.out, !Catch::Contains("beyond the exact analysis's bound"));
}
