#include "common.hpp"

#include "exact.hpp"
#include "exact_cells.hpp"
#include "report_library.hpp"
#include "sizes.hpp"
#include "tune.hpp"

#include <delaylab/limits.hpp>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <thread>

namespace delaylab::cli {

PluginRegistry load_registry(const CommonOptions& common) {
  PluginRegistry reg = PluginRegistry::discover(PluginRegistry::search_path(common.plugin_path));
  for (const auto& w : reg.warnings()) std::cerr << "delaylab: warning: " << w << '\n';
  return reg;
}

ExperimentDocument load_document(const RunOptions& opt) {
  ExperimentDocument doc = ExperimentDocument::parse_file(opt.file);
  for (const auto& s : opt.overrides) doc.set(s);
  return doc;
}

namespace {

// What the run would hold in memory at its peak, by what holds it.
struct Footprint {
  std::optional<std::uint64_t> setpoints = 0;  // y*(t) of every cell: T + d + 2 doubles each
  std::optional<std::uint64_t> results = 0;    // a record per run
  std::optional<std::uint64_t> workers = 0;    // each worker thread's trace of a run
  std::optional<std::uint64_t> kept = 0;       // the traces plots and trace.csv keep, twice while written
  std::optional<std::uint64_t> total() const { return checked_add(checked_add(setpoints, results), checked_add(workers, kept)); }
};

void check_memory(const RunOptions& opt, const Footprint& f) {
  const std::uint64_t have = physical_memory_bytes();
  const auto need = f.total();
  if (need && (have == 0 || *need <= have)) return;
  throw ConfigError(opt.file.string() + ": the run would need about " + format_bytes(need) + " of memory (set points " +
                    format_bytes(f.setpoints) + ", results " + format_bytes(f.results) + ", worker traces " +
                    format_bytes(f.workers) + ", kept traces " + format_bytes(f.kept) + "), more than this machine's " +
                    format_bytes(have) +
                    "; use fewer samples (experiment.samples), cells or replicates, fewer --jobs, or fewer traces "
                    "in plots");
}

std::optional<std::uint64_t> doubles(std::optional<std::uint64_t> n) { return checked_mul(n, sizeof(double)); }

}  // namespace

CheckedExperiment check_experiment(const RunOptions& opt, const PluginRegistry& reg) {
  return check_document(load_document(opt), opt, reg);
}

CheckedExperiment check_document(ExperimentDocument doc, const RunOptions& opt, const PluginRegistry& reg) {
  if (opt.reduced) doc.apply_reduced();

  // The grid's size from its axes, before any cell is built. A replicates
  // value resolve() will refuse counts as 1 here.
  const auto declared = doc.integer_at("experiment.replicates");
  const std::uint64_t R = declared && *declared >= 1 && *declared <= max_replicates ? std::uint64_t(*declared) : 1;
  const auto cell_count = count_cells(doc);
  const auto runs = checked_mul(cell_count, R);
  if (!runs || *runs > static_cast<std::uint64_t>(opt.max_runs)) {
    const std::string cells = cell_count ? std::to_string(*cell_count) : "more than 2^64";
    const std::string total = runs ? std::to_string(*runs) : "more than 2^64";
    throw ConfigError(opt.file.string() + ": the grid has " + cells + " cells × " + std::to_string(R) + " replicates = " +
                      total + " runs, more than --max-runs " + std::to_string(opt.max_runs) +
                      (runs ? "; pass --max-runs " + total + " to run it anyway" : ""));
  }

  CheckedExperiment out{std::move(doc), {}, {}, {}, {}, {}, {}, 0, 0.0};
  out.grid = expand_grid(out.document);
  out.document.check_replaced_sections(reg);

  // Memory, before resolving allocates each cell's set point (and the grid its results).
  Footprint f;
  std::uint64_t longest = 1;
  for (const auto& c : out.grid.cells) {
    const std::uint64_t T = std::clamp<std::int64_t>(c.integer_at("experiment.samples").value_or(1), 1, max_samples);
    longest = std::max(longest, T);
    f.setpoints = checked_add(f.setpoints, doubles(T + max_delay + 2));
  }
  f.results = checked_mul(runs, sizeof(RunRecord));
  check_memory(opt, f);

  out.cells = resolve_cells(out.grid, reg, false);
  // the count from the axes is the grid's size; the product with what resolve() read is the one the runner makes
  const auto made = checked_mul(out.cells.size(), static_cast<std::uint64_t>(out.base().replicates));
  if (!made || *made != *runs)
    throw Error("internal: the grid has " + std::to_string(out.cells.size()) + " cells × " +
                std::to_string(out.base().replicates) + " replicates, counted " + std::to_string(*runs) + " runs");
  out.runs = static_cast<std::size_t>(*made);
  const auto exact_t0 = std::chrono::steady_clock::now();
  analyze_cells(out.cells, opt.jobs);
  out.exact_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - exact_t0).count();
  out.expectations = parse_expectations(out.document, out.grid);
  check_analysis_expectations(out.expectations, out.grid, out.cells);
  out.plots = parse_plots(out.document);
  (void)parse_tune(out.document);  // [tune] is `delaylab tune`'s, but a mistake in it is one of the file's
  // every first run draws a picture: one cell and no [[plot]] gets the response figure
  if (out.plots.empty() && out.cells.size() == 1) out.plots.push_back(default_response_plot(*out.cells.front().experiment));
  out.plotted = report_library().check_plots(out.plots, out.grid, out.cells);
  out.analysed.assign(out.cells.size(), 0);  // these need no engine
  for (std::size_t c = 0; c < out.cells.size(); ++c) out.analysed[c] = exact_only(out.cells[c]);
  for (const auto& [c, rep] : out.plotted) out.analysed[c] = 0;
  build_engines(out.cells, out.analysed);

  // Memory again, now that the traces' columns and the kept traces are known.
  std::uint64_t columns = 1;
  for (const auto& c : out.cells) columns = std::max<std::uint64_t>(columns, c.experiment->signals.size());
  const unsigned jobs = opt.jobs ? opt.jobs : std::max(1u, std::thread::hardware_concurrency());
  const auto trace = doubles(checked_mul(columns, longest));
  f.workers = checked_mul(jobs, trace);
  f.kept = checked_mul(checked_mul(out.plotted.size() + 1, trace), 2);
  check_memory(opt, f);
  return out;
}

}  // namespace delaylab::cli
