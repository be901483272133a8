// The legend of a line figure: its entries, its size, where it covers no
// data, and drawing it (figure_parts.hpp).
#include "figure_parts.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace delaylab::reports::detail {

namespace {

constexpr int legend_pad = 9, legend_swatch = 30, legend_text_gap = 8;

// An entry's height: one row a line.
int legend_row(const LegendEntry& e) {
  const int n = static_cast<int>(e.label.lines.size());
  return e.label.font.height_px + 8 + (n - 1) * (e.label.font.height_px + 2);
}

// The widest a legend's labels may be, for a legend `room` pixels wide at most.
int legend_label_room(int room) { return room - 2 * legend_pad - legend_swatch - legend_text_gap; }

}  // namespace

cv::Size legend_size(const Text& text, const std::vector<LegendEntry>& entries) {
  int label_w = 0, h = 2 * legend_pad - 6;
  for (const auto& e : entries) {
    for (const auto& l : e.label.lines) label_w = std::max(label_w, text.width(l, e.label.font));
    h += legend_row(e);
  }
  return {legend_pad + legend_swatch + legend_text_gap + label_w + legend_pad, h};
}

std::optional<cv::Rect> free_place(const cv::Mat& drawn, const cv::Rect& area, cv::Size size) {
  const int w = size.width, h = size.height;
  if (w + 2 * legend_inset > area.width || h + 2 * legend_inset > area.height) return std::nullopt;
  // kept from call to call on each thread: a fresh image of this size is megabytes of new pages to clear
  thread_local cv::Mat grown, sums;
  cv::dilate(drawn, grown, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));  // keep 2 px clear of every line
  cv::integral(grown, sums, CV_32S);
  auto clear = [&](int x, int y) {  // x, y relative to the area
    const int s = sums.at<int>(y + h, x + w) - sums.at<int>(y, x + w) - sums.at<int>(y + h, x) + sums.at<int>(y, x);
    return s == 0;
  };
  const int x_lo = legend_inset, x_hi = area.width - legend_inset - w;
  const int y_lo = legend_inset, y_hi = area.height - legend_inset - h;
  // the corners, in the order a reader looks for a legend
  for (const cv::Point p : {cv::Point{x_hi, y_lo}, cv::Point{x_lo, y_lo}, cv::Point{x_lo, y_hi}, cv::Point{x_hi, y_hi}})
    if (clear(p.x, p.y)) return cv::Rect(area.x + p.x, area.y + p.y, w, h);
  std::optional<cv::Rect> best;
  long best_distance = std::numeric_limits<long>::max();
  constexpr int step = 3;
  for (int y = y_lo; y <= y_hi; y += step)
    for (int x = x_lo; x <= x_hi; x += step) {
      const long dx = std::min(x - x_lo, x_hi - x), dy = std::min(y - y_lo, y_hi - y);
      const long d = dx * dx + dy * dy;
      if (d < best_distance && clear(x, y)) {
        best_distance = d;
        best = cv::Rect(area.x + x, area.y + y, w, h);
      }
    }
  return best;
}

cv::Rect corner_box(const cv::Rect& r, LegendPos p, cv::Size size) {
  const bool right = p == LegendPos::upper_right || p == LegendPos::lower_right;
  const bool upper = p == LegendPos::upper_right || p == LegendPos::upper_left;
  return {right ? r.x + r.width - legend_inset - size.width : r.x + legend_inset,
          upper ? r.y + legend_inset : r.y + r.height - legend_inset - size.height, size.width, size.height};
}

void draw_legend(Canvas& c, const Text& text, const cv::Rect& box, const std::vector<LegendEntry>& entries, int panel,
                 bool outside) {
  cv::Mat& img = c.img;
  fill_rect(img, box, background, 0.88);
  cv::rectangle(img, box, cv::Scalar(200, 200, 200), 1, cv::LINE_8);
  LegendBox drawn{box, {}, panel, outside};
  int row_top = box.y + legend_pad;
  for (const LegendEntry& e : entries) {
    const int row = legend_row(e);
    const int first_line = e.label.font.height_px + 8;
    const int cy = row_top + (first_line - 6) / 2;
    const int x0 = box.x + legend_pad, x1 = x0 + legend_swatch;
    if (e.band) fill_rect(img, {x0, cy - 6, legend_swatch, 13}, e.color, e.band_alpha);
    draw_path(img, box, {{double(x0), double(cy)}, {double(x1), double(cy)}}, e.color, e.width, e.style);
    if (e.markers) cv::circle(img, {(x0 + x1) / 2, cy}, 3, e.color, cv::FILLED, cv::LINE_AA);
    const int reach = static_cast<int>(std::ceil(e.width / 2.0)) + 2;  // a line's caps and its anti-aliasing
    drawn.entries.emplace_back(x0 - reach, cy - std::max(7, reach), legend_swatch + 2 * reach, 2 * std::max(7, reach) + 1);
    for (std::size_t k = 0; k < e.label.lines.size(); ++k) {
      const int y = cy + static_cast<int>(k) * (e.label.font.height_px + 2);
      c.text(text, e.label.lines[k], {x1 + legend_text_gap, y}, e.label.font, HAlign::left, VAlign::middle, panel);
      drawn.entries.push_back(c.layout.texts.back().box);
    }
    row_top += row;
  }
  c.layout.legends.push_back(std::move(drawn));
}

std::vector<LegendEntry> legend_entries(const Text& text, const Axes& ax, int room) {
  std::vector<LegendEntry> entries;
  for (std::size_t k = 0; k < ax.series.size(); ++k) {
    const Series& s = ax.series[k];
    if (s.label.empty()) continue;
    entries.push_back({fit_text(text, s.label, legend_font, legend_label_room(room), 2), series_color(s, k),
                       s.style, s.width, !s.band_lo.empty(), s.markers, s.band_alpha});
  }
  return entries;
}

}  // namespace delaylab::reports::detail
