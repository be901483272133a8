// Drawing a timeseries plot: the traces of the selected cells, an upper and a
// lower panel over one time axis (report.hpp describes the keys).
#include "draw_plots.hpp"

#include "csv.hpp"
#include "human.hpp"
#include "labels.hpp"
#include "plot_options.hpp"

#include <delaylab/reports/palette.hpp>
#include <delaylab/reports/plot.hpp>

#include <algorithm>

namespace delaylab::reports::assembly {

void timeseries(const ReportInput& in, const PlotSpec& p, const std::filesystem::path& png, std::string& csv) {
  const Grid& g = *in.grid;
  const auto cells = select_cells(g, where(p));
  const long rep = replicate_of(p);
  const auto upper = strings(p, "signals", {"y_sp", "y", "yhat"});
  const auto lower = strings(p, "lower", {"u"});
  const std::string by = str(p, "label_by");
  const auto texts = signal_texts(p, "labels");
  const auto scales = signal_scales(p);
  const bool several = cells.size() > 1;
  // what tells the cells apart in the legend: the label_by axis, or every axis that differs among them
  const std::vector<std::string> told_by = by.empty() ? varying_axes(g, cells) : std::vector<std::string>{by};
  const Experiment& first = experiment_of(in, cells.front());
  auto quantity = [&](const std::string& sig) {  // "ŷ(t+d|t)", "2·x̂_p(t)", or the plot's own text
    if (texts.count(sig)) return texts.at(sig);
    const std::string label = signal_label(first, sig);
    return scales.count(sig) ? format_number(scales.at(sig)) + "·" + label : label;
  };
  auto axis_text = [&](const std::vector<std::string>& sigs) {
    std::string s;
    for (const auto& sig : sigs) s += (s.empty() ? "" : ", ") + (scales.count(sig) ? format_number(scales.at(sig)) + "·" + signal_label(first, sig) : signal_label(first, sig));
    return s;
  };
  Figure fig;
  fig.name = p.name;
  fig.title = str(p, "title", p.name);
  fig.share_x = true;
  Axes top, bottom;
  top.y_label = str(p, "y_label", axis_text(upper));
  bottom.y_label = str(p, "lower_label", axis_text(lower));
  // a plant with a sample time Ts: the time axis in seconds, t·Ts
  const double ts = first.sample_time_s;
  const std::string t_label = ts > 0.0 ? "t [s]" : "t [samples]";
  bottom.x_label = t_label;
  if (lower.empty()) top.x_label = t_label;
  std::vector<std::pair<std::string, std::vector<double>>> columns;
  const std::vector<double>* t_col = nullptr;
  std::vector<double> t_seconds;
  std::vector<double> longest_t;  // the CSV's time column: the longest trace's (a failed run's stops early)
  // One cell: a colour per signal. Several: a colour per cell, and the
  // cells drawn from wide to narrow, so that a line drawn over another
  // leaves its edges in view; a dash pattern only where it means something
  // (the set point, a prediction). Black is the set point's alone.
  std::size_t colour = 0;
  auto next_colour = [&] {
    Color c = palette(colour++);
    if (c.r == 0 && c.g == 0 && c.b == 0) c = palette(colour++);
    return c;
  };
  for (std::size_t ci = 0; ci < cells.size(); ++ci) {
    const Color cell_colour = several ? next_colour() : Color{};
    const double cell_width = several ? 3.2 - 1.8 * double(ci) / double(cells.size() - 1) : 2.0;
    const auto it = in.traces->find({cells[ci], rep});
    if (it == in.traces->end())
      throw PlotError(p.name, "no trace of cell " + std::to_string(cells[ci]) + " replicate " + std::to_string(rep) +
                                  " (replicate beyond the experiment's replicates?)");
    const Trace& tr = it->second;
    // a run that failed before its first sample (a plugin that could not be built) has no columns
    t_col = tr.find("t");
    if (!t_col)
      throw PlotError(p.name, "the run of cell " + std::to_string(cells[ci]) + " replicate " + std::to_string(rep) +
                                  " failed before its first sample: there is no trace to draw");
    if (ts > 0.0) {
      t_seconds.assign(t_col->begin(), t_col->end());
      for (double& t : t_seconds) t *= ts;
      t_col = &t_seconds;
    }
    if (t_col->size() > longest_t.size()) longest_t = *t_col;
    const std::string who = several ? cell_text(in, cells[ci], told_by) : "";
    // a run that failed stops early: the caption says where and why, so that its end is not read as data
    if (in.provenance.contains("failures"))
      for (const auto& f : in.provenance["failures"])
        if (f.value("cell", std::size_t(-1)) == cells[ci] && f.value("replicate", -1L) == rep && !t_col->empty())
          fig.notes.push_back((several ? "'" + who + "'" : std::string("The run")) + " stops at t = " +
                              format_number(t_col->back()) + ": " + f.value("message", std::string("the run failed")) +
                              ".");
    auto add = [&](Axes& ax, const std::string& sig, const std::vector<std::string>& shown) {
      const auto* col = tr.find(sig);
      if (!col) {
        std::string have;
        for (const auto& n : tr.names) have += (have.empty() ? "" : ", ") + n;
        throw PlotError(p.name, "signal '" + sig + "' is not in the trace (signals: " + have + ")");
      }
      const std::size_t others = std::count_if(shown.begin(), shown.end(), [](const auto& s) { return s != "y_sp"; });
      Series s;
      s.label = !several ? quantity(sig) : others > 1 ? quantity(sig) + ", " + who : who;
      s.x = *t_col;
      s.y = *col;
      if (scales.count(sig))
        for (double& v : s.y) v *= scales.at(sig);
      s.step = sig == "u";
      if (sig == "y_sp") {
        if (ci > 0) return;  // one set point is enough
        s.style = LineStyle::dashed;
        s.color = Color{0, 0, 0};
        s.label = texts.count(sig) ? texts.at(sig) : "y*(t), set point";
      } else if (several) {
        s.color = cell_colour;
        s.width = cell_width;
        const auto lead = std::find_if(shown.begin(), shown.end(), [](const auto& x) { return x != "y_sp"; });
        if (sig == "yhat") s.style = LineStyle::dashed;  // a prediction
        else if (sig != *lead) s.style = LineStyle::dotted;
      } else {
        s.color = next_colour();
        if (sig == "y") s.width = 1.5;
      }
      columns.emplace_back(sig + (several ? " (" + who + ")" : ""), s.y);
      ax.series.push_back(std::move(s));
    };
    for (const auto& sig : upper) add(top, sig, upper);
    for (const auto& sig : lower) add(bottom, sig, lower);
  }
  fig.subplots.push_back(std::move(top));
  if (!lower.empty()) fig.subplots.push_back(std::move(bottom));
  if (p.options.contains("range")) {
    const auto& r = p.options["range"];
    if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number())
      throw PlotError(p.name, "range must be [t0, t1]");
    for (auto& ax : fig.subplots) ax.x_range = Range{r[0].get<double>(), r[1].get<double>()};
  }
  write_png(fig, png);
  std::vector<std::string> fields = {ts > 0.0 ? "t_s" : "t"};
  for (const auto& c : columns) fields.push_back(c.first);
  csv = csv_line(fields);
  for (std::size_t i = 0; i < longest_t.size(); ++i) {
    fields = {num(longest_t[i])};
    for (const auto& c : columns) fields.push_back(i < c.second.size() ? num(c.second[i]) : std::string());
    csv += csv_line(fields);
  }
}

}  // namespace delaylab::reports::assembly
