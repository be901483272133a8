// Internal to delaylab_reports: the parts of a line figure that figure.cpp
// puts together, each in its own file: the canvas that records where text
// goes, the legend and its placement (legend.cpp), the caption's notes on
// coincident series and unplottable points (caption.cpp), and the layout's
// JSON (layout_json.cpp).
#pragma once

#include "detail.hpp"

#include <delaylab/reports/plot.hpp>

#include <opencv2/core.hpp>

#include <optional>
#include <string>
#include <vector>

namespace delaylab::reports::detail {

inline const Font legend_font{14};
inline const Font note_font{14};
constexpr int line_gap = 4;      // between the lines of a wrapped text
constexpr int legend_gap = 24;   // plot area to a legend outside it (room for the last x tick label)
constexpr int legend_inset = 10; // plot area's edge to a legend inside it

inline int line_height(const Font& f) { return Text::cap_height(f) + Text::descent(f); }
inline cv::Scalar series_color(const Series& s, std::size_t k) { return bgr(s.color ? *s.color : palette(k)); }

// The drawing surface: the image, and the box of every text drawn on it.
struct Canvas {
  cv::Mat img;
  FigureLayout layout;
  void text(const Text& t, const std::string& s, cv::Point at, const Font& f, HAlign h, VAlign v, int panel) {
    if (!s.empty()) layout.texts.push_back({s, t.draw(img, s, at, f, h, v), panel});
  }
  void vertical(const Text& t, const std::string& s, cv::Point at, const Font& f, int panel) {
    if (!s.empty()) layout.texts.push_back({s, t.draw_vertical(img, s, at, f), panel});
  }
  // A fitted text's lines, centred on x, the first line's top at y.
  void lines(const Text& t, const FittedText& ft, int x, int y, int panel) {
    for (const auto& l : ft.lines) {
      text(t, l, {x, y}, ft.font, HAlign::center, VAlign::top, panel);
      y += line_height(ft.font) + line_gap;
    }
  }
};

struct LegendEntry {
  FittedText label;
  cv::Scalar color;
  LineStyle style;
  double width;
  bool band, markers;
  double band_alpha;
};

/// The legend of a subplot as its entries, fitted to `room` pixels of width.
std::vector<LegendEntry> legend_entries(const Text& text, const Axes& ax, int room);
cv::Size legend_size(const Text& text, const std::vector<LegendEntry>& entries);
/// Where a `best` legend of `size` covers no drawn pixel of the plot area
/// `area`: a corner if one is free, else the free place nearest a corner;
/// none if there is no such place. `drawn` is 1 on the data's pixels (the
/// plot area's, 8-bit).
std::optional<cv::Rect> free_place(const cv::Mat& drawn, const cv::Rect& area, cv::Size size);
/// The box of a legend of `size` in corner p of the plot area r.
cv::Rect corner_box(const cv::Rect& r, LegendPos p, cv::Size size);
void draw_legend(Canvas& c, const Text& text, const cv::Rect& box, const std::vector<LegendEntry>& entries, int panel,
                 bool outside);

/// The figure as drawn: coincident series restyled so that both show, and
/// the caption's notes (the figure's own, then the coincidences and the
/// points marked on an axis), each said once.
Figure as_drawn(const Figure& fig, const std::vector<PlotArea>& areas);
/// A series' points without a finite y, marked on the plot area's edge.
void draw_missing_marks(cv::Mat& img, const PlotArea& a, const Series& s, const cv::Scalar& color);

}  // namespace delaylab::reports::detail
