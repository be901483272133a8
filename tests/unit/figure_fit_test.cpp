// Figures that never hide data (reports/include/delaylab/reports/plot.hpp),
// rendered in process: a legend goes where it covers no drawn pixel, or
// beside the axes; series that lie on each other both show; a point without
// a finite value is marked on the axis; text that does not fit is
// shortened, wrapped or set smaller and never touches an edge or another
// panel. Checked by the pixels and by the layout the drawing code measures.
#include "png_read.hpp"

#include <delaylab/reports/heatmap.hpp>
#include <delaylab/reports/plot.hpp>

#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

using namespace delaylab::reports;
namespace fs = std::filesystem;

namespace {

constexpr double NaN = std::numeric_limits<double>::quiet_NaN();

std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[static_cast<std::size_t>(i)] = a + (b - a) * i / (n - 1);
  return v;
}

bool near_colour(const cv::Vec3b& p, Color c, int tol = 40) {
  return std::abs(p[2] - c.r) <= tol && std::abs(p[1] - c.g) <= tol && std::abs(p[0] - c.b) <= tol;
}

std::size_t count_colour(const cv::Mat& img, const cv::Rect& r, Color c, int tol = 40) {
  std::size_t n = 0;
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x) n += near_colour(img.at<cv::Vec3b>(y, x), c, tol);
  return n;
}

// Pixels of a legend's box, its border and its entries aside, that are not
// the background: under its 88 % opaque fill a line, a marker or a band
// shows as a coloured or darker pixel, a grid line as a light neutral grey.
int covered_pixels(const cv::Mat& img, const LegendBox& l) {
  int n = 0;
  for (int y = l.box.y + 2; y < l.box.y + l.box.height - 2; ++y)
    for (int x = l.box.x + 2; x < l.box.x + l.box.width - 2; ++x) {
      bool entry = false;
      for (const cv::Rect& e : l.entries)
        entry = entry || (x >= e.x - 2 && x < e.x + e.width + 2 && y >= e.y - 2 && y < e.y + e.height + 2);
      if (entry) continue;
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      const int lo = std::min({p[0], p[1], p[2]}), hi = std::max({p[0], p[1], p[2]});
      n += hi - lo > 1 || lo < 249;
    }
  return n;
}

// Non-background pixels in the outermost `band` rows and columns.
int edge_ink(const cv::Mat& img, int band = 2) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      if (x >= band && y >= band && x < img.cols - band && y < img.rows - band) continue;
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      n += p[0] < 245 || p[1] < 245 || p[2] < 245;
    }
  return n;
}

Figure lines_figure() {
  Figure fig;
  fig.name = "legend";
  fig.title = "Four lines through the corners";
  Axes& ax = fig.subplots.emplace_back();
  ax.x_label = "x";
  ax.y_label = "y";
  const auto x = linspace(0.0, 1.0, 200);
  std::vector<double> up, down, low, high;
  for (double v : x) {
    up.push_back(v);
    down.push_back(1.0 - v);
    low.push_back(0.0);
    high.push_back(1.0);
  }
  ax.series.push_back({.label = "y = x", .x = x, .y = up});
  ax.series.push_back({.label = "y = 1 − x", .x = x, .y = down});
  ax.series.push_back({.label = "y = 0", .x = x, .y = low});
  ax.series.push_back({.label = "y = 1", .x = x, .y = high});
  return fig;
}

}  // namespace

TEST_CASE("a legend goes where it covers no drawn pixel, though every corner holds data", "[figure][legend]") {
  const RenderedFigure r = render_with_layout(lines_figure());
  REQUIRE(r.layout.legends.size() == 1);
  const LegendBox& l = r.layout.legends.front();
  CHECK_FALSE(l.outside);
  CHECK((l.box & r.layout.areas.front().rect) == l.box);
  CHECK(covered_pixels(r.image, l) == 0);
}

TEST_CASE("a legend that covers data wherever it goes inside is drawn beside the axes", "[figure][legend]") {
  Figure fig = lines_figure();
  // a band over the whole plot area leaves no free place inside
  Series& s = fig.subplots[0].series[0];
  s.band_lo.assign(s.x.size(), -0.2);
  s.band_hi.assign(s.x.size(), 1.2);
  const RenderedFigure r = render_with_layout(fig);
  REQUIRE(r.layout.legends.size() == 1);
  const LegendBox& l = r.layout.legends.front();
  CHECK(l.outside);
  const cv::Rect& area = r.layout.areas.front().rect;
  CHECK(l.box.x > area.x + area.width);
  CHECK(l.box.x + l.box.width < r.image.cols - 2);
  CHECK(covered_pixels(r.image, l) == 0);
}

TEST_CASE("series that lie on each other both show, and the caption says so", "[figure][coincident]") {
  Figure fig;
  fig.name = "same";
  Axes& ax = fig.subplots.emplace_back();
  ax.legend = LegendPos::none;
  const auto x = linspace(0.0, 10.0, 50);
  std::vector<double> y;
  for (double v : x) y.push_back(std::sin(v));
  constexpr Color blue{0, 0, 255}, orange{255, 128, 0};
  ax.series.push_back({.label = "KFP", .x = x, .y = y, .color = blue});
  ax.series.push_back({.label = "KFP-ss", .x = x, .y = y, .color = orange});
  fig.subplots.push_back(fig.subplots.front());  // the same in a second panel: said once
  const RenderedFigure r = render_with_layout(fig);
  // the lower line shows through the upper one's gaps: drawn alike, it would be hidden
  CHECK(count_colour(r.image, r.layout.areas[0].rect, blue) > 300);
  REQUIRE(r.layout.notes.size() == 1);
  CHECK_THAT(r.layout.notes[0], Catch::Contains("'KFP-ss' lies on 'KFP'"));
  CHECK_THAT(r.layout.notes[0], Catch::Contains("dashed"));
}

TEST_CASE("two curves whose x are metrics that agree to rounding lie on each other too", "[figure][coincident]") {
  // a trade-off figure: x = var(Δu) of two schemes that are one law on this
  // plant (IMC and the filtered Smith predictor on a stable one), computed
  // from two realizations and so equal only to rounding
  Figure fig;
  fig.name = "tradeoff";
  Axes& ax = fig.subplots.emplace_back();
  ax.legend = LegendPos::none;
  ax.log_x = true;
  const std::vector<double> x = {4.165e-7, 5.786e-7, 7.384e-7, 9.115e-7, 1.0208e-6};
  const std::vector<double> y = {5.41e-3, 4.77e-3, 4.39e-3, 4.14e-3, 4.05e-3};
  std::vector<double> x2 = x;
  for (double& v : x2) v *= 1.0 + 4e-16;
  constexpr Color green{0, 160, 0}, pink{200, 100, 160};
  ax.series.push_back({.label = "IMC+PI", .x = x, .y = y, .color = green, .markers = true});
  ax.series.push_back({.label = "FSP+PI", .x = x2, .y = y, .color = pink, .markers = true});
  const RenderedFigure r = render_with_layout(fig);
  REQUIRE(r.layout.notes.size() == 1);
  CHECK_THAT(r.layout.notes[0], Catch::Contains("'FSP+PI' lies on 'IMC+PI'"));
  CHECK(count_colour(r.image, r.layout.areas[0].rect, green) > 50);
}

TEST_CASE("a point without a finite value is marked on the axis, and the caption says where and why",
          "[figure][missing]") {
  Figure fig;
  fig.name = "missing";
  Axes& ax = fig.subplots.emplace_back();
  ax.legend = LegendPos::none;
  constexpr Color green{0, 160, 0};
  Series s{.label = "SP", .x = {1.0, 2.0, 3.0, 4.0}, .y = {1.0, 2.0, NaN, 3.0}, .color = green};
  s.mark_missing = true;
  s.missing_reason = "unstable";
  ax.series.push_back(s);
  const RenderedFigure r = render_with_layout(fig);
  const PlotArea& a = r.layout.areas[0];
  const int x = static_cast<int>(std::lround(a.to_pixel(3.0, a.y0).x));
  // the cross sits on the bottom edge at x = 3, where the line has a gap
  CHECK(count_colour(r.image, {x - 6, a.rect.y + a.rect.height - 16, 13, 16}, green) > 15);
  REQUIRE(r.layout.notes.size() == 1);
  CHECK_THAT(r.layout.notes[0], Catch::Contains("'SP' has no finite value at x = 3 (unstable)"));
  // the caption is text of its own, inside the image
  bool drawn = false;
  for (const auto& t : r.layout.texts) drawn = drawn || (t.panel == -1 && t.text.find("'SP'") != std::string::npos);
  CHECK(drawn);
}

TEST_CASE("text that does not fit is shortened, wrapped or smaller, and never touches an edge or the next panel",
          "[figure][text]") {
  Figure fig;
  fig.name = "long";
  fig.title = "Closed-loop spectral radius against Rw/Rv, predictive control (Eq. 32), model gain −20 % "
              "and a title that goes on well beyond the width of any figure";
  for (int i = 0; i < 2; ++i) {
    Axes& ax = fig.subplots.emplace_back();
    ax.y_label = "offset after a unit load step, exact stationary, of the second order plant (mean, 95% CI)";
    ax.x_label = "Rw/Rv";
    ax.series.push_back({.label = "a", .x = {0.0, 1.0}, .y = {0.0, 1.0}});
  }
  const RenderedFigure r = render_with_layout(fig);
  CHECK(edge_ink(r.image) == 0);
  const cv::Rect image(2, 2, r.image.cols - 4, r.image.rows - 4);
  for (const TextBox& t : r.layout.texts) {
    INFO(t.text);
    CHECK((t.box & image) == t.box);
    if (t.panel >= 0) {
      const cv::Rect& band = r.layout.panels[static_cast<std::size_t>(t.panel)];
      CHECK(t.box.y >= band.y);
      CHECK(t.box.y + t.box.height <= band.y + band.height);
    }
    CHECK(t.text.find("(mean, 95% CI)") == std::string::npos);  // shortened first
  }
  std::size_t title_lines = 0;
  for (const TextBox& t : r.layout.texts) title_lines += t.panel == -1;
  CHECK(title_lines == 2);  // the title did not fit one line: wrapped
}

TEST_CASE("write_png stores the layout in the PNG, where a test reads it back", "[figure][png]") {
  const fs::path file = fs::temp_directory_path() / ("delaylab-layout-" + std::to_string(::getpid()) + ".png");
  write_png(lines_figure(), file);
  const std::string text = delaylab::test::read_png_itxt(file, layout_png_keyword);
  fs::remove(file);
  REQUIRE_FALSE(text.empty());
  const auto j = nlohmann::json::parse(text);
  CHECK(j["size"][0] == 1200);
  CHECK(j["legends"].size() == 1);
  CHECK(j["texts"].size() > 10);
  CHECK(text == layout_json(render_with_layout(lines_figure()).layout));
}

TEST_CASE("a heat map fits its title and labels and carries its layout", "[figure][heatmap]") {
  Heatmap m;
  m.name = "map";
  m.title = "Integral of the absolute error after a load step over the model's dead time and gain, "
            "for every predictor of the study (exact where linear)";
  m.x_label = "model dead time θ_m [s], from −30 % to +30 % of the plant's own dead time of 7.5 s (mean)";
  m.y_label = "gain factor of the design model against the plant's gain (mean, 95% CI)";
  m.value_label = "IAE after a unit load step at the process input, summed over the window (mean)";
  m.x = {1.0, 2.0, 3.0};
  m.y = {0.8, 1.0, 1.2};
  m.values = {{1.0, 2.0, 3.0}, {2.0, NaN, 4.0}, {3.0, 4.0, 5.0}};
  const RenderedFigure r = render_with_layout(m);
  CHECK(edge_ink(r.image) == 0);
  const cv::Rect image(2, 2, r.image.cols - 4, r.image.rows - 4);
  std::size_t title_lines = 0;
  for (const TextBox& t : r.layout.texts) {
    INFO(t.text);
    CHECK((t.box & image) == t.box);
    title_lines += t.panel == -1;
  }
  CHECK(title_lines == 2);
  const fs::path file = fs::temp_directory_path() / ("delaylab-heatmap-" + std::to_string(::getpid()) + ".png");
  write_png(m, file);
  const std::string text = delaylab::test::read_png_itxt(file, layout_png_keyword);
  fs::remove(file);
  CHECK(text == layout_json(r.layout));
}
