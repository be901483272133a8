// A figure of lines that is no grid's plot (report.hpp, LineFigure): what
// `delaylab tune` draws, the criterion along the search and the trade-off
// curve.
#include "report.hpp"

#include <delaylab/errors.hpp>
#include <delaylab/reports/plot.hpp>

namespace delaylab::reports {

void write_line_figure(const LineFigure& figure, const std::filesystem::path& png) {
  Figure fig;
  fig.name = figure.name;
  fig.title = figure.title;
  Axes axes;
  axes.x_label = figure.x_label;
  axes.y_label = figure.y_label;
  axes.log_x = figure.log_x;
  axes.log_y = figure.log_y;
  for (const auto& l : figure.lines) {
    Series s;
    s.label = l.label;
    s.x = l.x;
    s.y = l.y;
    s.markers = l.markers;
    s.step = l.step;
    axes.series.push_back(std::move(s));
  }
  fig.subplots.push_back(std::move(axes));
  try {
    write_png(fig, png);
  } catch (const std::exception& e) {
    throw ConfigError(png.string() + ": figure '" + figure.name + "' could not be drawn: " + e.what());
  }
}

}  // namespace delaylab::reports
