// delaylab::reports — off-screen line plots drawn with OpenCV.
//
// A Figure is a column of subplots (Axes), each holding line Series. render()
// draws it into an 8-bit BGR image; write_png() writes it atomically (to a
// temporary name in the target folder, then renamed). Nothing needs a display.
//
//   Figure fig{.name = "fig4", .title = "Step response", .share_x = true};
//   Axes& ax = fig.subplots.emplace_back();
//   ax.x_label = "time [s]"; ax.y_label = "y [m]";
//   ax.series.push_back({.label = "ŷ (KFP)", .x = t, .y = yhat});
//   write_png(fig, "out/fig4.png");
//
// Data → pixel mapping (PlotArea::to_pixel), with T(v) = v on a linear axis
// and T(v) = log10(v) on a log axis, rect = (left, top, width, height):
//
//   px = left + (T(x) − T(x0)) / (T(x1) − T(x0)) · (width − 1)
//   py = top + (height − 1) − (T(y) − T(y0)) / (T(y1) − T(y0)) · (height − 1)
//
// so x0 is the left pixel column, x1 the right one, y0 the bottom row and y1
// the top row of the plot area; integer pixel coordinates are pixel centres.
//
// Axis limits, when not fixed by Axes::x_range / y_range, are the extent of
// the finite data (bands included); y gets 5 % padding each side (in log10
// units on a log axis), x none: an x axis ends at its first and last data
// point exactly. Ticks are "nice" numbers (1, 2, 5 × 10^k) on linear axes and
// decades on log axes (with minor ticks at 2..9 × 10^k); a log axis also
// labels its two ends, so that its range reads without counting decades.
//
// Errors: anything that makes a plot impossible to draw (no subplots, a
// series without data or without a single finite point, x and y of different
// lengths, a log axis over a non-positive value, an inverted range, a font
// that cannot be found) throws PlotError, whose message starts with
// "plot 'NAME': ".
#pragma once

#include <delaylab/reports/palette.hpp>

#include <opencv2/core.hpp>

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace delaylab::reports {

/// A plot that cannot be drawn or written. what() is "plot 'NAME': PROBLEM".
class PlotError : public std::runtime_error {
 public:
  PlotError(const std::string& plot_name, const std::string& problem);
  /// The name of the plot (Figure::name or Heatmap::name).
  [[nodiscard]] const std::string& plot_name() const noexcept { return plot_name_; }

 private:
  std::string plot_name_;
};

enum class LineStyle {
  solid,
  dashed,  ///< e.g. set points, references
  dotted,
  none,    ///< no line: markers and/or band only
};

/// Where the legend box goes. `best` puts it inside the plot area where it
/// covers no drawn pixel (a corner if one is free, else the free place
/// nearest a corner), and where there is none, outside the axes, to the
/// right of every subplot's plot area. The corners are honoured as given.
enum class LegendPos { best, upper_right, upper_left, lower_left, lower_right, none };

/// Closed interval [first, second] with first < second.
using Range = std::pair<double, double>;

struct Series {
  std::string label{};        ///< legend entry; an empty label is left out of the legend
  std::vector<double> x{}, y{}; ///< same length; a NaN in either breaks the line
  std::optional<Color> color{}; ///< default: palette(index of the series in its Axes)
  LineStyle style = LineStyle::solid;
  double width = 2.0;         ///< line width in pixels, > 0
  bool step = false;          ///< zero-order hold: y[i] is drawn until x[i+1]
  bool markers = false;       ///< a dot at every finite point
  /// Optional shaded band, e.g. a confidence interval: both empty, or both of
  /// x.size(). A NaN in lo, hi or x breaks the band.
  std::vector<double> band_lo{}, band_hi{};
  double band_alpha = 0.22;   ///< opacity of the band, in (0, 1]
  /// A point whose x is finite but whose y is not (an unstable cell, NaN,
  /// ±inf) is marked on the axis instead of vanishing: "×" at the bottom
  /// edge (NaN, −inf), "▲" at the top edge (+inf), and the caption says
  /// where and why (missing_reason, e.g. "unstable"). Without it a NaN only
  /// breaks the line.
  bool mark_missing = false;
  std::string missing_reason{};
};

struct Axes {
  std::string title{};
  std::string x_label{}, y_label{};  ///< with units, e.g. "time [s]"
  bool log_x = false, log_y = false;
  std::optional<Range> x_range{}, y_range{};  ///< fixed limits; default: from the data
  std::vector<Series> series{};
  LegendPos legend = LegendPos::best;
};

struct Figure {
  std::string name{};   ///< names the plot in errors, e.g. "fig4"
  std::string title{};  ///< drawn centred above the subplots; may be empty
  int width_px = 1200;
  int subplot_height_px = 320;  ///< image height = title band + subplots × this
  /// One x range for every subplot (the first x_range given, else the union
  /// of the data); x tick labels and x label only under the bottom subplot
  /// (whose x_label is used, or the first non-empty one).
  bool share_x = false;
  /// One y range for every subplot whose y_range is not fixed (the union of
  /// their data in view), for panels that exist to be compared; every
  /// subplot must then have the same log_y.
  bool share_y = false;
  std::vector<Axes> subplots{};  ///< top to bottom
  /// The caption, drawn under the subplots (each note wrapped to the width).
  /// render() adds its own: series that lie on each other (the later one is
  /// drawn dashed, or dotted over a dashed one, so that both show) and
  /// points marked on an axis (Series::mark_missing).
  std::vector<std::string> notes{};
};

/// Where one subplot's data lands in the image: the geometry render() uses.
struct PlotArea {
  cv::Rect rect{};              ///< plot area in image pixels (inside the frame line)
  double x0 = 0, x1 = 1;        ///< data x at the left and right pixel columns
  double y0 = 0, y1 = 1;        ///< data y at the bottom and top pixel rows
  bool log_x = false, log_y = false;
  /// Image pixel coordinates of a data point (see the formula above); not
  /// clamped to rect; NaN for a non-positive value on a log axis.
  [[nodiscard]] cv::Point2d to_pixel(double x, double y) const;
};

// Text that does not fit its space is shortened (trailing " (…)" groups
// dropped), else wrapped (titles, axis labels, legend entries: up to two
// lines; notes: as many as they need), else set smaller (down to 11 px),
// in that order; only then is it cut with "…". An axis label fits the
// side of its own plot area, a title the figure's width.

/// Where render() put each text and legend, measured by the drawing code:
/// for tests and tools that check a figure without reading its pixels.
struct TextBox {
  std::string text{};
  cv::Rect box{};  ///< the line's ink extent: ascender to descender, first to last advance
  int panel = -1;  ///< the subplot it belongs to; −1 for the figure's title and caption
};
struct LegendBox {
  cv::Rect box{};
  std::vector<cv::Rect> entries{};  ///< each entry's swatch and text, inside box
  int panel = 0;
  bool outside = false;  ///< beside the plot area rather than in it
};
struct FigureLayout {
  cv::Size size{};
  std::vector<PlotArea> areas{};  ///< as layout() returns them
  std::vector<cv::Rect> panels{}; ///< each subplot's band: its title, plot area, ticks and labels
  std::vector<TextBox> texts{};
  std::vector<LegendBox> legends{};
  std::vector<std::string> notes{};  ///< the caption, as drawn (the figure's notes and render()'s own)
};
/// The layout as JSON ({"size": [w, h], "panels": [[x, y, w, h], …], "areas": […], "texts":
/// [{"text", "box", "panel"}], "legends": [{"box", "entries", "panel",
/// "outside"}], "notes": […]}): write_png(Figure) stores it in the PNG as an
/// iTXt chunk with the keyword layout_png_keyword.
[[nodiscard]] std::string layout_json(const FigureLayout& layout);
inline constexpr const char* layout_png_keyword = "delaylab:layout";
/// The layout JSON a PNG written by write_png carries; empty when it has none
/// (or the file cannot be read).
[[nodiscard]] std::string read_layout_json(const std::filesystem::path& png);

/// The plot areas of fig's subplots, top to bottom, as render() draws them
/// (a legend beside the axes narrows them). Validates like render().
[[nodiscard]] std::vector<PlotArea> layout(const Figure& fig);

/// Draws fig into an 8-bit 3-channel BGR image of width_px × (title band +
/// subplots · subplot_height_px + caption). Throws PlotError.
[[nodiscard]] cv::Mat render(const Figure& fig);

struct RenderedFigure {
  cv::Mat image;
  FigureLayout layout;
};
/// render(fig) and where it put everything.
[[nodiscard]] RenderedFigure render_with_layout(const Figure& fig);

/// render(fig), then write it as PNG atomically (parent folders are created),
/// with its layout_json() in the file.
void write_png(const Figure& fig, const std::filesystem::path& path);

/// Ticks at nice numbers (1, 2 or 5 × 10^k apart) inside [lo, hi], as close to
/// target_count of them as such a step allows. Ticks are exact decimals
/// (0.6, not 0.6000000000000001). Empty if lo or hi is not finite; {lo} if
/// lo == hi.
[[nodiscard]] std::vector<double> nice_ticks(double lo, double hi, int target_count);

/// Decades 10^k inside [lo, hi] (lo > 0, else empty). When there would be
/// more than 10, every n-th decade (k a multiple of n) so that at most 10 remain.
[[nodiscard]] std::vector<double> log_ticks(double lo, double hi);

/// Minor log ticks m · 10^k, m = 2..9, inside [lo, hi] (lo > 0, else empty).
[[nodiscard]] std::vector<double> log_minor_ticks(double lo, double hi);

/// PNG bytes of an 8-bit image; a non-empty layout is stored as an iTXt chunk
/// (layout_png_keyword) before the image data. Throws PlotError naming plot_name.
[[nodiscard]] std::vector<unsigned char> encode_png(const cv::Mat& image, const std::string& plot_name,
                                                    const std::string& layout = "");

/// Writes image as PNG to path atomically: the bytes go to a temporary file in
/// the same folder, which is then renamed over path; on failure no file is
/// left behind. Parent folders are created. Throws PlotError naming plot_name.
void write_png(const cv::Mat& image, const std::filesystem::path& path, const std::string& plot_name,
               const std::string& layout = "");

}  // namespace delaylab::reports
