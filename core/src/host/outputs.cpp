#include "outputs.hpp"

#include "csv.hpp"

#include <cmath>
#include <cstdio>

namespace delaylab {

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

namespace {
std::string num(double v) {
  if (!std::isfinite(v)) return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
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
  for (const RunRecord& r : result.runs) {
    if (r.status.code == RunStatus::Code::not_run && r.replicate > 0) continue;  // one row for the cell
    fields = {std::to_string(r.cell), std::to_string(r.replicate)};
    axes_of(r.cell);
    fields.insert(fields.end(), {std::to_string(r.key), status_name(r.status.code)});
    for (std::size_t m = 0; m < Metrics::count; ++m)
      fields.push_back(r.status.code == RunStatus::Code::not_run ? std::string() : num(r.metrics[m]));
    cell_columns(r.cell);
    out += csv_line(fields);
  }
  return out;
}

nlohmann::json cells_json(const Grid& grid, const GridResult& result,
                          const std::vector<std::map<std::string, Aggregate>>& aggregates) {
  nlohmann::json out = nlohmann::json::array();
  const auto totals = result.cell_totals(grid.cells.size());
  for (const auto& c : grid.cells) {
    nlohmann::json metrics = nlohmann::json::object();
    for (const auto& [name, a] : aggregates[c.index])
      metrics[name] = {{"mean", number_or_null(a.mean)}, {"std", number_or_null(a.std)},
                       {"ci95", number_or_null(a.ci95)}, {"n", a.n}};
    out.push_back({{"index", c.index}, {"axes", c.coords}, {"metrics", metrics}, {"runs", result.replicates},
                   {"failed", totals[c.index].failed}});
  }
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
                     {"message", r.status.message}});
  return out;
}

}  // namespace delaylab
