// The HTML page of a run, index.html: claims, plots, the metrics table, the
// exact analysis, failures, provenance and the experiment file.
#include "report.hpp"

#include "atomic_file.hpp"
#include "draw_plots.hpp"
#include "exact.hpp"
#include "human.hpp"
#include "labels.hpp"
#include "outputs.hpp"
#include "plot_options.hpp"

#include <delaylab/reports/plot.hpp>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <sstream>

namespace delaylab::reports {

using namespace assembly;

void write_index_html(const ReportInput& in, const std::vector<std::string>& pngs) {
  const Grid& g = *in.grid;
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" << html_escape(in.title)
    << " — delaylab</title>\n<style>body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1250px;"
       "margin:2em auto;color:#222;padding:0 1em}h1{font-size:1.6em}h2{margin-top:1.6em;border-bottom:1px solid "
       "#ccc}table{border-collapse:collapse;font-size:.9em}td,th{border:1px solid #ccc;padding:.25em .5em;"
       "text-align:right}th{background:#f3f3f3}td.l,th.l{text-align:left}.pass{color:#0a6b2e;font-weight:bold}"
       ".fail{color:#b00020;font-weight:bold}.dev{color:#a05a00;font-weight:bold}img{max-width:100%;border:1px "
       "solid #ddd;margin:.5em 0}.n{white-space:nowrap}"
       // a table wider than the page scrolls within itself, the metrics table's cell and first axis columns held
       ".wide{overflow-x:auto;max-width:100%;margin:.5em 0}table.metrics td:nth-child(-n+2),table.metrics "
       "th:nth-child(-n+2){position:sticky;background:#fff;z-index:1}table.metrics th:nth-child(-n+2){background:"
       "#f3f3f3}table.metrics td:first-child,table.metrics th:first-child{left:0;box-sizing:border-box;width:4em;"
       "min-width:4em;max-width:4em}table.metrics td:nth-child(2),table.metrics th:nth-child(2){left:4em}"
       "pre{background:#f7f7f7;padding:1em;overflow:auto;font-size:.85em}</style></head>"
       "<body>\n";
  h << "<h1>" << html_escape(in.title) << "</h1>\n";
  const auto& prov = in.provenance;
  h << "<p>" << g.cells.size() << " cell(s) × " << prov.value("replicates", 1) << " replicate(s); "
    << prov["status"]["failed"].get<std::size_t>() << " failed run(s); the runs took "
    << format_duration(in.seconds) << ".</p>\n";
  if (!in.expectations->empty()) {
    h << "<h2>Expectations</h2>\n<div class=wide><table><tr><th class=l>claim</th><th>verdict</th><th class=l>values</th></tr>\n";
    for (const auto& v : *in.expectations) {
      const bool dev = v.json.contains("deviation");
      const std::string cls = v.pass ? "pass" : (dev ? "dev" : "fail");
      const std::string word = v.pass ? "PASS" : (dev ? "DEVIATION" : "FAIL");
      h << "<tr><td class=l><b>" << html_escape(v.json["name"].get<std::string>()) << "</b><br>"
        << html_escape(v.json["claim"].get<std::string>()) << "</td><td class=" << cls << ">" << word
        << "</td><td class=l>" << html_numbers(v.detail);
      if (dev) h << "<br><i>Deviation: " << html_escape(v.json["deviation"].get<std::string>()) << "</i>";
      h << "</td></tr>\n";
    }
    h << "</table></div>\n";
  }
  if (!pngs.empty()) {
    h << "<h2>Plots</h2>\n";
    for (const auto& p : pngs) {
      const std::string stem = p.substr(0, p.size() - 4);
      h << "<figure><img src=\"" << html_escape(p) << "\" alt=\"" << html_escape(stem)
        << "\"><figcaption>" << html_escape(stem) << " — data: <a href=\"" << html_escape(stem) << ".csv\">"
        << html_escape(stem) << ".csv</a>";
      // the figure's own caption notes (coincident lines, points without a value), as text too
      const auto layout = nlohmann::json::parse(read_layout_json(in.out_dir / p), nullptr, false);
      if (layout.is_object() && layout.contains("notes") && layout["notes"].is_array())
        for (const auto& note : layout["notes"])
          if (note.is_string()) h << "<br><small>" << html_escape(note.get<std::string>()) << "</small>";
      h << "</figcaption></figure>\n";
    }
  }
  // an exact value is not an estimate: the heading says which columns have intervals
  const bool exact_columns = prov.contains("exact") && prov["exact"]["method"] != "monte-carlo";
  h << "<h2>Metrics</h2>\n<p>Monte Carlo metrics: mean ± 95% CI over replicates"
    << (exact_columns ? "; exact_* metrics: the exact value, which has no interval" : "")
    << ".</p>\n<div class=wide><table class=metrics><tr><th>cell</th>";
  for (const auto& a : g.axes) {  // as plots write it, and the path [[expect]] and `where` use
    std::size_t c = 0;  // a cell that has the axis (a choice's sub-axis is in its cells only)
    while (c + 1 < g.cells.size() && !g.cells[c].coords.contains(a)) ++c;
    const std::string label = axis_label(*(*in.cells)[c].experiment, a);
    h << "<th class=l>" << html_escape(label) << (label == a ? "" : "<br><small>" + html_escape(a) + "</small>") << "</th>";
  }
  std::vector<std::string> shown = {"var_e", "var_e_true", "offset", "var_u", "var_du", "var_pred", "iae"};
  if (prov.contains("exact") && prov["exact"]["method"] != "monte-carlo")
    for (const char* m : {"exact_stable", "exact_var_e", "exact_var_u", "exact_offset_load", "exact_gain_margin",
                          "exact_gain_margin_lower", "exact_phase_margin", "exact_delay_margin", "exact_ms"})
      shown.push_back(m);
  for (const auto& m : shown) h << "<th>" << m << "</th>";
  h << "</tr>\n";
  for (const auto& c : g.cells) {
    h << "<tr><td>" << c.index << "</td>";
    for (const auto& a : g.axes) h << "<td class=l>" << (c.coords.contains(a) ? html_escape(coord_text(c.coords[a])) : "") << "</td>";
    for (const auto& m : shown) {
      const Aggregate* ag = find_metric(in, c.index, m);
      char b[64] = "";
      if (ag) std::snprintf(b, sizeof b, ag->n > 1 ? "%.4g ± %.2g" : "%.4g", ag->mean, ag->ci95);
      h << "<td>" << b << "</td>";
    }
    h << "</tr>\n";
  }
  h << "</table></div>\n<p>All runs: <a href=\"cells.csv\">cells.csv</a>; machine-readable summary: <a "
       "href=\"summary.json\">summary.json</a>.</p>\n";
  if (prov.contains("exact")) {  // what the exact analysis found (exact.hpp)
    const auto& x = prov["exact"];
    h << "<h2>Exact analysis</h2>\n<p>method = " << html_escape(x["method"].get<std::string>()) << ": "
      << x["analysed_cells"] << " cell(s) analysed instead of simulated, " << x["unstable_cells"]
      << " unstable, " << x.value("hidden_unstable_cells", 0)
      << " not internally stable with bounded outputs, " << x["not_linear_cells"] << " not linear (simulated only).</p>\n";
    std::ostringstream rows;
    for (std::size_t c = 0; c < in.cells->size(); ++c) {
      const ExactAnalysis* ce = (*in.cells)[c].exact.get();
      if (!ce || (ce->linear() && ce->stable)) continue;
      rows << "<tr><td>" << c << "</td><td class=l>" << html_escape(g.cells[c].coords.dump()) << "</td><td class=l>"
           << (!ce->linear() ? html_escape(ce->not_linear.front())
               : ce->outputs_bounded
                   ? "not internally stable (spectral radius " + num(ce->spectral_radius) +
                         "), but no output sees the unstable modes: as the outputs see it " +
                         num(ce->observed_spectral_radius) + "; its runs are averaged"
                   : "unstable (spectral radius " + num(ce->spectral_radius) + ")")
           << "</td></tr>\n";
    }
    if (!rows.str().empty())
      h << "<div class=wide><table><tr><th>cell</th><th class=l>axes</th><th class=l>not analysed, or unstable</th></tr>\n"
        << rows.str() << "</table></div>\n";
    if (x.contains("boundaries") && !x["boundaries"].empty()) {
      h << "<p>Where stability changes along a grid axis (the root of the exact spectral radius − 1, to 1e-12):</p>\n"
           "<div class=wide><table><tr><th class=l>axis</th><th class=l>other coordinates</th><th>stable at</th><th>unstable at</th>"
           "<th>boundary</th><th>spectral radius there</th></tr>\n";
      for (const auto& b : x["boundaries"]) {
        char radius[32] = "—";  // computed at the boundary as given (exact.hpp), to the digits that hold
        if (b.contains("spectral_radius_at_boundary"))
          std::snprintf(radius, sizeof radius, "%.13g", b["spectral_radius_at_boundary"].get<double>());
        h << "<tr><td class=l>" << html_escape(b["axis"].get<std::string>()) << "</td><td class=l>"
          << html_escape(b["where"].dump()) << "</td><td>" << num(b["stable"].get<double>()) << "</td><td>"
          << num(b["unstable"].get<double>()) << "</td><td>"
          << (b.contains("boundary") ? num(b["boundary"].get<double>()) : std::string("—")) << "</td><td>" << radius
          << "</td></tr>\n";
      }
      h << "</table></div>\n";
    }
    if (x.contains("check")) {
      const auto& ck = x["check"];
      h << "<p>Monte Carlo against exact: " << ck["flagged"] << " of " << ck["compared"]
        << " cell means differ from the exact expected value of the same estimator, by Student's t on each "
           "cell's replicates with Holm's step-down procedure at a family-wise error of 5%: a correct "
           "realization flags none in at least 95% of grids, however its cells' noises depend on each other "
           "(common random numbers). "
        << ck["outside_own_interval"] << " lie outside their own 95% interval, which correlated cells can do "
           "together.</p>\n";
      if (!ck["cells"].empty()) {
        h << "<div class=wide><table><tr><th>cell</th><th class=l>axes</th><th class=l>metric</th><th>Monte Carlo</th><th>±95%</th>"
             "<th>exact</th><th>p</th></tr>\n";
        for (const auto& f : ck["cells"])
          h << "<tr><td>" << f["cell"] << "</td><td class=l>" << html_escape(g.cells[f["cell"].get<std::size_t>()].coords.dump())
            << "</td><td class=l>" << html_escape(f["metric"].get<std::string>()) << "</td><td>"
            << num(f["monte_carlo"].get<double>()) << "</td><td>" << num(f["ci95"].get<double>()) << "</td><td>"
            << num(f["expected"].get<double>()) << "</td><td>"
            << (f["p_value"].is_null() ? std::string("noise-free") : num(f["p_value"].get<double>())) << "</td></tr>\n";
        h << "</table></div>\n";
      }
    }
  }
  if (!prov["failures"].empty()) {
    h << "<h2>Failed runs</h2>\n<ul>\n";
    for (const auto& f : prov["failures"])
      h << "<li>cell " << f["cell"] << " " << html_escape(f["axes"].dump()) << ", replicate " << f["replicate"]
        << ": " << html_escape(f["message"].get<std::string>()) << "</li>\n";
    h << "</ul>\n";
  }
  h << "<h2>Provenance</h2>\n<div class=wide><table>";
  h << "<tr><th class=l>delaylab</th><td class=l>" << html_escape(prov["tool"]["version"].get<std::string>())
    << " (plugin ABI " << prov["tool"]["plugin_abi"] << ")</td></tr>";
  if (prov.contains("git_revision"))
    h << "<tr><th class=l>git revision</th><td class=l>" << html_escape(prov["git_revision"].get<std::string>()) << "</td></tr>";
  h << "<tr><th class=l>experiment file</th><td class=l>" << html_escape(prov["experiment_file"].get<std::string>())
    << "</td></tr><tr><th class=l>seed</th><td class=l>" << prov["seed"] << "</td></tr>";
  for (const auto& p : prov["plugins"])
    h << "<tr><th class=l>" << html_escape(p["kind"].get<std::string>()) << "</th><td class=l>"
      << html_escape(p["name"].get<std::string>()) << " " << html_escape(p["version"].get<std::string>()) << "</td></tr>";
  for (const auto& o : prov["overrides"]) h << "<tr><th class=l>--set</th><td class=l>" << html_escape(o.get<std::string>()) << "</td></tr>";
  h << "</table></div>\n<h2>Experiment file</h2>\n<pre>" << html_escape(in.document->source_text()) << "</pre>\n</body></html>\n";
  write_file_atomically(in.out_dir / "index.html", h.str());
}

}  // namespace delaylab::reports
