// `delaylab run` and `delaylab validate`.
//
// run: expand the grid, resolve and validate every cell, check the plots and
// expectations, then run cells × replicates on TBB and write DIR/cells.csv,
// DIR/summary.json, DIR/trace.csv (one-cell experiments), DIR/traces/*.csv
// (the runs plots show), the PNGs and DIR/index.html, as one generation:
// built beside DIR and swapped in at the end (output_generation.hpp). The
// runs' results go, chunk by chunk, into DIR/results.sqlite as they finish
// (grid_execution.hpp), from which --resume continues a killed run.
#include "ci_formats.hpp"
#include "common.hpp"
#include "grid_execution.hpp"
#include "interrupt.hpp"
#include "run_steps.hpp"

#include "atomic_file.hpp"
#include "engine.hpp"
#include "exact.hpp"
#include "exact_cells.hpp"
#include "expect.hpp"
#include "grid.hpp"
#include "human.hpp"
#include "output_generation.hpp"
#include "outputs.hpp"
#include "parallel.hpp"
#include "plots.hpp"
#include "report_library.hpp"
#include "runner.hpp"
#include "utf8.hpp"

#include <delaylab/version.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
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
    // a plugin's folder is the user's, whatever its bytes; JSON holds text (utf8.hpp)
    j.push_back({{"kind", std::string(to_string(s.entry->kind))}, {"name", shown_bytes(s.entry->name)},
                 {"version", shown_bytes(s.entry->version)}, {"file", shown_bytes(s.entry->file.string())}});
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
  const Grid& grid = checked.grid;
  // the plugins the cells use: a choice axis replaces the file's own [predictor] (or other section)
  const auto used = [&](auto plugin_of, const char* kind) {
    std::vector<std::string> names;
    for (const auto& cell : checked.cells) {
      const std::string name = "'" + plugin_of(*cell.experiment).entry->name + "'";
      if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
    }
    std::string text = std::string(kind) + (names.size() > 1 ? "s " : " ");
    for (std::size_t i = 0; i < names.size(); ++i) text += (i ? ", " : "") + names[i];
    return text;
  };
  std::cout << opt.file.string() << ": ok (" << e.name << ": " << grid.cells.size() << " cell(s) × " << e.replicates
            << " replicate(s) of " << e.samples << " samples; "
            << used([](const Experiment& x) -> const PluginSpec& { return x.plant; }, "plant") << ", "
            << used([](const Experiment& x) -> const PluginSpec& { return x.predictor; }, "predictor") << ", "
            << used([](const Experiment& x) -> const PluginSpec& { return x.controller; }, "controller") << ")\n";
  return exit_ok;
}

int command_run(const RunOptions& opt, const CommonOptions& common) {
  RunOptions with_plugins = opt;  // the command that resumes a stopped run names them too
  with_plugins.plugin_path = common.plugin_path;
  check_junit_file(opt.junit);
  const auto started = std::chrono::steady_clock::now();
  CiExperiment ci{{}, {}, opt.file};
  try {
    ci.outcome = run_experiment(with_plugins, load_registry(common));
  } catch (const Error& e) {
    // a refused experiment is a JUnit error, so that the CI's test view shows why nothing ran
    ci.error = e.what();
    ci.outcome.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    write_junit(opt.junit, junit_xml("delaylab run " + opt.file.string(), {ci}));
    throw;
  }
  write_junit(opt.junit, junit_xml("delaylab run " + ci.outcome.name, {ci}));
  return ci.outcome.exit_code;
}

PreparedRun prepare_run(const RunOptions& opt, const PluginRegistry& reg) {
  return prepare_run(load_document(opt), opt, reg);
}

PreparedRun prepare_run(ExperimentDocument document, const RunOptions& opt, const PluginRegistry& reg, bool notes) {
  const auto started = std::chrono::steady_clock::now();
  // everything validate checks (and the exact analysis of every cell), before anything is written
  CheckedExperiment checked = check_document(std::move(document), opt, reg);
  PreparedRun p{std::move(checked.document), std::move(checked.grid), std::move(checked.cells),
                std::move(checked.expectations), std::move(checked.plots), std::move(checked.plotted),
                checked.exact_seconds, {}, 0, 0, 0, 0, 0, true, started};
  const Grid& grid = p.grid;
  std::vector<ResolvedCell>& cells = p.cells;
  const Experiment& base = *cells.front().experiment;
  std::vector<char>& skip = p.skip;
  skip.assign(cells.size(), 0);
  std::size_t& exact_cells = p.exact_cells;
  std::size_t& unstable = p.unstable;
  std::size_t& hidden = p.hidden_unstable;
  std::size_t& not_linear = p.not_linear;
  const auto is_unstable = [&](std::size_t c) {
    const ExactAnalysis& x = *cells[c].exact;
    return x.linear() && !x.stable && !x.outputs_bounded;
  };
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const ExactAnalysis& x = *cells[c].exact;
    skip[c] = checked.analysed[c];
    exact_cells += skip[c] != 0;
    not_linear += !x.linear();
    unstable += is_unstable(c);
    hidden += x.outputs_bounded;
  }
  if (notes && unstable > 0) {
    std::size_t first = 0;
    while (!is_unstable(first)) ++first;
    std::cerr << "delaylab: " << base.name << ": " << unstable << " of " << cells.size()
              << " cell(s) are unstable (exact analysis: a closed-loop pole on or outside the unit circle); the first: cell "
              << first << " " << grid.cells[first].coords.dump() << ", spectral radius "
              << cells[first].exact->spectral_radius
              << (skip[first] ? "" : "; their runs are not averaged") << '\n';
  }
  if (notes && hidden > 0) {
    std::size_t first = 0;
    while (!cells[first].exact->outputs_bounded) ++first;
    std::cerr << "delaylab: " << base.name << ": " << hidden << " of " << cells.size()
              << " cell(s) are not internally stable, but no output sees their modes on or outside the unit circle (spectral radius "
              << cells[first].exact->spectral_radius << ", as the outputs see it "
              << cells[first].exact->observed_spectral_radius << "); the first: cell " << first << " "
              << grid.cells[first].coords.dump() << "; their outputs are bounded and their runs averaged\n";
  }
  if (notes && !opt.quiet && base.method != Experiment::Method::monte_carlo && not_linear > 0) {
    std::size_t first = 0;
    while (cells[first].exact->linear()) ++first;
    std::cerr << "delaylab: " << base.name << ": " << not_linear << " cell(s) are not linear and are simulated only; the first: cell "
              << first << ": " << cells[first].exact->not_linear.front() << '\n';
  }

  const long R = base.replicates;
  // at most cells × replicates, which check_document() bounded by --max-runs; cells analysed exactly run none
  const std::size_t runs = (cells.size() - exact_cells) * static_cast<std::size_t>(R);
  p.runs = runs;
  p.keep_runs = keep_runs(base, std::uint64_t(cells.size()) * std::uint64_t(R));
  return p;
}

RunnerOptions runner_options(const PreparedRun& p, const RunOptions& opt) {
  RunnerOptions ro;
  ro.jobs = opt.jobs;
  ro.lanes = opt.lanes;
  ro.progress = progress_mode(opt.quiet);
  ro.stop = &interrupt_flag();
  std::set<std::pair<std::size_t, long>> wanted(p.plotted.begin(), p.plotted.end());
  if (p.cells.size() == 1) wanted.insert({0, 0});  // DIR/trace.csv
  ro.keep_trace = [wanted = std::move(wanted)](std::size_t c, long r) { return wanted.count({c, r}) > 0; };
  ro.skip_cells = p.skip;
  ro.keep_runs = p.keep_runs;
  return ro;
}

RunOutcome run_experiment(const RunOptions& opt, const PluginRegistry& reg, const std::filesystem::path* into) {
  PreparedRun p = prepare_run(opt, reg);
  const std::vector<ResolvedCell>& cells = p.cells;
  const std::vector<char>& skip = p.skip;
  const Experiment& base = p.base();
  const long R = base.replicates;
  const std::size_t runs = p.runs;
  const bool sharded = !opt.shard.empty();
  const ShardSpec shard = sharded ? parse_shard(opt.shard) : ShardSpec{};
  if (into && (opt.resume || sharded)) throw ConfigError("--resume and --shard are options of run, not of suite");
  throw_if_interrupted();  // before anything on disk is touched
  // The outputs: a generation of the run's own, or a folder in the caller's (suite)
  std::optional<OutputGeneration> generation;
  if (!into) {
    std::filesystem::path target = opt.out;
    if (target.empty())
      target = std::filesystem::path("out") /
               (sharded ? base.name + ".shard-" + std::to_string(shard.index) + "-of-" + std::to_string(shard.count)
                        : base.name);
    generation.emplace(target, (sharded ? "shard " + shard.str() + " of " : "run ") + base.name, opt.resume);
  }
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
    std::set<std::pair<std::size_t, long>> kept(p.plotted.begin(), p.plotted.end());  // traces/*.csv
    if (cells.size() == 1) kept.insert({0, 0});
    const std::size_t written = kept.size() + (cells.size() == 1 ? 1 : 0);  // and trace.csv
    double trace_csv = 0.0;
    if (written > 0) {  // a grid that keeps no trace writes none: nothing to time
      t = clock::now();
      const std::filesystem::path scratch = dir / ".estimate-trace.csv";
      write_trace_csv(probe.trace(), scratch);
      trace_csv = seconds_since(t);
      std::filesystem::remove(scratch);
    }
    const unsigned jobs = opt.jobs ? opt.jobs : std::max(1u, std::thread::hardware_concurrency());
    const std::size_t workers = std::min<std::size_t>(jobs, runs);
    const std::size_t builds = std::min(runs, cells.size() - p.exact_cells + workers - 1);
    const double estimate = (double(runs) * one + double(builds) * std::max(0.0, built_and_run - one)) / double(workers) +
                            double(written) * trace_csv;
    std::cerr << base.name << ": " << cells.size() << " cell(s) × " << R << " replicate(s) = " << runs
              << " run(s) of " << base.samples << " samples; estimated " << format_duration(estimate / double(shard.count))
              << " on " << workers << " thread(s)" << (sharded ? " for shard " + shard.str() : std::string()) << '\n';
  }

  const RunnerOptions ro = runner_options(p, opt);
  std::optional<StoreRequest> store;
  // A run of its own keeps its results in a store as it goes; a grid whose
  // cells are all analysed exactly has no runs to keep (or to resume).
  if (generation && (runs > 0 || sharded)) {
    store.emplace();
    store->generation = &*generation;
    store->shard = shard;
    store->resume = opt.resume;
    store->origin = {opt.file.string(), p.document.source_text(), opt.overrides, opt.reduced, base.to_json()};
    store->resume_command = resume_command(opt.file.string(), opt.overrides, opt.reduced, opt.shard, opt.out.string(),
                                           opt.max_runs, opt.plugin_path);
  }
  GridExecution ran = execute_grid(cells, R, ro, store ? &*store : nullptr);
  if (!ran.result) {  // a shard: its store is its output
    generation->commit();
    outputs_committed();
    if (!opt.quiet)
      std::cout << base.name << ": shard " << shard.str() << ": " << ran.chunks_run + ran.chunks_resumed << " of "
                << ran.chunks_total << " chunk(s) of the grid -> " << shown.string() << "/" << store_file_name
                << "\n  combine the shards with: delaylab merge OUT " << "<each shard's " << store_file_name << ">\n";
    return RunOutcome{exit_ok, base.name, base.figure, base.caption, shown, {}, nlohmann::json::array(), 0, runs, {}};
  }
  throw_if_interrupted();
  RunOutcome outcome = write_run_outputs(p, opt, reg, *ran.result, dir, shown, generation ? &*generation : nullptr);
  free_cells(p.cells, p.grid);
  return outcome;
}

RunOutcome write_run_outputs(const PreparedRun& p, const RunOptions& opt, const PluginRegistry& reg,
                             const GridResult& result, const std::filesystem::path& dir,
                             const std::filesystem::path& shown, OutputGeneration* generation) {
  const ExperimentDocument& doc = p.document;
  const Grid& grid = p.grid;
  const std::vector<ResolvedCell>& cells = p.cells;
  const std::vector<char>& skip = p.skip;
  const std::vector<Expectation>& expectations = p.expectations;
  const std::vector<PlotSpec>& plots = p.plots;
  const Experiment& base = p.base();
  const long R = base.replicates;
  const std::size_t runs = p.runs, exact_cells = p.exact_cells, unstable = p.unstable, hidden = p.hidden_unstable,
                    not_linear = p.not_linear;
  const double exact_seconds = p.exact_seconds;
  const bool one_cell = cells.size() == 1;
  const auto& traces = result.traces;
  for (const auto& [at, t] : traces) {
    write_trace_csv(t, dir / "traces" / ("cell" + std::to_string(at.first) + "_rep" + std::to_string(at.second) + ".csv"));
    if (one_cell && at == std::pair<std::size_t, long>{0, 0}) write_trace_csv(t, dir / trace_file_name);
  }
  auto aggregates = aggregate(result, cells.size());
  merge_exact(aggregates, cells);
  const auto verdicts = evaluate_expectations(expectations, grid, aggregates, cells);

  nlohmann::json summary;
  summary["tool"] = {{"name", "delaylab"}, {"version", version_string}, {"plugin_abi", plugin_abi_version}};
  if (*DELAYLAB_GIT_REVISION) summary["git_revision"] = DELAYLAB_GIT_REVISION;
  summary["experiment"] = base.to_json();
  summary["experiment_file"] = shown_bytes(opt.file.string());  // a file's name is bytes, JSON is text
  summary["overrides"] = opt.overrides;
  summary["seed"] = base.seed;
  summary["replicates"] = R;
  summary["plugins"] = plugins_json(base);
  summary["axes"] = grid.axes;
  nlohmann::json exact_json = {{"method", base.method == Experiment::Method::exact ? "exact"
                                          : base.method == Experiment::Method::both ? "both" : "monte-carlo"},
                               {"analysed_cells", exact_cells}, {"unstable_cells", unstable},
                               {"hidden_unstable_cells", hidden}, {"not_linear_cells", not_linear}};
  if (base.method == Experiment::Method::both) exact_json["check"] = exact_check(aggregates, cells);
  if (unstable > 0 && unstable < cells.size() - not_linear) exact_json["boundaries"] = stability_boundaries(grid, cells, reg);
  summary["exact"] = exact_json;
  // the first cell's means: for a one-cell experiment, *the* metrics
  nlohmann::json metrics = nlohmann::json::object();
  for (const auto& [name, a] : aggregates.front()) metrics[name] = number_or_null(a.mean);
  summary["metrics"] = metrics;
  summary["status"] = {{"runs", runs}, {"failed", result.failures()}};
  summary["keep_runs"] = p.keep_runs;
  summary["failures"] = failures_json(grid, result);
  nlohmann::json exp = nlohmann::json::array();
  std::size_t failed_claims = 0;
  for (const auto& v : verdicts) {
    exp.push_back(v.json);
    failed_claims += !v.pass && !v.json.contains("deviation");
  }
  summary["expectations"] = exp;
  const double samples = double(runs) * double(base.samples);
  // in a file of their own: summary.json is the same for the same results (any --jobs, --lanes, shard split)
  const nlohmann::json timings = {{"seconds", result.seconds},
                                  {"exact_seconds", exact_seconds},
                                  {"runs_per_second", double(runs) / std::max(result.seconds, 1e-9)},
                                  {"samples_per_second", samples / std::max(result.seconds, 1e-9)}};
  write_file_atomically(dir / timings_file_name, timings.dump(2) + '\n');

  reports::ReportInput in{base.name, &doc, &grid, &cells, &result, &aggregates, &plots, &verdicts, &traces,
                          summary, dir, result.seconds};
  // the tables and the pictures at once: they read the same results and write files of their own
  // (summary.json's cells are dumped in parallel, and the worker that drew the plots helps when it is done)
  std::vector<std::string> pngs;
  std::optional<std::string> not_drawn;  // the plots that could not be drawn
  parallel_invoke(
      [&] {
        write_file_atomically(dir / cells_file_name,
                              cells_csv(grid, result, aggregates,
                                        base.method == Experiment::Method::monte_carlo ? std::vector<std::string>{}
                                                                                       : exact_metric_names()));
        std::string text = dump_summary(summary, dumped_cells(grid, result, aggregates, skip, &cells));
        text += '\n';  // in place: the text of a 10 000-cell grid is 20 MB
        write_file_atomically(dir / summary_file_name, text);
      },
      [&] {
        // a plot that cannot be drawn throws: the generation is discarded, the previous one stays
        try {
          pngs = report_library().write_plots(in);
        } catch (const reports::PlotsFailed& e) {
          if (result.failures() == 0) throw;  // finite results that the declaration does not fit (a log axis over 0)
          not_drawn = e.what();
          return;
        }
        report_library().write_index_html(in, pngs);
      });
  if (not_drawn) {
    // check_experiment() took every declaration: what failed runs left is not finite enough to draw,
    // and the failed runs are the cause (exit 1), not the input
    std::cerr << "delaylab: " << base.name << ": " << *not_drawn << "\ndelaylab: " << base.name << ": " << result.failures() << " of " << runs
              << " run(s) failed, so the plots above could not be drawn; the first: "
              << summary["failures"][0]["message"].get<std::string>() << " (cell " << summary["failures"][0]["cell"]
              << " " << summary["failures"][0]["axes"].dump() << "); the output folder is as it was\n";
    RunOutcome failed{exit_run_failed, base.name, base.figure, base.caption, shown, {}, exp, result.failures(), runs, {}};
    failed.first_failure = summary["failures"][0]["message"].get<std::string>() + " (cell " +
                           summary["failures"][0]["cell"].dump() + " " + summary["failures"][0]["axes"].dump() +
                           "); the plots could not be drawn, so no report was written";
    return failed;
  }
  RunOutcome outcome{exit_ok, base.name, base.figure, base.caption, shown, pngs, exp, result.failures(), runs, {}};
  outcome.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - p.started).count();
  if (result.failures() > 0)
    outcome.first_failure = summary["failures"][0]["message"].get<std::string>() + " (cell " +
                            summary["failures"][0]["cell"].dump() + " " + summary["failures"][0]["axes"].dump() + ")";
  write_file_atomically(dir / "summary.md", run_summary_markdown({outcome, {}, opt.file}));  // beside index.html
  throw_if_interrupted();
  if (generation) {
    generation->commit();
    outputs_committed();
  }

  std::vector<std::string> boundary_lines;
  if (exact_json.contains("boundaries"))
    for (std::size_t i = 0; i < exact_json["boundaries"].size(); ++i) {
      const auto& b = exact_json["boundaries"][i];
      if (i == 3) {
        boundary_lines.push_back("exact: … " + std::to_string(exact_json["boundaries"].size() - 3) +
                                 " more stability boundaries in summary.json");
        break;
      }
      boundary_lines.push_back(
          "exact: stability changes along " + b["axis"].get<std::string>() + " " + b["where"].dump() + " at " +
          (b.contains("boundary") ? b["boundary"].dump() : std::string("(not settable alone)")) +
          (b.contains("spectral_radius_at_boundary") ? ", spectral radius there " + b["spectral_radius_at_boundary"].dump()
                                                     : std::string()) +
          " (stable at " + b["stable"].dump() + ", unstable at " + b["unstable"].dump() + ")");
    }
  if (!opt.quiet) {
    const double in_all = std::chrono::duration<double>(std::chrono::steady_clock::now() - p.started).count();
    std::cout << base.name << ": " << runs << " run(s) in " << format_duration(result.seconds) << " ("
              << format_duration(in_all) << " in all, with the report) -> " << shown.string() << "/\n";
    if (one_cell)
      std::cout << "  var_e = " << format_number(aggregates[0].at("var_e").mean)
                << ", offset = " << format_number(aggregates[0].at("offset").mean)
                << ", iae = " << format_number(aggregates[0].at("iae").mean) << '\n';
    if (exact_json.contains("check")) {
      const auto& ck = exact_json["check"];
      // what was tested, and what a correct realization gives (exact_check(), exact.hpp)
      std::cout << "  exact: " << ck["flagged"] << " of " << ck["compared"]
                << " Monte Carlo means differ from their exact expected value by Holm's test at a family-wise 5% "
                   "(a correct realization flags none, in 95% of grids or more, however its cells' noises depend on "
                   "each other; "
                << ck["outside_own_interval"] << " lie outside their own 95% interval)\n";
    }
    for (const std::string& line : boundary_lines) std::cout << "  " << line << '\n';
    if (exact_cells > 0)
      std::cout << "  exact: " << exact_cells << " linear cell(s) analysed in " << format_duration(exact_seconds)
                << ", not simulated\n";
    for (const auto& v : verdicts)
      std::cout << "  " << (v.pass ? "PASS " : (v.json.contains("deviation") ? "DEVIATION " : "FAIL ")) << v.json["name"].get<std::string>()
                << ": " << v.detail << '\n';
  }
  outcome.boundary_lines = boundary_lines;
  if (result.failures() > 0) {
    std::cerr << "delaylab: " << base.name << ": " << result.failures() << " of " << runs << " run(s) failed; the first: "
              << summary["failures"][0]["message"].get<std::string>() << " (cell " << summary["failures"][0]["cell"]
              << " " << summary["failures"][0]["axes"].dump() << ")\n";
    outcome.exit_code = exit_run_failed;
  } else if (failed_claims > 0) {
    std::cerr << "delaylab: " << base.name << ": " << failed_claims << " expectation(s) failed\n";
    outcome.exit_code = exit_expectation_failed;
  }
  return outcome;
}

}  // namespace delaylab::cli
