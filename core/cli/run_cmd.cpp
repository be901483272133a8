// `delaylab run` and `delaylab validate`.
//
// run: expand the grid, resolve and validate every cell, check the plots and
// expectations, then run cells × replicates on TBB and write DIR/cells.csv,
// DIR/summary.json, DIR/trace.csv (one-cell experiments), DIR/traces/*.csv
// (the runs plots show), the PNGs and DIR/index.html, as one generation:
// built beside DIR and swapped in at the end (output_generation.hpp).
#include "common.hpp"
#include "interrupt.hpp"

#include "atomic_file.hpp"
#include "engine.hpp"
#include "exact.hpp"
#include "expect.hpp"
#include "grid.hpp"
#include "human.hpp"
#include "output_generation.hpp"
#include "outputs.hpp"
#include "plots.hpp"
#include "report_library.hpp"
#include "runner.hpp"

#include <delaylab/version.hpp>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <mutex>
#include <optional>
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

RunOutcome run_experiment(const RunOptions& opt, const PluginRegistry& reg, const std::filesystem::path* into) {
  const auto started = std::chrono::steady_clock::now();
  auto seconds_since_start = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count(); };
  CheckedExperiment checked = check_experiment(opt, reg);  // everything validate checks, before anything is written
  const ExperimentDocument& doc = checked.document;
  const Grid& grid = checked.grid;
  std::vector<ResolvedCell>& cells = checked.cells;
  const std::vector<Expectation>& expectations = checked.expectations;
  const std::vector<PlotSpec>& plots = checked.plots;
  const auto& plotted = checked.plotted;
  const Experiment& base = checked.base();

  // the exact analysis first: which cells are linear, stable, and analysed instead of simulated
  // (check_experiment() made it: it can refuse a cell, so validate makes it too)
  const double exact_seconds = checked.exact_seconds;
  std::vector<char> skip(cells.size(), 0);
  std::size_t exact_cells = 0, unstable = 0, hidden = 0, not_linear = 0;
  const auto is_unstable = [&](std::size_t c) {
    const ExactAnalysis& x = *cells[c].exact;
    return x.linear() && !x.stable && !x.outputs_bounded;
  };
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const ExactAnalysis& x = *cells[c].exact;
    skip[c] = exact_only(cells[c]);
    exact_cells += skip[c] != 0;
    not_linear += !x.linear();
    unstable += is_unstable(c);
    hidden += x.outputs_bounded;
  }
  if (unstable > 0) {
    std::size_t first = 0;
    while (!is_unstable(first)) ++first;
    std::cerr << "delaylab: " << unstable << " of " << cells.size()
              << " cell(s) are unstable (exact analysis: a closed-loop pole on or outside the unit circle); the first: cell "
              << first << " " << grid.cells[first].coords.dump() << ", spectral radius "
              << cells[first].exact->spectral_radius
              << (skip[first] ? "" : "; their runs are not averaged") << '\n';
  }
  if (hidden > 0) {
    std::size_t first = 0;
    while (!cells[first].exact->outputs_bounded) ++first;
    std::cerr << "delaylab: " << hidden << " of " << cells.size()
              << " cell(s) are not internally stable, but no output sees their unstable modes (spectral radius "
              << cells[first].exact->spectral_radius << ", as the outputs see it "
              << cells[first].exact->observed_spectral_radius << "); the first: cell " << first << " "
              << grid.cells[first].coords.dump() << "; their outputs are bounded and their runs averaged\n";
  }
  if (!opt.quiet && base.method != Experiment::Method::monte_carlo && not_linear > 0) {
    std::size_t first = 0;
    while (cells[first].exact->linear()) ++first;
    std::cerr << "delaylab: " << not_linear << " cell(s) are not linear and are simulated only; the first: cell "
              << first << ": " << cells[first].exact->not_linear.front() << '\n';
  }

  // size and time estimate, from one timed run of the first cell
  const long R = base.replicates;
  // at most cells × replicates, which check_experiment() bounded by --max-runs; cells analysed exactly run none
  const std::size_t runs = (cells.size() - exact_cells) * static_cast<std::size_t>(R);
  throw_if_interrupted();  // before anything on disk is touched
  // The outputs: a generation of the run's own, or a folder in the caller's (suite)
  std::optional<OutputGeneration> generation;
  if (!into) generation.emplace(opt.out.empty() ? std::filesystem::path("out") / base.name : opt.out, "run " + base.name);
  const std::filesystem::path dir = into ? *into : generation->staging();
  const std::filesystem::path shown = into ? *into : generation->target();
  if (!opt.quiet && runs > 0) {
    // The estimate, from what the grid's time is made of, each timed once on
    // the first simulated cell: a worker builds a cell's plugins when it
    // comes to the cell (the first run's extra time over the second), then
    // restarts them for each run (a run and its metrics: the second run);
    // every trace a plot or trace.csv keeps is written as CSV. For a small
    // experiment the builds and the CSV dominate, not the runs.
    Workspace probe;
    std::size_t simulated = 0;
    while (skip[simulated]) ++simulated;
    const Engine& first = *cells[simulated].engine;
    using clock = std::chrono::steady_clock;
    auto seconds_since = [](clock::time_point t) { return std::chrono::duration<double>(clock::now() - t).count(); };
    auto t = clock::now();
    first.run_into(first.run_key(simulated, 0), probe);
    const double built_and_run = seconds_since(t);
    t = clock::now();
    first.run_into(first.run_key(simulated, 1), probe);
    (void)compute_metrics(probe.trace(), metrics_window(first.experiment()));
    const double one = seconds_since(t);
    t = clock::now();
    const std::filesystem::path scratch = dir / ".estimate-trace.csv";
    write_trace_csv(probe.trace(), scratch);
    const double trace_csv = seconds_since(t);
    std::filesystem::remove(scratch);
    const unsigned jobs = opt.jobs ? opt.jobs : std::max(1u, std::thread::hardware_concurrency());
    const std::size_t workers = std::min<std::size_t>(jobs, runs);
    const std::size_t builds = std::min(runs, cells.size() - exact_cells + workers - 1);
    std::set<std::pair<std::size_t, long>> kept(plotted.begin(), plotted.end());  // traces/*.csv
    if (cells.size() == 1) kept.insert({0, 0});
    const std::size_t written = kept.size() + (cells.size() == 1 ? 1 : 0);  // and trace.csv
    const double estimate = (double(runs) * one + double(builds) * std::max(0.0, built_and_run - one)) / double(workers) +
                            double(written) * trace_csv;
    std::cerr << base.name << ": " << cells.size() << " cell(s) × " << R << " replicate(s) = " << runs
              << " run(s) of " << base.samples << " samples; estimated " << format_duration(estimate) << " on "
              << workers << " thread(s)\n";
  }

  std::set<std::pair<std::size_t, long>> wanted(plotted.begin(), plotted.end());
  const bool one_cell = cells.size() == 1;
  if (one_cell) wanted.insert({0, 0});  // DIR/trace.csv
  std::map<std::pair<std::size_t, long>, Trace> traces;
  std::mutex traces_mutex;
  RunnerOptions ro;
  ro.jobs = opt.jobs;
  ro.progress = progress_mode(opt.quiet);
  ro.stop = &interrupt_flag();
  ro.keep_trace = [&](std::size_t c, long r) { return wanted.count({c, r}) > 0; };
  ro.skip_cells = skip;
  ro.on_trace = [&](std::size_t c, long r, const Trace& t) {
    write_trace_csv(t, dir / "traces" / ("cell" + std::to_string(c) + "_rep" + std::to_string(r) + ".csv"));
    if (one_cell && c == 0 && r == 0) write_trace_csv(t, dir / "trace.csv");
    std::lock_guard<std::mutex> lock(traces_mutex);
    traces[{c, r}] = t;
  };
  const GridResult result = run_grid(cells, R, ro);
  throw_if_interrupted();
  auto aggregates = aggregate(result, cells.size());
  merge_exact(aggregates, cells);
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
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const ExactAnalysis& x = *cells[c].exact;
    nlohmann::json ex = {{"linear", x.linear()}, {"analysed_instead_of_simulated", skip[c] != 0}};
    if (!x.linear()) ex["not_linear"] = x.not_linear;
    else ex["stable"] = x.stable, ex["spectral_radius"] = x.spectral_radius;
    if (x.outputs_bounded) ex["outputs_bounded"] = true, ex["observed_spectral_radius"] = x.observed_spectral_radius;
    summary["cells"][c]["exact"] = ex;
  }
  nlohmann::json exact_json = {{"method", base.method == Experiment::Method::exact ? "exact"
                                          : base.method == Experiment::Method::both ? "both" : "monte-carlo"},
                               {"analysed_cells", exact_cells}, {"unstable_cells", unstable}, {"hidden_unstable_cells", hidden}, {"not_linear_cells", not_linear}};
  if (base.method == Experiment::Method::both) exact_json["check"] = exact_check(aggregates, cells);
  if (unstable > 0 && unstable < cells.size() - not_linear) exact_json["boundaries"] = stability_boundaries(grid, cells, reg);
  summary["exact"] = exact_json;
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
                        {"exact_seconds", exact_seconds},
                        {"runs_per_second", double(runs) / std::max(result.seconds, 1e-9)},
                        {"samples_per_second", samples / std::max(result.seconds, 1e-9)}};

  write_file_atomically(dir / "cells.csv",
                        cells_csv(grid, result, aggregates,
                                  base.method == Experiment::Method::monte_carlo ? std::vector<std::string>{}
                                                                                 : exact_metric_names()));
  write_file_atomically(dir / "summary.json", summary.dump(2) + "\n");
  reports::ReportInput in{base.name, &doc, &grid, &cells, &result, &aggregates, &plots, &verdicts, &traces,
                          summary, dir};
  // a plot that cannot be drawn throws: the generation is discarded, the previous one stays
  std::vector<std::string> pngs;
  try {
    pngs = report_library().write_plots(in);
  } catch (const reports::PlotsFailed& e) {
    if (result.failures() == 0) throw;  // finite results that the declaration does not fit (a log axis over 0)
    // check_experiment() took every declaration: what failed runs left is not finite enough to draw,
    // and the failed runs are the cause (exit 1), not the input
    std::cerr << "delaylab: " << e.what() << "\ndelaylab: " << result.failures() << " of " << runs
              << " run(s) failed, so the plots above could not be drawn; the first: "
              << summary["failures"][0]["message"].get<std::string>() << " (cell " << summary["failures"][0]["cell"]
              << " " << summary["failures"][0]["axes"].dump() << "); the output folder is as it was\n";
    return RunOutcome{exit_run_failed, base.name, base.figure, base.caption, shown, {}, exp, result.failures(), runs};
  }
  report_library().write_index_html(in, pngs);
  throw_if_interrupted();
  if (generation) generation->commit();

  if (!opt.quiet) {
    std::cout << base.name << ": " << runs << " run(s) in " << format_duration(result.seconds) << " ("
              << format_duration(seconds_since_start()) << " in all, with the report) -> " << shown.string() << "/\n";
    if (one_cell)
      std::cout << "  var_e = " << format_number(aggregates[0].at("var_e").mean)
                << ", offset = " << format_number(aggregates[0].at("offset").mean)
                << ", iae = " << format_number(aggregates[0].at("iae").mean) << '\n';
    if (exact_json.contains("check")) {
      const auto& ck = exact_json["check"];
      std::cout << "  exact: " << ck["outside"] << " of " << ck["compared"]
                << " Monte Carlo means outside their 95% interval around the exact expected value (about 5% by chance)\n";
    }
    if (exact_json.contains("boundaries"))
      for (std::size_t i = 0; i < exact_json["boundaries"].size(); ++i) {
        const auto& b = exact_json["boundaries"][i];
        if (i == 3) {
          std::cout << "  exact: … " << exact_json["boundaries"].size() - 3 << " more stability boundaries in summary.json\n";
          break;
        }
        std::cout << "  exact: stability changes along " << b["axis"].get<std::string>() << " " << b["where"].dump()
                  << " at " << (b.contains("boundary") ? b["boundary"].dump() : std::string("(not settable alone)"))
                  << " (stable at " << b["stable"] << ", unstable at " << b["unstable"] << ")\n";
      }
    if (exact_cells > 0)
      std::cout << "  exact: " << exact_cells << " linear cell(s) analysed in " << format_duration(exact_seconds)
                << ", not simulated\n";
    for (const auto& v : verdicts)
      std::cout << "  " << (v.pass ? "PASS " : (v.json.contains("deviation") ? "DEVIATION " : "FAIL ")) << v.json["name"].get<std::string>()
                << ": " << v.detail << '\n';
  }
  RunOutcome outcome{exit_ok, base.name, base.figure, base.caption, shown, pngs, exp, result.failures(), runs};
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
