// `delaylab run` and `delaylab validate`.
//
// run: expand the grid, resolve and validate every cell, check the plots and
// expectations, then run cells × replicates on TBB and write, atomically,
// DIR/cells.csv, DIR/summary.json, DIR/trace.csv (one-cell experiments),
// DIR/traces/*.csv (the runs plots show), the PNGs and DIR/index.html.
#include "common.hpp"

#include "atomic_file.hpp"
#include "engine.hpp"
#include "expect.hpp"
#include "grid.hpp"
#include "outputs.hpp"
#include "plots.hpp"
#include "report.hpp"
#include "runner.hpp"

#include <delaylab/version.hpp>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <mutex>
#include <set>
#include <thread>
#include <unistd.h>

#ifndef DELAYLAB_GIT_REVISION
#define DELAYLAB_GIT_REVISION ""
#endif

namespace delaylab::cli {

namespace {

nlohmann::json plugins_json(const Experiment& e) {
  nlohmann::json j = nlohmann::json::array();
  auto add = [&](const PluginSpec& s) {
    j.push_back({{"kind", std::string(to_string(s.entry->kind))}, {"name", s.entry->name},
                 {"version", s.entry->version}, {"file", s.entry->file.string()}});
  };
  add(e.plant);
  add(e.predictor);
  add(e.controller);
  for (const auto& d : e.disturbances) add(d);
  return j;
}

Progress progress_mode(bool quiet) {
  if (quiet) return Progress::none;
  const char* ci = std::getenv("CI");
  if ((ci && *ci) || !::isatty(2)) return Progress::lines;
  return Progress::bar;
}

}  // namespace

int command_validate(const RunOptions& opt, const CommonOptions& common) {
  const PluginRegistry reg = load_registry(common);
  const CheckedExperiment checked = check_experiment(opt, reg);  // what `run` checks before it starts
  const Experiment& e = checked.base();
  std::cout << opt.file.string() << ": ok (" << e.name << ": " << checked.grid.cells.size() << " cell(s) × " << e.replicates
            << " replicate(s) of " << e.samples << " samples; plant '" << e.plant.entry->name << "', predictor '"
            << e.predictor.entry->name << "', controller '" << e.controller.entry->name << "')\n";
  return exit_ok;
}

int command_run(const RunOptions& opt, const CommonOptions& common) {
  return run_experiment(opt, load_registry(common)).exit_code;
}

RunOutcome run_experiment(const RunOptions& opt, const PluginRegistry& reg) {
  const CheckedExperiment checked = check_experiment(opt, reg);  // everything validate checks, before anything is written
  const ExperimentDocument& doc = checked.document;
  const Grid& grid = checked.grid;
  const std::vector<ResolvedCell>& cells = checked.cells;
  const std::vector<Expectation>& expectations = checked.expectations;
  const std::vector<PlotSpec>& plots = checked.plots;
  const auto& plotted = checked.plotted;
  const Experiment& base = checked.base();
  const std::filesystem::path dir = opt.out.empty() ? std::filesystem::path("out") / base.name : opt.out;

  // time estimate, from one timed run of the first cell
  const long R = base.replicates;
  const std::size_t runs = checked.runs;
  if (!opt.quiet) {
    // the second of two runs: a worker builds its plugins once, then restarts them
    Workspace probe;
    const Engine& first = *cells.front().engine;
    first.run_into(first.run_key(0, 0), probe);
    const auto t0 = std::chrono::steady_clock::now();
    first.run_into(first.run_key(0, 1), probe);
    const double one = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const unsigned jobs = opt.jobs ? opt.jobs : std::max(1u, std::thread::hardware_concurrency());
    std::cerr << base.name << ": " << cells.size() << " cell(s) × " << R << " replicate(s) = " << runs
              << " run(s) of " << base.samples << " samples; estimated " << one * double(runs) / double(jobs)
              << " s on " << jobs << " thread(s)\n";
  }

  std::set<std::pair<std::size_t, long>> wanted(plotted.begin(), plotted.end());
  const bool one_cell = cells.size() == 1;
  if (one_cell) wanted.insert({0, 0});  // DIR/trace.csv
  std::map<std::pair<std::size_t, long>, Trace> traces;
  std::mutex traces_mutex;
  RunnerOptions ro;
  ro.jobs = opt.jobs;
  ro.progress = progress_mode(opt.quiet);
  ro.keep_trace = [&](std::size_t c, long r) { return wanted.count({c, r}) > 0; };
  ro.on_trace = [&](std::size_t c, long r, const Trace& t) {
    write_trace_csv(t, dir / "traces" / ("cell" + std::to_string(c) + "_rep" + std::to_string(r) + ".csv"));
    if (one_cell && c == 0 && r == 0) write_trace_csv(t, dir / "trace.csv");
    std::lock_guard<std::mutex> lock(traces_mutex);
    traces[{c, r}] = t;
  };
  const GridResult result = run_grid(cells, R, ro);
  const auto aggregates = aggregate(result, cells.size());
  const auto verdicts = evaluate_expectations(expectations, grid, aggregates, cells);

  nlohmann::json summary;
  summary["tool"] = {{"name", "delaylab"}, {"version", version_string}, {"plugin_abi", plugin_abi_version}};
  if (*DELAYLAB_GIT_REVISION) summary["git_revision"] = DELAYLAB_GIT_REVISION;
  summary["experiment"] = base.to_json();
  summary["experiment_file"] = opt.file.string();
  summary["overrides"] = opt.overrides;
  summary["seed"] = base.seed;
  summary["replicates"] = R;
  summary["plugins"] = plugins_json(base);
  summary["axes"] = grid.axes;
  summary["cells"] = cells_json(grid, result, aggregates);
  // the first cell's means: for a one-cell experiment, *the* metrics
  nlohmann::json metrics = nlohmann::json::object();
  for (const auto& [name, a] : aggregates.front()) metrics[name] = number_or_null(a.mean);
  summary["metrics"] = metrics;
  summary["status"] = {{"runs", runs}, {"failed", result.failures()}};
  summary["failures"] = failures_json(grid, result);
  nlohmann::json exp = nlohmann::json::array();
  std::size_t failed_claims = 0;
  for (const auto& v : verdicts) {
    exp.push_back(v.json);
    failed_claims += !v.pass && !v.json.contains("deviation");
  }
  summary["expectations"] = exp;
  const double samples = double(runs) * double(base.samples);
  summary["timings"] = {{"seconds", result.seconds},
                        {"runs_per_second", double(runs) / std::max(result.seconds, 1e-9)},
                        {"samples_per_second", samples / std::max(result.seconds, 1e-9)}};

  write_file_atomically(dir / "cells.csv", cells_csv(grid, result));
  write_file_atomically(dir / "summary.json", summary.dump(2) + "\n");
  reports::ReportInput in{base.name, &doc, &grid, &cells, &result, &aggregates, &plots, &verdicts, &traces,
                          summary, dir};
  std::vector<std::string> pngs;
  try {
    pngs = reports::write_plots(in);
  } catch (const reports::PlotsFailed& e) {
    reports::write_index_html(in, e.drawn());  // the report of what could be drawn
    throw;
  }
  reports::write_index_html(in, pngs);

  if (!opt.quiet) {
    std::cout << base.name << ": " << runs << " run(s) in " << result.seconds << " s -> " << dir.string() << "/\n";
    if (one_cell)
      std::cout << "  var_e = " << aggregates[0].at("var_e").mean << ", offset = " << aggregates[0].at("offset").mean
                << ", iae = " << aggregates[0].at("iae").mean << '\n';
    for (const auto& v : verdicts)
      std::cout << "  " << (v.pass ? "PASS " : (v.json.contains("deviation") ? "DEVIATION " : "FAIL ")) << v.json["name"].get<std::string>()
                << ": " << v.detail << '\n';
  }
  RunOutcome outcome{exit_ok, base.name, base.figure, base.caption, dir, pngs, exp, result.failures(), runs};
  if (result.failures() > 0) {
    std::cerr << "delaylab: " << result.failures() << " of " << runs << " run(s) failed; the first: "
              << summary["failures"][0]["message"].get<std::string>() << " (cell " << summary["failures"][0]["cell"]
              << " " << summary["failures"][0]["axes"].dump() << ")\n";
    outcome.exit_code = exit_run_failed;
  } else if (failed_claims > 0) {
    std::cerr << "delaylab: " << failed_claims << " expectation(s) failed\n";
    outcome.exit_code = exit_expectation_failed;
  }
  return outcome;
}

}  // namespace delaylab::cli
