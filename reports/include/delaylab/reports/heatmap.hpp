// delaylab::reports — heat map of a metric over a 2-D grid (e.g. IAE over
// delay × gain), with a viridis colour bar.
//
// values[iy][ix] is the metric at (x[ix], y[iy]); x and y are the grid values
// (cell centres), strictly increasing. Cell edges lie half-way between
// neighbouring centres (in log10 units on a log axis); the outer cells are as
// wide as their neighbour (a lone cell spans ±0.5, or a factor √10 on a log
// axis). y grows upwards. NaN cells are grey and listed in the colour bar's
// legend. Ticks sit at the grid values (thinned out when they would overlap).
//
// The colour scale runs over value_range, or the finite values' extent; values
// outside it take the end colours.
#pragma once

#include <delaylab/reports/plot.hpp>

#include <opencv2/core.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace delaylab::reports {

struct Heatmap {
  std::string name{};  ///< names the plot in errors
  std::string title{}, x_label{}, y_label{};
  std::string value_label{};  ///< colour bar label, with units
  std::vector<double> x{}, y{};
  std::vector<std::vector<double>> values{};  ///< [iy][ix]: y.size() rows of x.size()
  bool log_x = false, log_y = false;
  std::optional<Range> value_range{};  ///< colour scale limits; default: from the data
  bool annotate = true;  ///< write each cell's value in it, where the text fits
  std::vector<std::string> notes{};  ///< the caption under the map (why some cells have no value), wrapped to fit
  int width_px = 900, height_px = 700;
};

/// The grey of a NaN cell.
inline constexpr Color heatmap_nan_color{0xBB, 0xBB, 0xBB};

/// Geometry of a rendered heat map, for tests and callers that annotate.
struct HeatmapLayout {
  PlotArea cells{};      ///< x0/x1, y0/y1 are the outer cell edges; to_pixel(x[i], y[j]) is a cell centre
  cv::Rect colorbar{};   ///< the colour gradient: v0 at the bottom row, v1 at the top row
  double v0 = 0, v1 = 1; ///< colour scale limits
};

/// Validates like render() and returns the geometry it uses.
[[nodiscard]] HeatmapLayout layout(const Heatmap& map);

/// Draws the heat map into an 8-bit BGR image of width_px × height_px.
/// Throws PlotError: empty grid, a row of the wrong length, x or y not
/// strictly increasing, no finite value, a log axis over non-positive values.
[[nodiscard]] cv::Mat render(const Heatmap& map);

/// render(map) and where it put each text (plot.hpp: FigureLayout; one panel,
/// the whole image). The title is fitted to the width (shortened, wrapped,
/// smaller), each axis label to its side on one line (shortened, smaller).
[[nodiscard]] RenderedFigure render_with_layout(const Heatmap& map);

/// render(map), then write it as PNG atomically (see write_png in plot.hpp),
/// with its layout in the file.
void write_png(const Heatmap& map, const std::filesystem::path& path);

}  // namespace delaylab::reports
