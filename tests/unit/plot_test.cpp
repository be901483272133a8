// Tests of delaylab::reports plotting: tick algorithms against hand-worked
// values, the data → pixel mapping against its formula, and rendered images by
// structure (size, not blank, a known line through the expected pixels),
// never byte for byte.
#include "detail.hpp"  // reports/src: the tick labels
#include "png_read.hpp"
#include "response_figure.hpp"

#include <delaylab/reports/heatmap.hpp>
#include <delaylab/reports/plot.hpp>

#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>
#include <png.h>
#include <tbb/task_arena.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <set>
#include <string>

namespace fs = std::filesystem;
using namespace delaylab::reports;

namespace {

constexpr double NaN = std::numeric_limits<double>::quiet_NaN();
constexpr Color red{255, 0, 0};

bool is_red(const cv::Vec3b& bgr) { return bgr[2] > 170 && bgr[1] < 110 && bgr[0] < 110; }

// Whether a pixel of the series colour lies within `radius` pixels of p.
bool red_near(const cv::Mat& img, cv::Point2d p, int radius = 2) {
  const int cx = static_cast<int>(std::lround(p.x)), cy = static_cast<int>(std::lround(p.y));
  for (int y = cy - radius; y <= cy + radius; ++y)
    for (int x = cx - radius; x <= cx + radius; ++x)
      if (x >= 0 && y >= 0 && x < img.cols && y < img.rows && is_red(img.at<cv::Vec3b>(y, x))) return true;
  return false;
}

std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i) v[i] = a + (b - a) * i / (n - 1);
  return v;
}

// One subplot with fixed ranges 0..10 × 0..10 and one red series.
Figure one_series(std::vector<double> x, std::vector<double> y) {
  Figure fig;
  fig.name = "test";
  fig.title = "A test figure";
  Axes& ax = fig.subplots.emplace_back();
  ax.x_label = "time [s]";
  ax.y_label = "y [m]";
  ax.x_range = Range{0.0, 10.0};
  ax.y_range = Range{0.0, 10.0};
  ax.legend = LegendPos::none;
  Series& s = ax.series.emplace_back();
  s.label = "y";
  s.x = std::move(x);
  s.y = std::move(y);
  s.color = red;
  return fig;
}

fs::path scratch_dir() {
  const fs::path dir = fs::temp_directory_path() / ("delaylab_plot_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

std::size_t distinct_colours(const cv::Mat& img) {
  std::set<int> seen;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      seen.insert(p[0] << 16 | p[1] << 8 | p[2]);
    }
  return seen.size();
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const PlotError& e) {
    return e.what();
  }
  return "(no PlotError)";
}

bool starts_with(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

}  // namespace

TEST_CASE("nice_ticks gives round numbers 0, 0.2, ..., 1 over 0..1", "[plot][ticks]") {
  const auto t = nice_ticks(0.0, 1.0, 6);
  // Exact decimals: 0.6 is the double nearest 0.6, not 3 × 0.2.
  CHECK(t == std::vector<double>{0.0, 0.2, 0.4, 0.6, 0.8, 1.0});
  CHECK(nice_ticks(0.0, 100.0, 5) == std::vector<double>{0.0, 20.0, 40.0, 60.0, 80.0, 100.0});
  CHECK(nice_ticks(-1.3, 2.7, 5) == std::vector<double>{-1.0, 0.0, 1.0, 2.0});
  CHECK(nice_ticks(3.0, 3.0, 5) == std::vector<double>{3.0});
  CHECK(nice_ticks(0.0, NaN, 5).empty());
}

TEST_CASE("nice_ticks: 1-2-5 steps inside the range, covering it, count near the target", "[plot][ticks]") {
  // Ranges over many magnitudes and offsets.
  for (double scale : {1e-6, 3e-3, 0.7, 1.0, 42.0, 1e5}) {
    for (double offset : {-5.3, 0.0, 0.37, 12.0}) {
      for (double span : {0.13, 1.0, 2.9, 7.7, 100.0}) {
        for (int target : {3, 5, 8}) {
          const double lo = offset * scale, hi = lo + span * scale;
          const auto t = nice_ticks(lo, hi, target);
          INFO("lo " << lo << " hi " << hi << " target " << target);
          REQUIRE(t.size() >= 2);
          CHECK(std::abs(static_cast<int>(t.size()) - target) <= target / 2 + 1);
          const double step = t[1] - t[0];
          // step = m · 10^k with m in {1, 2, 5}
          const double mant = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
          CHECK((std::abs(mant - 1) < 1e-6 || std::abs(mant - 2) < 1e-6 || std::abs(mant - 5) < 1e-6));
          for (std::size_t i = 0; i < t.size(); ++i) {
            CHECK(t[i] >= lo - 1e-9 * step);
            CHECK(t[i] <= hi + 1e-9 * step);
            CHECK(std::abs(t[i] / step - std::round(t[i] / step)) < 1e-6);  // multiples of the step
            if (i > 0) CHECK(t[i] - t[i - 1] == Approx(step).epsilon(1e-9));
          }
          CHECK(t.front() - lo < step * (1 + 1e-9));  // no gap of a whole step at either end
          CHECK(hi - t.back() < step * (1 + 1e-9));
        }
      }
    }
  }
}

TEST_CASE("log_ticks gives the decades and log_minor_ticks the 2..9 between them", "[plot][ticks]") {
  CHECK(log_ticks(1.0, 1000.0) == std::vector<double>{1.0, 10.0, 100.0, 1000.0});
  CHECK(log_ticks(0.05, 20.0) == std::vector<double>{0.1, 1.0, 10.0});
  CHECK(log_ticks(1e-3, 1e-1) == std::vector<double>{0.001, 0.01, 0.1});
  CHECK(log_ticks(2.0, 9.0).empty());
  CHECK(log_ticks(0.0, 10.0).empty());
  const auto wide = log_ticks(1e-12, 1e12);  // 25 decades: every 3rd
  CHECK(wide.size() <= 10);
  CHECK(wide.size() >= 5);
  CHECK(wide.front() == Approx(1e-12));
  const auto minor = log_minor_ticks(1.0, 100.0);
  REQUIRE(minor.size() == 16);
  CHECK(minor.front() == Approx(2.0));
  CHECK(minor[7] == Approx(9.0));
  CHECK(minor.back() == Approx(90.0));
}

TEST_CASE("to_pixel maps the range corners to the plot area corners, linearly between", "[plot][layout]") {
  PlotArea a;
  a.rect = {100, 50, 501, 201};
  a.x0 = 0;
  a.x1 = 10;
  a.y0 = -100;
  a.y1 = 100;
  CHECK(a.to_pixel(0, -100).x == Approx(100));
  CHECK(a.to_pixel(0, -100).y == Approx(250));
  CHECK(a.to_pixel(10, 100).x == Approx(600));
  CHECK(a.to_pixel(10, 100).y == Approx(50));
  CHECK(a.to_pixel(2.5, 0).x == Approx(225));
  CHECK(a.to_pixel(2.5, 0).y == Approx(150));
}

TEST_CASE("log axis mapping: decades are evenly spaced", "[plot][layout]") {
  PlotArea a;
  a.rect = {0, 0, 301, 401};
  a.x0 = 1;
  a.x1 = 1000;
  a.log_x = true;
  a.y0 = 1e-2;
  a.y1 = 1e2;
  a.log_y = true;
  CHECK(a.to_pixel(1, 1).x == Approx(0));
  CHECK(a.to_pixel(10, 1).x == Approx(100));
  CHECK(a.to_pixel(100, 1).x == Approx(200));
  CHECK(a.to_pixel(1000, 1).x == Approx(300));
  CHECK(a.to_pixel(std::sqrt(10.0), 1).x == Approx(50));
  CHECK(a.to_pixel(1, 1e-2).y == Approx(400));
  CHECK(a.to_pixel(1, 1e-1).y == Approx(300));
  CHECK(a.to_pixel(1, 1e2).y == Approx(0));
  CHECK(std::isnan(a.to_pixel(0, 1).x));
}

TEST_CASE("a straight line y = x lands on the pixels layout() predicts", "[plot][render]") {
  const Figure fig = one_series({0.0, 10.0}, {0.0, 10.0});
  const cv::Mat img = render(fig);
  const auto areas = layout(fig);
  REQUIRE(areas.size() == 1);
  const PlotArea& a = areas[0];
  CHECK(a.x0 == 0.0);
  CHECK(a.x1 == 10.0);
  for (double t = 0.25; t < 10.0; t += 0.5) {
    INFO("t = " << t);
    CHECK(red_near(img, a.to_pixel(t, t)));
    CHECK_FALSE(red_near(img, a.to_pixel(t, t + 0.8), 3));  // and nowhere near
  }
  // The expected pixel, worked out by hand from the formula in plot.hpp.
  const cv::Point2d mid = a.to_pixel(5, 5);
  CHECK(mid.x == Approx(a.rect.x + 0.5 * (a.rect.width - 1)));
  CHECK(mid.y == Approx(a.rect.y + 0.5 * (a.rect.height - 1)));
}

TEST_CASE("a straight line on a log x axis goes through the decades evenly", "[plot][render]") {
  Figure fig = one_series({1.0, 10.0, 100.0, 1000.0}, {0.0, 1.0, 2.0, 3.0});
  Axes& ax = fig.subplots[0];
  ax.log_x = true;
  ax.x_range = Range{1.0, 1000.0};
  ax.y_range = Range{0.0, 3.0};
  const cv::Mat img = render(fig);
  const PlotArea a = layout(fig)[0];
  const double d1 = a.to_pixel(10, 0).x - a.to_pixel(1, 0).x;
  const double d2 = a.to_pixel(100, 0).x - a.to_pixel(10, 0).x;
  CHECK(d1 == Approx(d2));
  CHECK(d1 == Approx((a.rect.width - 1) / 3.0));
  // log10(x) against log x is a straight line: the midpoint of each decade in log units
  for (double x : {std::sqrt(10.0), 20.0, 316.0, 700.0}) CHECK(red_near(img, a.to_pixel(x, std::log10(x))));
}

TEST_CASE("rendered PNG decodes with the declared size and is not blank", "[plot][png]") {
  Figure fig;
  fig.name = "three";
  fig.title = "Three subplots";
  fig.share_x = true;
  const auto t = linspace(0, 20, 400);
  for (int i = 0; i < 3; ++i) {
    Axes& ax = fig.subplots.emplace_back();
    ax.title = "subplot " + std::to_string(i + 1);
    ax.x_label = "time [s]";
    ax.y_label = "signal [1]";
    for (int k = 0; k < 2; ++k) {
      Series& s = ax.series.emplace_back();
      s.label = "series " + std::to_string(k);
      s.x = t;
      for (double v : t) s.y.push_back(std::sin(v * (i + 1) * 0.3 + k));
    }
  }
  const fs::path dir = scratch_dir();
  const fs::path file = dir / "three.png";
  write_png(fig, file);
  std::string why;
  const cv::Mat back = delaylab::test::read_png(file, &why);
  INFO(why);
  REQUIRE_FALSE(back.empty());
  CHECK(back.cols == 1200);
  CHECK(back.rows >= 3 * 320);
  const cv::Mat direct = render(fig);
  CHECK(back.size() == direct.size());
  CHECK(cv::norm(back, direct, cv::NORM_INF) == 0);  // lossless, colours in the right order
  CHECK(distinct_colours(back) > 100);  // anti-aliased lines and text in several colours

  // Every plot area has drawn pixels, and shares the x range.
  const auto areas = layout(fig);
  REQUIRE(areas.size() == 3);
  for (const PlotArea& a : areas) {
    cv::Mat grey;
    cv::cvtColor(back(a.rect), grey, cv::COLOR_BGR2GRAY);
    CHECK(cv::countNonZero(grey < 250) > a.rect.area() / 100);
    CHECK(a.x0 == areas[0].x0);
    CHECK(a.x1 == areas[0].x1);
    CHECK(a.rect.x == areas[0].rect.x);
    CHECK(a.rect.width == areas[0].rect.width);
    CHECK(a.rect.height == areas[0].rect.height);
  }
  CHECK(areas[0].rect.y + areas[0].rect.height < areas[1].rect.y);
  fs::remove_all(dir);
}

TEST_CASE("PNG encoding is lossless for grey, BGR and BGRA images, also of a region, and refuses others",
          "[plot][png]") {
  // Noise, so that every filter and match length of the encoder is exercised.
  cv::Mat bgra(37, 53, CV_8UC4);
  cv::randu(bgra, 0, 256);
  bgra.forEach<cv::Vec4b>([](cv::Vec4b& p, const int*) { p[3] = 255; });  // opaque: decodes to itself
  cv::Mat bgr, grey;
  cv::cvtColor(bgra, bgr, cv::COLOR_BGRA2BGR);
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  const cv::Mat region = bgr(cv::Rect(5, 3, 31, 20));  // rows not contiguous
  const fs::path dir = scratch_dir() / "lossless";
  struct Case {
    const char* name;
    cv::Mat image, expected;
  };
  cv::Mat grey_as_bgr;
  cv::cvtColor(grey, grey_as_bgr, cv::COLOR_GRAY2BGR);
  for (const Case& c : {Case{"bgr", bgr, bgr}, Case{"grey", grey, grey_as_bgr}, Case{"bgra", bgra, bgr},
                        Case{"region", region, region.clone()}}) {
    INFO(c.name);
    const fs::path file = dir / (std::string(c.name) + ".png");
    write_png(c.image, file, c.name);
    std::string why;
    const cv::Mat back = delaylab::test::read_png(file, &why);
    INFO(why);
    REQUIRE(back.size() == c.expected.size());
    CHECK(cv::norm(back, c.expected, cv::NORM_INF) == 0);
  }
  CHECK_THAT(error_of([&] { (void)encode_png(cv::Mat(4, 4, CV_16UC3, cv::Scalar::all(0)), "deep"); }),
             Catch::Contains("plot 'deep': PNG output needs an 8-bit image"));
  CHECK_THAT(error_of([&] { (void)encode_png(cv::Mat(4, 4, CV_8UC2, cv::Scalar::all(0)), "two"); }),
             Catch::Contains("plot 'two': PNG output needs 1, 3 or 4 channels, not 2"));
  CHECK_THAT(error_of([&] { (void)encode_png(cv::Mat(), "none"); }), Catch::Contains("cannot encode an empty image"));
  fs::remove_all(dir);
}

namespace {
// A PNG's pixels in its own format (grey, BGR or BGRA, alpha as it is), by
// libpng's reader from memory.
cv::Mat decode_as(const std::vector<unsigned char>& png, int channels, std::string& why) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&image, png.data(), png.size())) return why = image.message, cv::Mat();
  image.format = channels == 1 ? PNG_FORMAT_GRAY : channels == 3 ? PNG_FORMAT_BGR : PNG_FORMAT_BGRA;
  cv::Mat out(static_cast<int>(image.height), static_cast<int>(image.width), CV_8UC(channels));
  if (!png_image_finish_read(&image, nullptr, out.data, static_cast<png_int_32>(out.step[0]), nullptr))
    return why = image.message, png_image_free(&image), cv::Mat();
  return out;
}
}  // namespace

TEST_CASE("PNG encoding in bands: every pixel back, alpha and grey too, at every size around a band's edge, "
          "the same bytes on any number of threads", "[plot][png]") {
  // The encoder deflates bands of 64 rows in parallel and joins them
  // (reports/src/png.cpp): flat rows and noise, so that runs cross the bands'
  // edges and the flushes between them.
  cv::RNG rng(29);
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(1, 200), cv::Size(300, 1), cv::Size(65, 63), cv::Size(17, 64),
                              cv::Size(129, 65), cv::Size(200, 128), cv::Size(640, 129), cv::Size(1200, 800)})
    for (const int channels : {1, 3, 4}) {
      INFO(size.width << " × " << size.height << ", " << channels << " channel(s)");
      cv::Mat image(size, CV_8UC(channels), cv::Scalar::all(255));
      cv::Mat noisy = image(cv::Rect(0, size.height / 3, size.width, std::max(1, size.height / 3)));
      rng.fill(noisy, cv::RNG::UNIFORM, 0, 256);
      cv::line(image, {0, 0}, {size.width, size.height}, cv::Scalar(40, 90, 200, 128), 3, cv::LINE_AA);
      std::vector<unsigned char> one, two;
      tbb::task_arena(1).execute([&] { one = encode_png(image, "bands", "{\"size\": [1, 1]}"); });
      tbb::task_arena(2).execute([&] { two = encode_png(image, "bands", "{\"size\": [1, 1]}"); });
      CHECK(one == two);
      std::string why;
      const cv::Mat back = decode_as(one, channels, why);
      INFO(why);
      REQUIRE(back.size() == image.size());
      CHECK(cv::norm(back, image, cv::NORM_INF) == 0);
    }
  // the layout chunk is found before the image data, as index.html reads it
  const fs::path file = scratch_dir() / "bands" / "layout.png";
  write_png(cv::Mat(130, 90, CV_8UC3, cv::Scalar(1, 2, 3)), file, "bands", "{\"size\": [90, 130]}");
  CHECK(read_layout_json(file) == "{\"size\": [90, 130]}");
  fs::remove_all(file.parent_path());
}

TEST_CASE("atomic write leaves the final file and no temporary file", "[plot][png]") {
  const fs::path dir = scratch_dir() / "atomic" / "nested";  // parent folders are created
  const fs::path file = dir / "fig.png";
  const Figure fig = one_series({0, 10}, {0, 10});
  write_png(fig, file);
  write_png(fig, file);  // over an existing file
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  CHECK(names == std::vector<std::string>{"fig.png"});
  CHECK(fs::file_size(file) > 1000);
  // A path that cannot be written: an error naming the plot, nothing left behind.
  const fs::path blocked = dir / "fig.png" / "under_a_file.png";
  const std::string msg = error_of([&] { write_png(fig, blocked); });
  CHECK(starts_with(msg, "plot 'test': "));
  names.clear();
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  CHECK(names == std::vector<std::string>{"fig.png"});
  fs::remove_all(scratch_dir());
}

TEST_CASE("text renders: the title band has dark pixels, Unicode glyphs are distinct", "[plot][text]") {
  Figure fig = one_series({0, 10}, {0, 10});
  fig.title = "Response of ŷ to ξ, α = 0.5 m²";
  const cv::Rect title_band(0, 0, fig.width_px, layout(fig)[0].rect.y - 20);
  cv::Mat grey;
  cv::cvtColor(render(fig)(title_band), grey, cv::COLOR_BGR2GRAY);
  const cv::Mat ink = grey < 110;
  CHECK(cv::countNonZero(ink) > 200);
  const cv::Moments mo = cv::moments(ink, true);
  CHECK(mo.m10 / mo.m00 == Approx(fig.width_px / 2.0).margin(20));  // centred
  // Missing glyphs would all draw the same box: ξ and α must differ.
  fig.title = "ξ";
  const cv::Mat xi = render(fig)(title_band).clone();
  fig.title = "α";
  const cv::Mat alpha = render(fig)(title_band).clone();
  cv::Mat diff;
  cv::absdiff(xi, alpha, diff);
  cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
  CHECK(cv::countNonZero(diff > 60) > 10);
}

TEST_CASE("NaN breaks the line", "[plot][render]") {
  auto x = linspace(0, 10, 101);
  std::vector<double> y(x.size(), 5.0);
  for (std::size_t i = 40; i <= 60; ++i) y[i] = NaN;  // x in [4, 6]
  const Figure fig = one_series(x, y);
  const cv::Mat img = render(fig);
  const PlotArea a = layout(fig)[0];
  CHECK(red_near(img, a.to_pixel(2, 5)));
  CHECK(red_near(img, a.to_pixel(8, 5)));
  CHECK_FALSE(red_near(img, a.to_pixel(5, 5)));
  CHECK_FALSE(red_near(img, a.to_pixel(4.5, 5)));
}

TEST_CASE("step drawing holds each value until the next sample", "[plot][render]") {
  Figure fig = one_series({0, 5, 10}, {2, 8, 8});
  const PlotArea a = layout(fig)[0];
  const cv::Mat line = render(fig);
  fig.subplots[0].series[0].step = true;
  const cv::Mat step = render(fig);
  CHECK(red_near(line, a.to_pixel(2.5, 5)));  // interpolated
  CHECK_FALSE(red_near(step, a.to_pixel(2.5, 5)));
  CHECK(red_near(step, a.to_pixel(2.5, 2)));  // held
  CHECK(red_near(step, a.to_pixel(5, 5)));    // the jump at x = 5
  CHECK(red_near(step, a.to_pixel(7.5, 8)));
}

TEST_CASE("dashed lines have gaps", "[plot][render]") {
  Figure fig = one_series({0, 10}, {5, 5});
  fig.subplots[0].series[0].style = LineStyle::dashed;
  const cv::Mat img = render(fig);
  const PlotArea a = layout(fig)[0];
  const int row = static_cast<int>(std::lround(a.to_pixel(0, 5).y));
  int on = 0, off = 0;
  for (int x = a.rect.x + 2; x < a.rect.x + a.rect.width - 2; ++x)
    (is_red(img.at<cv::Vec3b>(row, x)) ? on : off) += 1;
  CHECK(on > a.rect.width / 3);
  CHECK(off > a.rect.width / 6);
}

TEST_CASE("a legend placed beside lines through points 1e300 outside the range: the figure is drawn", "[plot][render]") {
  // the legend's placement samples each drawn segment; a segment 1e299 px
  // long once had no int length, and the sampling never ended (a diverged
  // run's trace, issue 16's last hang)
  for (const auto style : {LineStyle::solid, LineStyle::dashed}) {
    Figure fig = one_series({0, 2, 4, 6, 8, 10}, {5, 1e300, 5, -1e300, 5, 1e17});
    fig.subplots[0].series[0].style = style;
    fig.subplots[0].legend = LegendPos::best;
    const cv::Mat img = render(fig);
    CHECK(img.rows > 0);
  }
}

TEST_CASE("a band changes the pixels between lo and hi only", "[plot][render]") {
  const auto x = linspace(0, 10, 50);
  Figure fig = one_series(x, std::vector<double>(x.size(), 5.0));
  fig.subplots[0].y_range = Range{0.0, 10.0};
  const cv::Mat plain = render(fig);
  Series& s = fig.subplots[0].series[0];
  s.band_lo.assign(x.size(), 3.0);
  s.band_hi.assign(x.size(), 7.0);
  const cv::Mat banded = render(fig);
  const PlotArea a = layout(fig)[0];
  for (double xv : {1.3, 4.7, 8.9}) {
    INFO("x = " << xv);
    for (double yv : {3.5, 4.2, 6.1, 6.7}) {
      const cv::Point2d p = a.to_pixel(xv, yv);
      const cv::Vec3b before = plain.at<cv::Vec3b>(cv::Point(p)), after = banded.at<cv::Vec3b>(cv::Point(p));
      CHECK(before != after);
      // Semi-transparent red over white: reddish, lighter than the line.
      CHECK(after[2] > after[1] + 20);
      CHECK(after[1] > 100);
    }
    for (double yv : {1.0, 2.5, 7.5, 9.0}) {
      const cv::Point2d p = a.to_pixel(xv, yv);
      CHECK(plain.at<cv::Vec3b>(cv::Point(p)) == banded.at<cv::Vec3b>(cv::Point(p)));
    }
  }
}

TEST_CASE("PlotError names the plot: empty data, all NaN, mismatched lengths, log over non-positive", "[plot][errors]") {
  Figure fig;
  fig.name = "fig4";
  CHECK(starts_with(error_of([&] { (void)render(fig); }), "plot 'fig4': "));  // no subplots

  fig.subplots.emplace_back();
  CHECK(starts_with(error_of([&] { (void)render(fig); }), "plot 'fig4': "));  // no series

  Series& s = fig.subplots[0].series.emplace_back();
  s.label = "KFP";
  const std::string empty = error_of([&] { (void)render(fig); });
  CHECK(starts_with(empty, "plot 'fig4': "));
  CHECK(empty.find("no data") != std::string::npos);

  s.x = {0, 1, 2};
  s.y = {0, 1};
  const std::string mismatch = error_of([&] { (void)render(fig); });
  CHECK(starts_with(mismatch, "plot 'fig4': "));
  CHECK(mismatch.find("KFP") != std::string::npos);
  CHECK(mismatch.find("3") != std::string::npos);

  s.y = {NaN, NaN, NaN};
  const std::string all_nan = error_of([&] { (void)render(fig); });
  CHECK(starts_with(all_nan, "plot 'fig4': "));
  CHECK(all_nan.find("NaN") != std::string::npos);

  s.x = {1, 2, 3, 0, 5};
  s.y = {1, 2, 3, 4, 5};
  fig.subplots[0].log_x = true;
  const std::string log = error_of([&] { (void)layout(fig); });
  CHECK(starts_with(log, "plot 'fig4': log x axis needs positive values, got 0 at index 3"));

  fig.subplots[0].log_x = false;
  fig.subplots[0].log_y = true;
  s.y = {1, 2, -3, 4, 5};
  CHECK(starts_with(error_of([&] { (void)render(fig); }),
                    "plot 'fig4': log y axis needs positive values, got -3 at index 2"));

  fig.subplots[0].log_y = false;
  s.band_lo = {0, 0};
  s.band_hi = {1, 1};
  CHECK(starts_with(error_of([&] { (void)render(fig); }), "plot 'fig4': "));  // band of the wrong length

  s.band_lo.clear();
  s.band_hi.clear();
  fig.subplots[0].x_range = Range{2.0, 1.0};
  CHECK(starts_with(error_of([&] { (void)render(fig); }), "plot 'fig4': "));  // inverted range

  fig.subplots[0].x_range.reset();
  CHECK_NOTHROW(render(fig));
}

TEST_CASE("random data, NaN, infinities and extreme magnitudes: a figure or a PlotError, nothing else", "[plot][errors]") {
  std::mt19937 rng(20240611);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double specials[] = {NaN, std::numeric_limits<double>::infinity(), -1e300, 1e300, 0.0, -0.0, 1e-300, -5.0};
  int rendered = 0;
  for (int trial = 0; trial < 60; ++trial) {
    Figure fig;
    fig.name = "random" + std::to_string(trial);
    fig.width_px = 400;
    fig.subplot_height_px = 200;
    fig.share_x = trial % 2 == 0;
    const int rows = 1 + trial % 3;
    for (int r = 0; r < rows; ++r) {
      Axes& ax = fig.subplots.emplace_back();
      ax.log_x = fig.share_x ? trial % 4 == 0 : unit(rng) < 0.3;
      ax.log_y = unit(rng) < 0.3;
      if (unit(rng) < 0.2) ax.y_range = Range{-std::pow(10.0, 20 * unit(rng) - 10), std::pow(10.0, 20 * unit(rng) - 10)};
      const int n = static_cast<int>(unit(rng) * 50);
      Series& s = ax.series.emplace_back();
      s.step = unit(rng) < 0.5;
      s.style = unit(rng) < 0.5 ? LineStyle::dashed : LineStyle::solid;
      s.markers = unit(rng) < 0.3;
      const double scale = std::pow(10.0, 600 * unit(rng) - 300);
      for (int i = 0; i < n; ++i) {
        s.x.push_back(unit(rng) < 0.05 ? specials[rng() % 8] : (i + unit(rng)) * scale);
        s.y.push_back(unit(rng) < 0.1 ? specials[rng() % 8] : (unit(rng) - 0.3) * scale);
      }
      if (unit(rng) < 0.4)
        for (int i = 0; i < n; ++i) {
          s.band_lo.push_back(s.y[i] - scale);
          s.band_hi.push_back(s.y[i] + scale);
        }
    }
    try {
      const cv::Mat img = render(fig);
      CHECK(img.cols == 400);
      ++rendered;
    } catch (const PlotError& e) {
      CHECK(starts_with(e.what(), "plot '" + fig.name + "': "));
    }
  }
  CHECK(rendered > 5);
}

namespace {

Heatmap small_map() {
  Heatmap m;
  m.name = "sweep";
  m.title = "IAE over delay and gain";
  m.x_label = "delay d [samples]";
  m.y_label = "gain K [1]";
  m.value_label = "IAE [m·s]";
  m.x = {1, 2, 3, 4};
  m.y = {0.1, 0.2, 0.3};
  m.values = {{1.0, 2.0, 3.0, 4.0}, {2.0, NaN, 4.0, 5.0}, {3.0, 4.0, 5.0, 9.0}};
  return m;
}

bool close(const cv::Vec3b& bgr, Color c, int tol = 3) {
  return std::abs(bgr[2] - c.r) <= tol && std::abs(bgr[1] - c.g) <= tol && std::abs(bgr[0] - c.b) <= tol;
}

}  // namespace

TEST_CASE("heatmap renders with its size, viridis cells, a colour bar and grey NaN cells", "[plot][heatmap]") {
  const Heatmap m = small_map();
  const cv::Mat img = render(m);
  CHECK(img.cols == 900);
  CHECK(img.rows == 700);
  CHECK(img.type() == CV_8UC3);
  const HeatmapLayout g = layout(m);
  CHECK(g.v0 == 1.0);
  CHECK(g.v1 == 9.0);

  // Cells, sampled below the centred annotation.
  auto cell = [&](std::size_t ix, std::size_t iy) {
    const cv::Point2d p = g.cells.to_pixel(m.x[ix], m.y[iy]);
    return img.at<cv::Vec3b>(static_cast<int>(p.y) + 30, static_cast<int>(p.x));
  };
  CHECK(close(cell(0, 0), viridis(0.0)));
  CHECK(close(cell(3, 2), viridis(1.0)));
  CHECK(close(cell(2, 1), viridis((4.0 - 1.0) / 8.0)));
  CHECK(close(cell(1, 1), heatmap_nan_color, 0));

  // Colour bar: v1 at the top, v0 at the bottom.
  const cv::Rect& bar = g.colorbar;
  REQUIRE(bar.width > 5);
  REQUIRE(bar.height > 100);
  CHECK((bar & cv::Rect(0, 0, img.cols, img.rows)) == bar);
  CHECK(bar.x > g.cells.rect.x + g.cells.rect.width);
  const int cx = bar.x + bar.width / 2;
  CHECK(close(img.at<cv::Vec3b>(bar.y, cx), viridis(1.0)));
  CHECK(close(img.at<cv::Vec3b>(bar.y + bar.height - 1, cx), viridis(0.0)));
  CHECK(close(img.at<cv::Vec3b>(bar.y + bar.height / 2, cx), viridis(0.5), 6));

  // Annotations: the cells hold text (dark or white pixels at the centre).
  const cv::Point2d c = g.cells.to_pixel(m.x[0], m.y[0]);
  const cv::Rect around(static_cast<int>(c.x) - 15, static_cast<int>(c.y) - 10, 30, 20);
  CHECK(distinct_colours(img(around)) > 5);
}

TEST_CASE("heatmap errors name the plot", "[plot][heatmap][errors]") {
  Heatmap m = small_map();
  m.values[1].pop_back();
  CHECK(starts_with(error_of([&] { (void)render(m); }), "plot 'sweep': row 1 of values has 3 entries"));
  m = small_map();
  m.x.clear();
  m.values.clear();
  CHECK(starts_with(error_of([&] { (void)render(m); }), "plot 'sweep': empty grid"));
  m = small_map();
  m.x = {1, 3, 2, 4};
  CHECK(starts_with(error_of([&] { (void)render(m); }), "plot 'sweep': x values must be strictly increasing"));
  m = small_map();
  m.log_y = true;
  m.y = {0.0, 0.2, 0.3};
  CHECK(starts_with(error_of([&] { (void)render(m); }), "plot 'sweep': log y axis needs positive values, got 0 at index 0"));
  m = small_map();
  for (auto& row : m.values)
    for (double& v : row) v = NaN;
  CHECK(starts_with(error_of([&] { (void)render(m); }), "plot 'sweep': no finite values"));
}

TEST_CASE("heatmap on log axes: cells of a log-spaced sweep are equally wide", "[plot][heatmap]") {
  Heatmap m = small_map();
  m.x = {0.01, 0.1, 1, 10};
  m.log_x = true;
  const HeatmapLayout g = layout(m);
  const double w1 = g.cells.to_pixel(0.1, 0.1).x - g.cells.to_pixel(0.01, 0.1).x;
  const double w2 = g.cells.to_pixel(10, 0.1).x - g.cells.to_pixel(1, 0.1).x;
  CHECK(w1 == Approx(w2));
  CHECK(g.cells.to_pixel(0.01, 0.1).x - g.cells.rect.x == Approx(w1 / 2).margin(1));
  CHECK(render(m).cols == 900);
}

// Not a check: writes sample images for people to look at. Run with
//   test_plot "[.samples]"
TEST_CASE("write sample PNGs to out/plot-samples", "[.samples]") {
  const fs::path dir = fs::path(DELAYLAB_SOURCE_DIR) / "out" / "plot-samples";
  const int n = 2000;
  const auto t = linspace(0, 200, n);
  Figure fig = delaylab::test::response_layout(
      "sample_response", "Step response with a 7-sample delay: Kalman filter predictor vs Smith predictor");
  Axes &y = fig.subplots[0], &u = fig.subplots[1], &e = fig.subplots[2];
  Series sp{.label = "set point r", .x = t, .y = {}, .color = Color{0, 0, 0}, .style = LineStyle::dashed, .width = 1.5};
  Series kfp{.label = "y (KFP)", .x = t, .y = {}};
  Series smith{.label = "y (Smith)", .x = t, .y = {}};
  Series yhat{.label = "ŷ (KFP), 95 % band", .x = t, .y = {}, .style = LineStyle::dotted, .width = 2.0};
  Series uk{.label = "u (KFP)", .x = t, .y = {}, .step = true};
  Series us{.label = "u (Smith)", .x = t, .y = {}, .step = true};
  Series ek{.label = "KFP", .x = t, .y = {}};
  Series es{.label = "Smith", .x = t, .y = {}};
  for (int i = 0; i < n; ++i) {
    const double tt = t[i];
    const double r = tt < 20 ? 0.0 : (tt < 120 ? 1.0 : 0.5);
    const double resp1 = r == 0.0 ? 0.0 : r * (1 - std::exp(-(tt - 20) / 8.0) * std::cos((tt - 20) * 0.3));
    const double resp2 = r == 0.0 ? 0.0 : r * (1 - std::exp(-(tt - 20) / 14.0));
    const double noise = 0.012 * std::sin(tt * 1.7) + 0.008 * std::cos(tt * 3.3 + 1.0);
    sp.y.push_back(r);
    kfp.y.push_back(resp1 + noise);
    smith.y.push_back(resp2 + noise * 1.4);
    yhat.y.push_back(resp1 + 0.5 * noise);
    yhat.band_lo.push_back(resp1 - 0.08 - 0.04 * std::exp(-tt / 40));
    yhat.band_hi.push_back(resp1 + 0.08 + 0.04 * std::exp(-tt / 40));
    const bool hold = i % 10 != 0 && i > 0;
    uk.y.push_back(hold ? uk.y.back() : 2.0 * r + 0.3 * std::exp(-std::abs(tt - 20) / 5) + noise);
    us.y.push_back(hold ? us.y.back() : 1.8 * r + noise);
    ek.y.push_back(0.002 + 0.05 * std::exp(-tt / 30) * (1.1 + std::sin(tt)));
    es.y.push_back(0.004 + 0.2 * std::exp(-tt / 50) * (1.1 + std::cos(tt * 0.7)));
  }
  for (int i = 1200; i < 1260; ++i) smith.y[i] = NaN;  // a gap: NaN breaks the line
  y.series = {sp, kfp, smith, yhat};
  u.series = {uk, us};
  e.series = {ek, es};
  write_png(fig, dir / "response.png");

  Heatmap m;
  m.name = "sample_heatmap";
  m.title = "IAE of the KFP over delay and controller gain";
  m.x_label = "delay d [samples]";
  m.y_label = "proportional gain K [1]";
  m.value_label = "IAE [m·s]";
  for (int d = 1; d <= 10; ++d) m.x.push_back(d);
  m.y = {0.1, 0.2, 0.3, 0.5, 0.8, 1.0, 1.5};
  m.log_y = true;
  for (double k : m.y) {
    auto& row = m.values.emplace_back();
    for (double d : m.x) row.push_back(k * d > 9 ? NaN : 2.0 + d * 0.4 / k + k * d * d * 0.1);
  }
  write_png(m, dir / "heatmap.png");

  Figure bode;
  bode.name = "sample_bode";
  bode.title = "Frequency response magnitude";
  Axes& b = bode.subplots.emplace_back();
  b.x_label = "angular frequency ω [rad/s]";
  b.y_label = "|G(jω)| [1]";
  b.log_x = true;
  b.log_y = true;
  Series g1{.label = "G₁: τ = 1 s", .x = {}, .y = {}};
  Series g2{.label = "G₂: τ = 10 s", .x = {}, .y = {}, .markers = false};
  for (double w = 1e-3; w <= 1e2; w *= 1.05) {
    g1.x.push_back(w);
    g1.y.push_back(1.0 / std::sqrt(1 + w * w));
    g2.x.push_back(w);
    g2.y.push_back(1.0 / std::sqrt(1 + 100 * w * w));
  }
  b.series = {g1, g2};
  bode.subplot_height_px = 450;
  write_png(bode, dir / "bode.png");
  CHECK(fs::exists(dir / "bode.png"));
}

TEST_CASE("a log x axis ends at its data: the points at its lower end stay in the y range", "[plot][layout]") {
  // 10^log10(0.2) is 0.20000000000000004: limits computed through log10 left
  // x = 0.2 outside the axis, and its point out of the y range taken in view
  Figure fig;
  fig.name = "log_ends";
  Axes& ax = fig.subplots.emplace_back();
  ax.log_x = true;
  Series& s = ax.series.emplace_back();
  s.x = {0.2, 0.4, 0.6, 0.8, 1.0};
  s.y = {5.0, 1.0, 1.1, 1.2, 1.3};  // the largest value at the lower end
  const PlotArea a = layout(fig)[0];
  CHECK(a.x0 == 0.2);
  CHECK(a.x1 == 1.0);
  CHECK(a.y1 > 5.0);
  ax.log_y = true;  // the same on a log y axis
  CHECK(layout(fig)[0].y1 > 5.0);
}

TEST_CASE("share_y gives subplots one y range, the union of what each shows", "[plot][layout]") {
  Figure fig;
  fig.name = "shared";
  for (double top : {1.0, 3.0}) {
    Axes& ax = fig.subplots.emplace_back();
    Series& s = ax.series.emplace_back();
    s.x = {0.0, 1.0};
    s.y = {0.5, top};
  }
  auto areas = layout(fig);
  CHECK(areas[0].y1 < areas[1].y1);  // each its own
  fig.share_y = true;
  areas = layout(fig);
  CHECK(areas[0].y0 == areas[1].y0);
  CHECK(areas[0].y1 == areas[1].y1);
  CHECK(areas[0].y1 > 3.0);
  CHECK(areas[0].y0 < 0.5);
  fig.subplots[1].y_range = Range{0.0, 10.0};  // a fixed range stays its own
  areas = layout(fig);
  CHECK(areas[1].y1 == 10.0);
  CHECK(areas[0].y1 < 3.5);
  fig.subplots[1].y_range.reset();
  fig.subplots[1].log_y = true;
  CHECK_THAT(error_of([&] { (void)layout(fig); }), Catch::Contains("share_y needs every subplot to have the same log_y"));
}

TEST_CASE("log axes label their ends as well as the decades", "[plot][ticks]") {
  using delaylab::reports::detail::axis_ticks;
  auto has = [](const detail::AxisTicks& t, double v, const std::string& label) {
    for (std::size_t i = 0; i < t.major.size(); ++i)
      if (std::abs(t.major[i] / v - 1) < 1e-9) return t.labels[i] == label;
    return false;
  };
  // 0.00048 … 0.62: the decades 0.001, 0.01, 0.1, and both ends
  const auto t = axis_ticks(0.00048, 0.62, true, 6);
  CHECK(has(t, 0.001, "0.001"));
  CHECK(has(t, 0.1, "0.1"));
  CHECK(has(t, 0.00048, "0.00048"));
  CHECK(has(t, 0.62, "0.62"));
  // ends on a decade, or close to one, add nothing
  const auto d = axis_ticks(1e-4, 100.0, true, 6);
  CHECK(d.major.size() == 7);
  CHECK(d.labels.front() == "10\u207B\u2074");
  const auto near = axis_ticks(0.0095, 95.0, true, 6);  // 0.0095 is next to 0.01
  CHECK(std::none_of(near.major.begin(), near.major.end(), [](double v) { return std::abs(v - 0.0095) < 1e-12; }));
  CHECK(has(near, 95.0, "95"));
  // far from 1: written m × 10^k
  const auto small = axis_ticks(3.2e-7, 0.05, true, 6);
  CHECK(has(small, 3.2e-7, "3.2\u00D710\u207B\u2077"));
  // under two decades, the 1-2-5 ticks and the ends
  const auto narrow = axis_ticks(0.13, 0.93, true, 6);
  CHECK(has(narrow, 0.13, "0.13"));
  CHECK(has(narrow, 0.2, "0.2"));
  CHECK(has(narrow, 0.5, "0.5"));
  CHECK(has(narrow, 0.93, "0.93"));
  // a linear axis is untouched
  CHECK(axis_ticks(0.37, 0.93, false, 6).major.front() == Approx(0.4));
}
