// The machine-readable outputs of a run: DIR/cells.csv and the summary.json
// object (both written atomically by the caller).
#pragma once

#include "json_number.hpp"
#include "runner.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace delaylab {

// One row per cell × replicate: cell, replicate, axis values, seed (the run's
// key), status, metrics; RFC 4180 (csv.hpp). One row per cell × replicate
// (one row for a cell analysed instead of simulated, status "exact").
// Without the runs' records (keep_runs off), one row per cell: cell, axis
// values, runs, failed, and each metric's mean, std, ci95 and n. Then the
// per-cell `cell_metrics` of `aggregates` (the exact metrics) as further
// columns. Byte-identical for any --jobs.
std::string cells_csv(const Grid& grid, const GridResult& result,
                      const std::vector<std::map<std::string, Aggregate>>& aggregates = {},
                      const std::vector<std::string>& cell_metrics = {});

// Per-cell aggregates: [{index, axes, metrics: {name: {mean, std, ci95, n}}, runs, failed}],
// built in parallel. A cell analysed instead of simulated (`analysed[c]`
// non-zero) ran no runs (runs: 0) and lists only the metrics that have a
// value, the exact ones: its Monte Carlo metrics do not exist, and a
// 10 000-cell exact grid would otherwise write 45 MB of nulls. With `cells`,
// each entry also says what the exact analysis found: exact: {linear,
// analysed_instead_of_simulated, stable, spectral_radius, not_linear, …}.
nlohmann::json cells_json(const Grid& grid, const GridResult& result,
                          const std::vector<std::map<std::string, Aggregate>>& aggregates,
                          const std::vector<char>& analysed = {}, const std::vector<ResolvedCell>* cells = nullptr);

// cells_json's entries, each already dumped as dump_summary() places it:
// built, dumped and freed one cell at a time, in parallel, so that the JSON
// tree of a large grid's cells (ten times its text) never exists whole.
std::vector<std::string> dumped_cells(const Grid& grid, const GridResult& result,
                                      const std::vector<std::map<std::string, Aggregate>>& aggregates,
                                      const std::vector<char>& analysed = {},
                                      const std::vector<ResolvedCell>* cells = nullptr);

// summary.dump(2) with `cells` (an array) as its member "cells": the same
// bytes as putting them in and dumping the whole, but each cell is dumped
// and freed in parallel (the cells are most of a large grid's summary).
// `cells` is left empty.
std::string dump_summary(nlohmann::json summary, nlohmann::json& cells);
// The same with the cells as dumped_cells() gives them.
std::string dump_summary(nlohmann::json summary, const std::vector<std::string>& cells);

// Failed runs with their coordinates and messages (without keep_runs, the first of each cell).
nlohmann::json failures_json(const Grid& grid, const GridResult& result);

// Every file `delaylab run` writes into its output folder, as the
// command-line reference lists them (`delaylab describe --docs output-files`
// generates that table; a test checks that a run's folder holds nothing
// else). In `pattern`, <plot>, C and R stand for a plot's name, a cell and a
// replicate.
struct OutputFile {
  const char* pattern;
  const char* what;
};
const std::vector<OutputFile>& run_output_files();
inline constexpr const char* summary_file_name = "summary.json";
inline constexpr const char* cells_file_name = "cells.csv";
// the run's wall times: kept out of summary.json, so that the same results
// give the same summary.json, byte for byte (docs/command-line.md)
inline constexpr const char* timings_file_name = "timings.json";
inline constexpr const char* trace_file_name = "trace.csv";

}  // namespace delaylab
