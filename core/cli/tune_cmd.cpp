// `delaylab tune EXP.toml`: the experiment's [tune] section (docs/tuning.md)
// on every cell of its grid, each on its own and in parallel; prints each
// optimum (the knobs, the criterion, every constrained metric and whether
// its constraint is active, the knobs the box's bounds decide) and writes
// out/NAME/: tune.json, tuned.toml (a grid: tuned/cell-N.toml), the figures
// (the criterion along the search, the trade-off curve) and index.html.
// Exit 0 when every cell has an optimum, 4 when a cell has none that meets
// its constraints (each such cell says which constraint and the best value
// reached), 2 for bad input.
#include "common.hpp"
#include "interrupt.hpp"

#include "atomic_file.hpp"
#include "output_generation.hpp"
#include "parallel.hpp"
#include "report_library.hpp"
#include "tune.hpp"

#include <delaylab/errors.hpp>

#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>

namespace delaylab::cli {

namespace {

std::string num(double v) {
  if (std::isnan(v)) return "none";
  if (std::isinf(v)) return v > 0 ? "∞" : "−∞";
  char b[40];
  std::snprintf(b, sizeof b, "%.8g", v);
  return b;
}

// Every knob is a parameter of at least one cell, and every cell varies one.
void check_knobs(const TuneSpec& spec, const Grid& grid, const std::vector<ResolvedCell>& cells) {
  for (const auto& k : spec.knobs) {
    const PluginSpec* lacking = nullptr;
    bool applies = false;
    bool selected = false;
    for (const auto& c : cells) {
      if (!tune_knob_selects(k, c.cell->coords)) continue;
      selected = true;
      const PluginSpec* p = tune_knob_applies(*c.experiment, k.path);
      applies = applies || p == nullptr;
      if (p && !lacking) lacking = p;
    }
    if (!selected)
      throw ConfigError(k.at + ": tune.vary \"" + k.path + "\": where = " + k.where.dump() +
                        " matches no cell of the grid (its axes: " + [&] {
                          std::string a;
                          for (const auto& x : grid.axes) a += (a.empty() ? "" : ", ") + x;
                          return a.empty() ? std::string("none") : a;
                        }() + ")");
    if (applies || !lacking) continue;
    const std::string key = k.path.substr(k.path.rfind('.') + 1);
    std::vector<std::string> names;
    std::string list;
    for (const auto& d : lacking->entry->params) {
      names.push_back(d.name);
      list += (list.empty() ? "" : ", ") + d.name;
    }
    const std::string near = did_you_mean(key, names);
    throw ConfigError(k.at + ": tune.vary \"" + k.path + "\": " + who(*lacking) + (cells.size() > 1 ? " (in every cell)" : "") +
                      " has no parameter '" + key + "'" + (near.empty() ? "" : "; did you mean '" + near + "'?") +
                      " (its parameters: " + list + ")");
  }
  for (std::size_t c = 0; c < cells.size(); ++c) {
    bool any = false;
    for (const auto& k : spec.knobs)
      any = any || (tune_knob_selects(k, grid.cells[c].coords) && tune_knob_applies(*cells[c].experiment, k.path) == nullptr);
    if (!any)
      throw ConfigError(spec.at + ": tune.vary: grid cell " + std::to_string(c) + " " + grid.cells[c].coords.dump() +
                        " has none of the knobs (" + who(cells[c].experiment->predictor) + ", " +
                        who(cells[c].experiment->controller) + "); add one of its parameters to tune.vary");
  }
}

void print_result(const TuneSpec& spec, const TuneResult& r, std::size_t cells, const std::string& name) {
  std::string head = name;
  if (cells > 1) head += ", cell " + std::to_string(r.cell) + " " + r.coords.dump();
  std::string under;
  for (const auto& c : spec.constraints) under += (under.empty() ? "" : ", ") + c.text;
  std::cout << head << ": minimised " << spec.minimize << " subject to "
            << (under.empty() ? std::string("a stable loop") : under + " and a stable loop") << '\n';
  if (!r.feasible) {
    std::cout << "  INFEASIBLE: " << r.infeasible << '\n';
    std::cout << "  least violating candidate:\n";
  }
  for (std::size_t i = 0; i < r.knobs.size(); ++i) {
    const TuneKnob& k = spec.knobs[r.knobs[i]];
    std::printf("  %-26s = %-14s in [%s, %s]%s%s\n", k.path.c_str(), num(r.best.values[i]).c_str(),
                num(k.min).c_str(), num(k.max).c_str(), k.log ? " (log)" : "",
                !r.feasible || r.at_bound[i] == 0 ? ""
                : r.at_bound[i] < 0 ? "  AT ITS LOWER BOUND: the bound decides, not an interior optimum"
                                    : "  AT ITS UPPER BOUND: the bound decides, not an interior optimum");
  }
  std::printf("  %-26s = %-14s (criterion%s)\n", spec.minimize.c_str(), num(r.best.criterion).c_str(),
              std::isfinite(r.best.criterion_ci95) ? (", ± " + num(r.best.criterion_ci95) + " (95%) over the replicates").c_str() : "");
  if (!r.fresh_criteria.empty()) {
    std::string fresh;
    for (double v : r.fresh_criteria) fresh += (fresh.empty() ? "" : ", ") + num(v);
    std::printf("  %-26s   with fresh seeds: %s\n", "", fresh.c_str());
  }
  for (std::size_t c = 0; c < spec.constraints.size(); ++c) {
    const double v = c < r.best.constrained.size() ? r.best.constrained[c] : std::nan("");
    const bool met = r.best.stable && (spec.constraints[c].upper ? v <= spec.constraints[c].bound : v >= spec.constraints[c].bound);
    std::printf("  %-26s = %-14s %s%s\n", spec.constraints[c].metric.c_str(), num(v).c_str(),
                (spec.constraints[c].text + (met ? " met" : " NOT MET")).c_str(),
                r.feasible && r.active[c] ? ", ACTIVE (the optimum lies on this bound)" : "");
  }
  std::size_t local = r.history.size() - r.grid_evaluations;
  std::printf("  %zu candidates: %zu on the starting grid, %zu in %zu local search(es) (COBYLA):", r.history.size(),
              r.grid_evaluations, local, r.searches.size());
  for (std::size_t s = 0; s < r.searches.size(); ++s) std::printf("%s %s", s ? ";" : "", r.searches[s].c_str());
  std::printf("\n");
  if (!r.pareto.empty()) {
    std::printf("  trade-off: best %s for each bound on %s\n", spec.minimize.c_str(), spec.pareto.c_str());
    for (const auto& p : r.pareto)
      std::printf("    %s %s %-10s %s\n", spec.pareto.c_str(), "≤", num(p.bound).c_str(),
                  p.feasible ? num(p.best.criterion).c_str() : "infeasible");
  }
}

reports::LineFigure search_figure(const TuneSpec& spec, const TuneResult& r, const std::string& title) {
  reports::LineFigure f;
  f.name = "search";
  f.title = title;
  f.x_label = "candidate (in the order evaluated)";
  f.y_label = spec.minimize;
  reports::LineFigure::Line all{"feasible candidates", {}, {}, true, false}, best{"best so far", {}, {}, false, true},
      other{"stable, constraints not met", {}, {}, true, false};
  double so_far = std::numeric_limits<double>::infinity();
  bool positive = true;
  for (std::size_t h = 0; h < r.history.size(); ++h) {
    const auto& e = r.history[h];
    const bool ok = e.feasible() && std::isfinite(e.criterion);
    all.x.push_back(double(h));
    all.y.push_back(ok ? e.criterion : std::nan(""));
    other.x.push_back(double(h));
    other.y.push_back(!ok && e.stable && std::isfinite(e.criterion) ? e.criterion : std::nan(""));
    if (!ok && e.stable && std::isfinite(e.criterion)) positive = positive && e.criterion > 0;
    if (ok) so_far = std::min(so_far, e.criterion);
    best.x.push_back(double(h));
    best.y.push_back(std::isfinite(so_far) ? so_far : std::nan(""));
    if (ok) positive = positive && e.criterion > 0;
  }
  // a line with no finite point is left out (a figure needs one)
  auto some = [](const reports::LineFigure::Line& l) {
    return std::any_of(l.y.begin(), l.y.end(), [](double v) { return std::isfinite(v); });
  };
  for (auto* l : {&all, &other, &best})
    if (some(*l)) f.lines.push_back(*l);
  f.log_y = positive;
  return f;
}

std::string html(const std::string& s) { return report_library().html_escape(s); }

// compare = {axis, reference, along}: checked against the grid before anything is tuned
void check_compare(const TuneSpec& spec, const Grid& grid) {
  if (spec.compare_axis.empty()) return;
  auto has = [&](const std::string& a) { return std::find(grid.axes.begin(), grid.axes.end(), a) != grid.axes.end(); };
  std::string axes;
  for (const auto& a : grid.axes) axes += (axes.empty() ? "" : ", ") + a;
  for (const auto* a : {&spec.compare_axis, &spec.compare_along})
    if (!has(*a)) throw ConfigError(spec.at + ": tune.compare: '" + *a + "' is no axis of the grid (its axes: " + (axes.empty() ? "none" : axes) + ")");
  bool found = false;
  std::string values;
  for (const auto& c : grid.cells) {
    const auto& v = c.coords[spec.compare_axis];
    found = found || (v.is_string() && v.get<std::string>() == spec.compare_reference);
    const std::string text = v.is_string() ? v.get<std::string>() : v.dump();
    if (values.find("'" + text + "'") == std::string::npos) values += (values.empty() ? "'" : ", '") + text + "'";
  }
  if (!found)
    throw ConfigError(spec.at + ": tune.compare: reference '" + spec.compare_reference + "' is no value of " +
                      spec.compare_axis + " (its values: " + values + ")");
}

// Each cell's criterion over its reference cell's, for the constraints as
// given and for each bound of the trade-off curve.
struct Ratio {
  std::size_t cell, reference;
  std::string label;    // the choice, and the other coordinates that differ
  std::string setting;  // "subject_to", or the pareto bound
  double along, criterion, reference_criterion;
};

std::vector<Ratio> comparison(const TuneSpec& spec, const Grid& grid, const std::vector<TuneResult>& results) {
  std::vector<Ratio> out;
  if (spec.compare_axis.empty()) return out;
  std::string base_setting;
  for (const auto& c : spec.constraints) base_setting += (base_setting.empty() ? "" : ", ") + c.text;
  if (base_setting.empty()) base_setting = "stable";
  for (std::size_t c = 0; c < grid.cells.size(); ++c) {
    const auto& coords = grid.cells[c].coords;
    if (coords[spec.compare_axis] == spec.compare_reference) continue;
    for (std::size_t r = 0; r < grid.cells.size(); ++r) {
      const auto& rc = grid.cells[r].coords;
      if (rc[spec.compare_axis] != spec.compare_reference) continue;
      bool same = true;
      for (const auto& a : grid.axes)
        if (a != spec.compare_axis) same = same && same_coordinate(rc[a], coords[a]);
      if (!same) continue;
      std::string label = coords[spec.compare_axis].is_string() ? coords[spec.compare_axis].get<std::string>()
                                                                 : coords[spec.compare_axis].dump();
      for (const auto& a : grid.axes)
        if (a != spec.compare_axis && a != spec.compare_along) label += ", " + a + " = " + coords[a].dump();
      const double along = coords[spec.compare_along].is_number() ? coords[spec.compare_along].get<double>() : std::nan("");
      auto crit = [](bool ok, double v) { return ok ? v : std::nan(""); };
      out.push_back({c, r, label, base_setting, along, crit(results[c].feasible, results[c].best.criterion),
                     crit(results[r].feasible, results[r].best.criterion)});
      for (std::size_t k = 0; k < results[c].pareto.size() && k < results[r].pareto.size(); ++k) {
        const auto& p = results[c].pareto[k];
        if (spec.pareto + " <= " + num(p.bound) == base_setting) continue;  // the constraints as given, above
        out.push_back({c, r, label, spec.pareto + " <= " + num(p.bound), along, crit(p.feasible, p.best.criterion),
                       crit(results[r].pareto[k].feasible, results[r].pareto[k].best.criterion)});
      }
      break;
    }
  }
  return out;
}

}  // namespace

int command_tune(const RunOptions& opt, const CommonOptions& common) {
  const PluginRegistry reg = load_registry(common);
  ExperimentDocument doc = load_document(opt);
  if (opt.reduced) doc.apply_reduced();
  const std::optional<TuneSpec> parsed = parse_tune(doc);
  if (!parsed)
    throw ConfigError(opt.file.string() + ": no [tune] section: say what to vary and what to minimise, e.g.\n"
                      "  [tune]\n  vary = { \"controller.kp\" = [-5.0, -0.1], \"controller.ti\" = [1.0, 100.0] }\n"
                      "  minimize = \"exact_var_e\"\n  subject_to = [\"exact_ms <= 1.4\"]\n(docs/tuning.md)");
  const TuneSpec& spec = *parsed;
  Grid grid = expand_grid(doc);
  doc.check_replaced_sections(reg);
  if (grid.cells.size() > 10000)
    throw ConfigError(opt.file.string() + ": tune tunes each of the grid's " + std::to_string(grid.cells.size()) +
                      " cells on its own; at most 10000");
  std::vector<ResolvedCell> cells = resolve_cells(grid, reg, false);
  check_knobs(spec, grid, cells);
  check_compare(spec, grid);
  const Experiment& base = *cells.front().experiment;

  std::filesystem::path target = opt.out.empty() ? std::filesystem::path("out") / base.name : opt.out;
  OutputGeneration generation(target, "tune " + base.name);
  const std::filesystem::path dir = generation.staging();

  // each cell on its own thread: its result depends on nothing else
  std::vector<TuneResult> results(cells.size());
  std::vector<std::exception_ptr> errors(cells.size());
  tbb::task_arena arena(opt.jobs ? static_cast<int>(opt.jobs) : tbb::task_arena::automatic);
  arena.execute([&] {
    parallel_for_each(std::size_t{0}, cells.size(), [&](std::size_t c) {
      try {
        results[c] = tune_cell(grid.cells[c], spec, reg);
      } catch (...) {
        errors[c] = std::current_exception();
      }
    });
  });
  for (std::size_t c = 0; c < errors.size(); ++c) {
    if (!errors[c]) continue;
    if (cells.size() == 1) std::rethrow_exception(errors[c]);
    try {
      std::rethrow_exception(errors[c]);
    } catch (const ConfigError& e) {
      throw ConfigError(std::string(e.what()) + " (in grid cell " + std::to_string(c) + " " + grid.cells[c].coords.dump() + ")");
    }
  }

  bool all_feasible = true;
  nlohmann::json out = {{"experiment", base.name}, {"file", opt.file.string()}, {"tune", tune_spec_json(spec)}};
  out["cells"] = nlohmann::json::array();
  if (cells.size() > 1) std::filesystem::create_directory(dir / "tuned");
  std::string rows;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const TuneResult& r = results[c];
    all_feasible = all_feasible && r.feasible;
    if (!opt.quiet || !r.feasible) print_result(spec, r, cells.size(), base.name);
    nlohmann::json j = tune_result_json(spec, r);
    const std::string file = cells.size() == 1 ? "tuned.toml" : "tuned/cell-" + std::to_string(c) + ".toml";
    if (r.feasible) {
      const std::string name = base.name + "-tuned" + (cells.size() == 1 ? "" : "-cell-" + std::to_string(c));
      write_file_atomically(dir / file, tuned_toml(grid.cells[c], spec, r, name));
      j["tuned_toml"] = file;
    }
    out["cells"].push_back(j);
    // the report: a figure of the search for each cell, and the trade-off curve
    const std::string suffix = cells.size() == 1 ? "" : "-cell-" + std::to_string(c);
    const std::string title = "Tuning " + base.name + (cells.size() == 1 ? "" : " cell " + std::to_string(c) + " " + r.coords.dump());
    const reports::LineFigure search = search_figure(spec, r, title + ": " + spec.minimize + " along the search");
    if (!search.lines.empty()) report_library().write_line_figure(search, dir / ("search" + suffix + ".png"));
    std::string pareto_png;
    if (!r.pareto.empty()) {
      reports::LineFigure f;
      f.name = "pareto";
      f.title = title + ": the best " + spec.minimize + " for each bound on " + spec.pareto;
      f.x_label = "bound on " + spec.pareto;
      f.y_label = "best " + spec.minimize;
      reports::LineFigure::Line l{"optimum under the bound", {}, {}, true, false};
      for (const auto& p : r.pareto) {
        l.x.push_back(p.bound);
        l.y.push_back(p.feasible ? p.best.criterion : std::nan(""));
      }
      f.lines = {l};
      if (std::none_of(l.y.begin(), l.y.end(), [](double v) { return std::isfinite(v); })) f.lines.clear();
      if (!f.lines.empty()) {
        pareto_png = "pareto" + suffix + ".png";
        report_library().write_line_figure(f, dir / pareto_png);
      }
    }
    std::string values;
    for (std::size_t i = 0; i < r.knobs.size(); ++i)
      values += html(spec.knobs[r.knobs[i]].path) + " = " + num(r.best.values[i]) +
                (r.feasible && r.at_bound[i] ? (r.at_bound[i] < 0 ? " (at its lower bound)" : " (at its upper bound)") : "") + "<br>";
    std::string constrained;
    for (std::size_t k = 0; k < spec.constraints.size(); ++k)
      constrained += html(spec.constraints[k].metric) + " = " + num(r.best.constrained[k]) +
                     (r.feasible && r.active[k] ? " (active)" : "") + "<br>";
    rows += "<h2>" + html(cells.size() == 1 ? base.name : "cell " + std::to_string(c) + " " + r.coords.dump()) + "</h2>\n";
    rows += "<table><tr><th>status</th><td>" +
            std::string(r.feasible ? "optimum" : "INFEASIBLE: " + html(r.infeasible)) + "</td></tr>\n<tr><th>setting</th><td>" + values +
            "</td></tr>\n<tr><th>" + html(spec.minimize) + "</th><td>" + num(r.best.criterion) + "</td></tr>\n<tr><th>constraints</th><td>" +
            constrained + "</td></tr>\n<tr><th>candidates</th><td>" + std::to_string(r.history.size()) + "</td></tr></table>\n";
    if (!r.fresh_criteria.empty()) {
      std::string fresh;
      for (double v : r.fresh_criteria) fresh += (fresh.empty() ? "" : ", ") + num(v);
      rows += "<p>The criterion at the optimum with fresh seeds (the streams it was not tuned on): " + fresh + "</p>\n";
    }
    if (!search.lines.empty()) rows += "<p><img src=\"search" + suffix + ".png\" alt=\"the criterion along the search\"></p>\n";
    if (!pareto_png.empty()) rows += "<p><img src=\"" + pareto_png + "\" alt=\"the trade-off curve\"></p>\n";
  }
  // the comparison: each choice's criterion over the reference's, along an axis
  const std::vector<Ratio> ratios = comparison(spec, grid, results);
  if (!spec.compare_axis.empty()) {
    nlohmann::json cmp = nlohmann::json::array();
    std::string csv = "choice,setting," + spec.compare_along + ",criterion,reference_criterion,ratio\n";
    std::string table = "<h2>" + html(spec.minimize) + " against " + html(spec.compare_reference) +
                        "</h2>\n<table><tr><th>choice</th><th>under</th><th>" + html(spec.compare_along) +
                        "</th><th>" + html(spec.minimize) + "</th><th>" + html(spec.compare_reference) +
                        "</th><th>ratio</th></tr>\n";
    reports::LineFigure f;
    f.name = "compare";
    f.title = spec.minimize + " of each scheme at its best, over " + spec.compare_reference + "'s at its best";
    f.x_label = spec.compare_along;
    f.y_label = spec.minimize + " / " + spec.compare_reference + "'s";
    if (!opt.quiet) std::cout << spec.minimize << " against " << spec.compare_reference << " (each tuned on its own):\n";
    for (const auto& r : ratios) {
      const double ratio = r.criterion / r.reference_criterion;
      cmp.push_back({{"cell", r.cell}, {"reference_cell", r.reference}, {"choice", r.label}, {"setting", r.setting},
                     {spec.compare_along, r.along}, {"criterion", std::isfinite(r.criterion) ? nlohmann::json(r.criterion) : nlohmann::json()},
                     {"reference_criterion", std::isfinite(r.reference_criterion) ? nlohmann::json(r.reference_criterion) : nlohmann::json()},
                     {"ratio", std::isfinite(ratio) ? nlohmann::json(ratio) : nlohmann::json()}});
      csv += "\"" + r.label + "\",\"" + r.setting + "\"," + num(r.along) + "," + num(r.criterion) + "," +
             num(r.reference_criterion) + "," + num(ratio) + "\n";
      table += "<tr><td>" + html(r.label) + "</td><td>" + html(r.setting) + "</td><td>" + num(r.along) + "</td><td>" +
               num(r.criterion) + "</td><td>" + num(r.reference_criterion) + "</td><td>" + num(ratio) + "</td></tr>\n";
      if (!opt.quiet)
        std::printf("  %-24s %-22s %s = %-8s ratio %s\n", r.label.c_str(), r.setting.c_str(), spec.compare_along.c_str(),
                    num(r.along).c_str(), num(ratio).c_str());
      const std::string line = r.label + " (" + r.setting + ")";
      auto it = std::find_if(f.lines.begin(), f.lines.end(), [&](const auto& l) { return l.label == line; });
      if (it == f.lines.end()) it = f.lines.insert(f.lines.end(), {line, {}, {}, true, false});
      it->x.push_back(r.along);
      it->y.push_back(std::isfinite(ratio) ? ratio : std::nan(""));
    }
    out["comparison"] = {{"axis", spec.compare_axis}, {"reference", spec.compare_reference},
                         {"along", spec.compare_along}, {"ratios", cmp}};
    write_file_atomically(dir / "comparison.csv", csv);
    std::erase_if(f.lines, [](const auto& l) { return std::none_of(l.y.begin(), l.y.end(), [](double v) { return std::isfinite(v); }); });
    bool positive = !f.lines.empty();
    for (const auto& l : f.lines)
      for (double x : l.x) positive = positive && x > 0;
    f.log_x = positive;
    if (!f.lines.empty()) {
      report_library().write_line_figure(f, dir / "compare.png");
      table += "</table>\n<p><img src=\"compare.png\" alt=\"the comparison\"></p>\n";
    } else {
      table += "</table>\n";
    }
    rows = table + rows;
  }
  write_file_atomically(dir / "tune.json", out.dump(2) + "\n");
  std::string under;
  for (const auto& c : spec.constraints) under += (under.empty() ? "" : ", ") + c.text;
  write_file_atomically(dir / "index.html",
                        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>tune " + html(base.name) +
                            "</title></head><body>\n<h1>Tuning " + html(base.name) + "</h1>\n<p>Minimised " +
                            html(spec.minimize) + " subject to " + html(under.empty() ? "a stable loop" : under + " and a stable loop") +
                            ", by COBYLA (NLopt) from the best feasible points of a coarse grid of " +
                            (spec.grid_points ? std::to_string(spec.grid_points) : std::string("21, 11, 6, 4 or 3")) +
                            " points per knob (docs/tuning.md).</p>\n" + rows + "</body></html>\n");
  generation.commit();
  outputs_committed();
  if (!opt.quiet) std::cout << base.name << ": tune.json, " << (cells.size() == 1 ? "tuned.toml" : "tuned/") << ", index.html -> " << target.string() << '\n';
  return all_feasible ? exit_ok : exit_infeasible;
}

}  // namespace delaylab::cli
