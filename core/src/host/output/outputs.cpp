#include "outputs.hpp"
#include "output_generation.hpp"
#include "parallel.hpp"
#include "result_store.hpp"

#include "csv.hpp"
#include "exact.hpp"
#include "utf8.hpp"

#include <delaylab/errors.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>

namespace delaylab {

namespace {
// Ten significant digits, as printf's "%.10g" writes them: std::to_chars with
// a precision is specified to give printf's text, at a fraction of its cost
// (cells.csv holds a number per run and metric: 30 000 of them for Fig. 4).
void append_num(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
    return;
  }
  char buf[32];
  const auto end = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 10).ptr;
  out.append(buf, end);
}
std::string num(double v) {
  std::string out;
  append_num(out, v);
  return out;
}
std::string coord(const nlohmann::json& j) {
  if (j.is_null()) return "";
  if (j.is_string()) return j.get<std::string>();
  if (j.is_number()) return num(j.get<double>());
  return j.dump();
}
const char* status_name(RunStatus::Code c) {
  switch (c) {
    case RunStatus::Code::ok: return "ok";
    case RunStatus::Code::non_finite: return "non_finite";
    case RunStatus::Code::diverged: return "diverged";
    case RunStatus::Code::not_run: return "exact";
    case RunStatus::Code::failed: return "failed";
  }
  return "?";
}
}  // namespace

std::string cells_csv(const Grid& grid, const GridResult& result,
                      const std::vector<std::map<std::string, Aggregate>>& aggregates,
                      const std::vector<std::string>& cell_metrics) {
  const bool per_cell = result.runs.empty() && !result.totals.empty();  // without keep_runs
  std::vector<std::string> fields = {"cell"};
  if (!per_cell) fields.push_back("replicate");
  fields.insert(fields.end(), grid.axes.begin(), grid.axes.end());
  if (per_cell) {
    fields.insert(fields.end(), {"runs", "failed"});
    for (const auto& m : metric_names()) fields.insert(fields.end(), {m, m + "_std", m + "_ci95", m + "_n"});
  } else {
    fields.insert(fields.end(), {"seed", "status"});
    fields.insert(fields.end(), metric_names().begin(), metric_names().end());
  }
  fields.insert(fields.end(), cell_metrics.begin(), cell_metrics.end());
  std::string out = csv_line(fields);
  const auto axes_of = [&](std::size_t cell) {
    const auto& coords = grid.cells[cell].coords;
    for (const auto& a : grid.axes) fields.push_back(coords.contains(a) ? coord(coords[a]) : std::string());
  };
  const auto cell_columns = [&](std::size_t cell) {
    for (const auto& m : cell_metrics) {
      const Aggregate* a = nullptr;
      if (cell < aggregates.size())
        if (const auto it = aggregates[cell].find(m); it != aggregates[cell].end() && it->second.n > 0) a = &it->second;
      fields.push_back(a ? num(a->mean) : std::string());
    }
  };
  if (per_cell) {
    for (std::size_t c = 0; c < grid.cells.size(); ++c) {
      const auto& t = result.totals[c];
      fields = {std::to_string(c)};
      axes_of(c);
      fields.insert(fields.end(), {std::to_string(t.runs), std::to_string(t.failed)});
      for (const auto& m : metric_names()) {
        const Aggregate& a = aggregates[c].at(m);
        fields.insert(fields.end(), {a.n ? num(a.mean) : std::string(), a.n > 1 ? num(a.std) : std::string(),
                                     a.n > 1 ? num(a.ci95) : std::string(), std::to_string(a.n)});
      }
      cell_columns(c);
      out += csv_line(fields);
    }
    return out;
  }
  // A row per run: what it repeats of its cell (the axes' coordinates, the
  // cell's own metrics) is formatted once a cell, the rest straight into
  // `out`; the same text as csv_line(fields) gives (numbers, statuses and
  // seeds need no quotes).
  std::vector<std::string> repeated_before(grid.cells.size()), repeated_after(grid.cells.size());
  std::vector<char> formatted(grid.cells.size(), 0);
  const auto join = [](const std::vector<std::string>& f) {
    std::string text;
    for (const auto& x : f) text += ',', append_csv_field(text, x);
    return text;
  };
  for (const RunRecord& r : result.runs) {
    if (r.status.code == RunStatus::Code::not_run && r.replicate > 0) continue;  // one row for the cell
    if (!formatted[r.cell]) {
      fields.clear();
      axes_of(r.cell);
      repeated_before[r.cell] = join(fields);
      fields.clear();
      cell_columns(r.cell);
      repeated_after[r.cell] = join(fields);
      formatted[r.cell] = 1;
    }
    out += std::to_string(r.cell);
    out += ',';
    out += std::to_string(r.replicate);
    out += repeated_before[r.cell];
    out += ',';
    out += std::to_string(r.key);
    out += ',';
    out += status_name(r.status.code);
    for (std::size_t m = 0; m < Metrics::count; ++m) {
      out += ',';
      if (r.status.code != RunStatus::Code::not_run) append_num(out, r.metrics[m]);
    }
    out += repeated_after[r.cell];
    out += '\n';
  }
  return out;
}

namespace {

// One entry of summary.json's "cells" (outputs.hpp, cells_json).
nlohmann::json cell_entry(const Grid& grid, const GridResult& result,
                          const std::vector<std::map<std::string, Aggregate>>& aggregates,
                          const std::vector<char>& analysed, const std::vector<ResolvedCell>* cells,
                          const std::vector<GridAccumulator::CellTotal>& totals, std::size_t i) {
  const GridCell& c = grid.cells[i];
  const bool not_simulated = c.index < analysed.size() && analysed[c.index] != 0;
  nlohmann::json metrics = nlohmann::json::object();
  for (const auto& [name, a] : aggregates[c.index])
    if (!not_simulated || a.n > 0) {
      // member by member: an initializer list builds each pair as an array first, and this runs for every cell
      nlohmann::json& m = metrics[name];
      m["mean"] = number_or_null(a.mean);
      m["std"] = number_or_null(a.std);
      m["ci95"] = number_or_null(a.ci95);
      m["n"] = a.n;
    }
  nlohmann::json e;
  e["index"] = c.index;
  e["axes"] = c.coords;
  e["metrics"] = std::move(metrics);
  e["runs"] = not_simulated ? 0 : result.replicates;
  e["failed"] = totals[c.index].failed;
  if (cells && (*cells)[c.index].exact) {
    const ExactAnalysis& x = *(*cells)[c.index].exact;
    nlohmann::json ex = {{"linear", x.linear()}, {"analysed_instead_of_simulated", not_simulated}};
    if (!x.linear()) ex["not_linear"] = x.not_linear;
    else ex["stable"] = x.stable, ex["spectral_radius"] = x.spectral_radius;
    if (x.outputs_bounded) ex["outputs_bounded"] = true, ex["observed_spectral_radius"] = x.observed_spectral_radius;
    e["exact"] = std::move(ex);
  }
  return e;
}

// An element of a top-level member's array as dump(2) writes it: one level (2) deeper.
std::string dumped_entry(const nlohmann::json& entry) {
  const std::string one = entry.dump(2);
  std::string out;
  out.reserve(one.size() + one.size() / 4);
  for (std::size_t from = 0; from < one.size();) {  // line by line
    const std::size_t end = std::min(one.find('\n', from), one.size() - 1) + 1;
    out += "    ";
    out.append(one, from, end - from);
    from = end;
  }
  return out;
}

}  // namespace

nlohmann::json cells_json(const Grid& grid, const GridResult& result,
                          const std::vector<std::map<std::string, Aggregate>>& aggregates,
                          const std::vector<char>& analysed, const std::vector<ResolvedCell>* cells) {
  const auto totals = result.cell_totals(grid.cells.size());
  nlohmann::json out = nlohmann::json::array();
  auto& entries = out.get_ref<nlohmann::json::array_t&>();
  entries.resize(grid.cells.size());
  parallel_for_each(std::size_t{0}, grid.cells.size(),
                    [&](std::size_t i) { entries[i] = cell_entry(grid, result, aggregates, analysed, cells, totals, i); });
  return out;
}

std::vector<std::string> dumped_cells(const Grid& grid, const GridResult& result,
                                      const std::vector<std::map<std::string, Aggregate>>& aggregates,
                                      const std::vector<char>& analysed, const std::vector<ResolvedCell>* cells) {
  const auto totals = result.cell_totals(grid.cells.size());
  std::vector<std::string> parts(grid.cells.size());
  parallel_for_each(std::size_t{0}, grid.cells.size(), [&](std::size_t i) {
    parts[i] = dumped_entry(cell_entry(grid, result, aggregates, analysed, cells, totals, i));
  });
  return parts;
}

std::string dump_summary(nlohmann::json summary, nlohmann::json& cells) {
  if (!cells.is_array() || cells.empty()) {
    summary["cells"] = std::move(cells);
    cells = nlohmann::json::array();
    return summary.dump(2);
  }
  auto& entries = cells.get_ref<nlohmann::json::array_t&>();
  std::vector<std::string> parts(entries.size());
  parallel_for_each(std::size_t{0}, entries.size(), [&](std::size_t i) {
    parts[i] = dumped_entry(entries[i]);
    entries[i] = nullptr;  // freed here, in parallel, not by one thread at the end
  });
  cells = nlohmann::json::array();
  return dump_summary(std::move(summary), parts);
}

std::string dump_summary(nlohmann::json summary, const std::vector<std::string>& cells) {
  if (cells.empty()) {
    summary["cells"] = nlohmann::json::array();
    return summary.dump(2);
  }
  // A string no value of ours contains: the control character is dumped escaped.
  const std::string mark = R"(\u0001delaylab cells\u0001)";
  summary["cells"] = "\x01" "delaylab cells" "\x01";
  const std::string text = summary.dump(2);
  const std::string member = "\n  \"cells\": \"" + mark + "\"";  // the top-level member, not a user's string
  std::size_t at = text.find(member);
  if (at == std::string::npos) throw Error("internal: summary.json's cells could not be placed");
  at += member.size() - mark.size() - 2;  // at its value
  std::size_t size = text.size();
  for (const auto& p : cells) size += p.size() + 2;
  std::string out;
  out.reserve(size + 16);
  out.append(text, 0, at);
  out += "[\n";
  for (std::size_t i = 0; i < cells.size(); ++i) {
    out += cells[i];
    out += i + 1 < cells.size() ? ",\n" : "\n";
  }
  out += "  ]";
  out.append(text, at + mark.size() + 2, std::string::npos);
  return out;
}

nlohmann::json failures_json(const Grid& grid, const GridResult& result) {
  nlohmann::json out = nlohmann::json::array();
  for (const RunRecord& r : result.failed_runs())
      out.push_back({{"cell", r.cell},
                     {"axes", grid.cells[r.cell].coords},
                     {"replicate", r.replicate},
                     {"status", status_name(r.status.code)},
                     {"sample", r.status.sample},
                     {"message", shown_bytes(r.status.message)}});  // a plugin's what(): bytes
  return out;
}

const std::vector<OutputFile>& run_output_files() {
  static const std::vector<OutputFile> files = {
      {summary_file_name,
       "the resolved experiment (every parameter, defaults too), plugin versions, per-cell mean, standard deviation "
       "and 95% CI of every metric, the exact analysis, the claims with their values, failures. The same "
       "experiment, `--set` and build give the same file, byte for byte, whatever `--jobs`, `--lanes` or shards"},
      {timings_file_name,
       "how long the run took: the grid's seconds, the exact analysis's, runs and samples per second. With the "
       "store and index.html's line on the runs' time, what differs from one run of the same experiment to the next"},
      {cells_file_name, "one row per cell × replicate: coordinates, seed, status, metrics"},
      {trace_file_name, "a one-cell experiment's first run, one row per sample"},
      {"traces/cellC_repR.csv", "every run a plot draws"},
      {"<plot>.png", "each `[[plot]]`; `response.png` for a one-cell experiment without plots"},
      {"<plot>.csv", "the data behind each plot"},
      {"index.html",
       "the report: claims, plots, the metrics table, the exact analysis, provenance, the experiment file; it works "
       "opened from disk"},
      {"summary.md",
       "status, claims and figures in Markdown, for a CI job's summary ([ci.md](ci.md#summarymd)); a suite's front "
       "page has one too"},
      {store_file_name,
       "the result store (SQLite): every chunk of runs as it finished, what `--resume` continues from and "
       "`delaylab merge` combines ([cluster.md](cluster.md))"},
      {output_marker, "the marker that says delaylab wrote the folder, with the list of its files (below)"}};
  return files;
}

}  // namespace delaylab
