// The figures a user gets, through the CLI: every shipped experiment's
// figures have no text touching an edge or running into another panel and
// no legend over data (checked by the layout each PNG carries, measured by
// the drawing code, and by the pixels); a point that could not be drawn is
// marked and explained; an exact value is not labelled as an estimate; a
// spectral radius is drawn against 1; wide tables scroll.
#include "cli_support.hpp"
#include "png_read.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

using namespace delaylab::test;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

cv::Rect rect(const json& b) { return {b[0].get<int>(), b[1].get<int>(), b[2].get<int>(), b[3].get<int>()}; }

std::string show(const cv::Rect& r) {
  return "[" + std::to_string(r.x) + ", " + std::to_string(r.y) + ", " + std::to_string(r.width) + ", " +
         std::to_string(r.height) + "]";
}

// The layout stored in a figure's PNG (plot.hpp: layout_json).
json layout_of(const fs::path& png) {
  const std::string text = read_png_itxt(png, "delaylab:layout");
  return text.empty() ? json() : json::parse(text);
}

// Pixels of a legend's box, its border and entries aside, that are not the
// background: data under its 88 % opaque fill shows as a coloured or darker
// pixel, a grid line only as a light neutral grey.
int covered_pixels(const cv::Mat& img, const json& legend) {
  const cv::Rect box = rect(legend["box"]);
  std::vector<cv::Rect> entries;
  for (const auto& e : legend["entries"]) entries.push_back(rect(e));
  int n = 0;
  for (int y = box.y + 2; y < box.y + box.height - 2; ++y)
    for (int x = box.x + 2; x < box.x + box.width - 2; ++x) {
      if (std::any_of(entries.begin(), entries.end(), [&](const cv::Rect& e) {
            return x >= e.x - 2 && x < e.x + e.width + 2 && y >= e.y - 2 && y < e.y + e.height + 2;
          }))
        continue;
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      const int lo = std::min({p[0], p[1], p[2]}), hi = std::max({p[0], p[1], p[2]});
      n += hi - lo > 1 || lo < 249;
    }
  return n;
}

// What is wrong with one figure, each problem a line naming it.
std::vector<std::string> problems_of(const fs::path& png) {
  std::vector<std::string> out;
  const std::string name = png.parent_path().filename().string() + "/" + png.filename().string();
  const cv::Mat img = read_png(png);
  const json l = layout_of(png);
  if (img.empty() || l.is_null()) return {name + ": no image or no layout in the PNG"};
  if (l["size"][0] != img.cols || l["size"][1] != img.rows) out.push_back(name + ": the layout is of another size");
  // the outermost rows and columns are blank: nothing runs off the image
  int edge = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      if (x < 2 || y < 2 || x >= img.cols - 2 || y >= img.rows - 2) {
        const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
        edge += p[0] < 245 || p[1] < 245 || p[2] < 245;
      }
  if (edge > 0) out.push_back(name + ": " + std::to_string(edge) + " pixel(s) of ink on the image's edge");
  const cv::Rect inner(2, 2, img.cols - 4, img.rows - 4);
  std::vector<std::pair<cv::Rect, std::string>> texts;
  for (const auto& t : l["texts"]) {
    const cv::Rect b = rect(t["box"]);
    const std::string what = name + ": '" + t["text"].get<std::string>() + "' " + show(b);
    if ((b & inner) != b) out.push_back(what + " touches the image's edge");
    if (const int p = t["panel"].get<int>(); p >= 0) {
      const cv::Rect band = rect(l["panels"][static_cast<std::size_t>(p)]);
      if (b.y < band.y || b.y + b.height > band.y + band.height)
        out.push_back(what + " runs out of its panel " + show(band));
    }
    for (const auto& [other, text] : texts)
      if ((b & other).area() > 0) out.push_back(what + " overlaps '" + text + "' " + show(other));
    texts.emplace_back(b, t["text"].get<std::string>());
  }
  for (const auto& legend : l["legends"]) {
    const cv::Rect box = rect(legend["box"]);
    if ((box & inner) != box) out.push_back(name + ": a legend " + show(box) + " runs off the image");
    const cv::Rect band = rect(l["panels"][legend["panel"].get<std::size_t>()]);
    if ((box & band) != box) out.push_back(name + ": a legend " + show(box) + " runs out of its panel " + show(band));
    if (!legend["outside"].get<bool>()) {
      const cv::Rect area = rect(l["areas"][legend["panel"].get<std::size_t>()]);
      if ((box & area) != box) out.push_back(name + ": a legend " + show(box) + " leaves its plot area " + show(area));
    }
    if (const int n = covered_pixels(img, legend); n > 0)
      out.push_back(name + ": a legend " + show(box) + " covers " + std::to_string(n) + " pixel(s) of data");
  }
  return out;
}

// The tables of a page, and how many of them sit in a scrolling box.
std::pair<std::size_t, std::size_t> tables_in_scroll_boxes(const std::string& html) {
  const std::string box = "<div class=wide>";
  std::size_t tables = 0, boxed = 0;
  for (std::size_t at = html.find("<table"); at != std::string::npos; at = html.find("<table", at + 1)) {
    ++tables;
    boxed += at >= box.size() && html.compare(at - box.size(), box.size(), box) == 0;
  }
  return {tables, boxed};
}

}  // namespace

TEST_CASE("every shipped figure: no text touches an edge or another panel's, no legend covers data, and front-page tables scroll",
          "[figures][shipped]") {
  Scratch s("shipped-figures");
  std::size_t figures = 0;
  std::vector<std::string> problems;
  for (const std::string folder : {"walgama1989", "examples", "studies", "batch"}) {
    const fs::path out = s.dir / folder;
    const CliResult r = run_cli(s, "suite '" + std::string(DELAYLAB_SOURCE_DIR) + "/experiments/" + folder +
                                       "' --out '" + out.string() + "' -q");
    INFO(r.err);
    REQUIRE(r.code == 0);
    // the front page's tables scroll within the page, as a run's do
    const std::string front = slurp(out / "index.html");
    const auto [tables, boxed] = tables_in_scroll_boxes(front);
    CHECK(tables >= 1);
    CHECK(boxed == tables);
    for (const auto& e : fs::recursive_directory_iterator(out))
      if (e.path().extension() == ".png") {
        ++figures;
        const auto p = problems_of(e.path());
        problems.insert(problems.end(), p.begin(), p.end());
      }
  }
  CHECK(figures > 60);
  std::string all;
  for (const auto& p : problems) all += p + "\n";
  INFO(all);
  CHECK(problems.empty());
}

TEST_CASE("an unstable cell's point is marked on the axis, its CSV row kept, and the caption says why",
          "[figures][missing]") {
  Scratch s("unstable-point");
  const std::string text =
      std::string("[experiment]\nname = \"gains\"\nsamples = 300\nmethod = \"exact\"\n") +
      first_order_plant + "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.01\n" +
      "\n[predictor]\nplugin = \"smith\"\n\n[controller]\n" + pi_controller + "\n" + setpoint_step +
      "\n[grid]\n\"controller.kp\" = [-0.5, -1.0, -1.36, -15.0]\n"
      "\n[[plot]]\nname = \"var-e\"\nkind = \"metric_vs_param\"\nmetric = \"exact_var_e\"\nx = \"controller.kp\"\n";
  const ExperimentRun r = run_experiment_text(s, "gains", text);
  INFO(r.err);
  REQUIRE(r.code == 0);
  REQUIRE(r.summary.contains("exact"));
  REQUIRE(r.summary["exact"]["unstable_cells"] == 1);
  // the data file keeps the cell, without a value
  CHECK_THAT(slurp(r.out / "var-e.csv"), Catch::Contains("-15,nan,nan"));
  const json l = layout_of(r.out / "var-e.png");
  REQUIRE_FALSE(l.is_null());
  REQUIRE(l["notes"].size() >= 1);
  std::string notes;
  for (const auto& n : l["notes"]) notes += n.get<std::string>() + "\n";
  CHECK_THAT(notes, Catch::Contains("× on the bottom edge") && Catch::Contains("x = −15") &&
                        Catch::Contains("unstable: spectral radius"));
  // the mark: the series' colour (the palette's first) on the bottom edge at kp = −15, the left end
  const cv::Mat img = read_png(r.out / "var-e.png");
  const cv::Rect area = rect(l["areas"][0]);
  int mark = 0;
  for (int y = area.y + area.height - 16; y < area.y + area.height; ++y)
    for (int x = area.x; x < area.x + 8; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      mark += p[0] > 140 && p[2] < 90;  // blue, not grey
    }
  CHECK(mark > 8);
  // the page says it too, under the figure
  CHECK_THAT(slurp(r.out / "index.html"), Catch::Contains("<br><small>× on the bottom edge: "));
  // and the caption is drawn
  bool drawn = false;
  for (const auto& t : l["texts"]) drawn = drawn || (t["panel"] == -1 && t["text"].get<std::string>().find("×") == 0);
  CHECK(drawn);
}

TEST_CASE("a heat map's cells without a value are grey, and its caption says which and why", "[figures][missing]") {
  Scratch s("unstable-heatmap");
  const std::string text =
      std::string("[experiment]\nname = \"map\"\nsamples = 300\nmethod = \"exact\"\n") + first_order_plant +
      "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.01\n" +
      "\n[predictor]\nplugin = \"smith\"\n\n[controller]\n" + pi_controller + "\n" + setpoint_step +
      "\n[grid]\n\"controller.kp\" = [-1.0, -3.0, -12.0]\n\"controller.ti\" = [5.0, 14.2]\n"
      "\n[[plot]]\nname = \"map\"\nkind = \"heatmap\"\nmetric = \"exact_var_e\"\nx = \"controller.kp\"\n"
      "y = \"controller.ti\"\n";
  const ExperimentRun r = run_experiment_text(s, "map", text);
  INFO(r.err);
  REQUIRE(r.code == 0);
  REQUIRE(r.summary["exact"]["unstable_cells"] == 2);
  const json l = layout_of(r.out / "map.png");
  REQUIRE_FALSE(l.is_null());
  REQUIRE(l["notes"].size() == 1);
  const std::string note = l["notes"][0].get<std::string>();
  CHECK_THAT(note, Catch::Contains("Grey (NaN)") && Catch::Contains("(-12, 5), (-12, 14.2)") &&
                       Catch::Contains("unstable: spectral radius ≥ 1"));
  // drawn under the map, inside the image, which grew to hold it
  const cv::Mat img = read_png(r.out / "map.png");
  CHECK(img.rows > 700);
  bool drawn = false;
  for (const auto& t : l["texts"])
    if (t["panel"] == -1 && t["text"].get<std::string>().rfind("Grey (NaN)", 0) == 0) {
      drawn = true;
      const cv::Rect box = rect(t["box"]);
      CHECK(box.y > 700 - 40);
      CHECK(box.y + box.height < img.rows);
      CHECK(box.x + box.width < img.cols);
    }
  CHECK(drawn);
}

TEST_CASE("an exact value is not labelled as an estimate, and a spectral radius is drawn against 1",
          "[figures][exact]") {
  Scratch s("exact-labels");
  const std::string text =
      std::string("[experiment]\nname = \"exact\"\nsamples = 300\nmethod = \"exact\"\n") + first_order_plant +
      "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.01\n" +
      "\n[predictor]\nplugin = \"smith\"\n\n[controller]\n" + pi_controller + "\n" + setpoint_step +
      "\n[[disturbance]]\nplugin = \"step\"\nat = 100\nsize = 0.4\n"
      "\n[grid]\n\"predictor.alpha\" = [1.0, 0.6, 0.3]\n"
      "\n[[plot]]\nname = \"offset\"\nkind = \"metric_vs_param\"\nmetric = \"exact_offset_load\"\n"
      "x = \"predictor.alpha\"\n"
      "\n[[plot]]\nname = \"radius\"\nkind = \"metric_vs_param\"\nmetric = \"exact_spectral_radius\"\n"
      "x = \"predictor.alpha\"\n";
  const ExperimentRun r = run_experiment_text(s, "exact", text);
  INFO(r.err);
  REQUIRE(r.code == 0);
  for (const std::string plot : {"offset", "radius"}) {
    const json l = layout_of(r.out / (plot + ".png"));
    REQUIRE_FALSE(l.is_null());
    bool y_label = false, limit = false;
    for (const auto& t : l["texts"]) {
      const std::string x = t["text"].get<std::string>();
      CHECK(x.find("CI") == std::string::npos);
      CHECK(x.find("(mean") == std::string::npos);
      y_label = y_label || x.find("exact stationary") != std::string::npos;
      limit = limit || x == "1: the stability limit";
    }
    CHECK(y_label);
    CHECK(limit == (plot == "radius"));
  }
  // the line at 1 is in the data, with the radius
  CHECK_THAT(slurp(r.out / "radius.csv"), Catch::Contains("exact_spectral_radius_mean"));
}

TEST_CASE("the metrics table of a wide grid scrolls within the page, its first columns held", "[figures][html]") {
  Scratch s("wide-table");
  const std::string text =
      std::string("[experiment]\nname = \"wide\"\nsamples = 100\nmethod = \"both\"\nreplicates = 2\n") +
      first_order_plant + "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.01\n" +
      "\n[predictor]\nplugin = \"smith\"\n\n[controller]\n" + pi_controller + "\n" + setpoint_step +
      "\n[grid]\n\"predictor.alpha\" = [1.0, 0.5]\n\"controller.ti\" = [10.0, 14.2]\n";
  const ExperimentRun r = run_experiment_text(s, "wide", text);
  REQUIRE(r.code == 0);
  const std::string html = slurp(r.out / "index.html");
  CHECK_THAT(html, Catch::Contains("<div class=wide><table class=metrics>"));
  CHECK_THAT(html, Catch::Contains(".wide{overflow-x:auto"));
  CHECK_THAT(html, Catch::Contains("position:sticky"));
  // the exact columns are not announced as estimates
  CHECK_THAT(html, !Catch::Contains("Metrics (mean ± 95% CI over replicates)"));
  CHECK_THAT(html, Catch::Contains("exact_* metrics: the exact value, which has no interval"));
  // every table is in a scrolling box
  const auto [tables, boxed] = tables_in_scroll_boxes(html);
  CHECK(tables >= 2);
  CHECK(boxed == tables);
}

TEST_CASE("a tradeoff plot draws one metric against another, each line in its knob's order", "[figures][tradeoff]") {
  Scratch s("tradeoff");
  const std::string head =
      std::string("[experiment]\nname = \"to\"\nsamples = 300\nmethod = \"exact\"\n") + first_order_plant +
      "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.01\n" +
      "\n[predictor]\nplugin = \"smith\"\n\n[controller]\n" + pi_controller + "\n" + setpoint_step +
      "\n[grid]\n\"controller.kp\" = [-1.36, -0.4, -1.0]\n"
      "\n[[plot]]\nname = \"to\"\nkind = \"tradeoff\"\nx = \"exact_var_du\"\n";
  const ExperimentRun r = run_experiment_text(s, "to", head + "y = \"exact_var_e\"\nalong = \"controller.kp\"\n");
  INFO(r.err);
  REQUIRE(r.code == 0);
  // the CSV: every cell once, in the knob's order, with the cell's own numbers of summary.json
  std::istringstream csv(slurp(r.out / "to.csv"));
  std::string line;
  std::getline(csv, line);
  CHECK(line == "series,knob,knob_value,exact_var_du,exact_var_e");
  std::vector<double> knobs;
  while (std::getline(csv, line)) {
    std::vector<std::string> f;
    std::istringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    REQUIRE(f.size() == 5);
    const double kp = std::stod(f[2]);
    knobs.push_back(kp);
    bool found = false;
    for (const auto& c : r.summary["cells"])
      if (c["axes"]["controller.kp"].get<double>() == kp) {
        found = true;
        CHECK(std::stod(f[3]) == Approx(c["metrics"]["exact_var_du"]["mean"].get<double>()).epsilon(1e-9));
        CHECK(std::stod(f[4]) == Approx(c["metrics"]["exact_var_e"]["mean"].get<double>()).epsilon(1e-9));
      }
    CHECK(found);
  }
  CHECK(knobs == std::vector<double>{-1.36, -1.0, -0.4});
  // the caption says which way the line runs
  const json l = layout_of(r.out / "to.png");
  REQUIRE_FALSE(l.is_null());
  REQUIRE(l["notes"].size() == 1);
  CHECK_THAT(l["notes"][0].get<std::string>(), Catch::Contains("runs from K_p = -1.36 to K_p = -0.4"));
  // declarations that do not fit are refused before the runs, naming the plot and the key
  const ExperimentRun typo = run_experiment_text(s, "typo", head + "y = \"exact_var_ee\"\n");
  CHECK(typo.code == 2);
  CHECK_THAT(typo.err, Catch::Contains("plot 'to'.y: unknown metric 'exact_var_ee'; did you mean 'exact_var_e'?"));
  const ExperimentRun axis = run_experiment_text(s, "axis", head + "y = \"exact_var_e\"\nalong = \"controller.kq\"\n");
  CHECK(axis.code == 2);
  CHECK_THAT(axis.err, Catch::Contains("plot 'to'.along: 'controller.kq' is not a grid axis"));
}

TEST_CASE("a tradeoff plot's caption says why a point has no place: its knob value and the reason", "[figures][tradeoff]") {
  Scratch s("tradeoff-unstable");
  const std::string text =
      std::string("[experiment]\nname = \"tu\"\nsamples = 300\nmethod = \"exact\"\n") + first_order_plant +
      "process_noise_variance = 0.001\n\n[predictor]\nplugin = \"smith\"\n\n[controller]\n" + pi_controller +
      "\n[[grid.controller]]\nlabel = \"PI\"\nplugin = \"pid\"\nti = 14.2\ngrid = { kp = [-1.0, -15.0] }\n"
      "[[grid.controller]]\nlabel = \"P\"\nplugin = \"pid\"\nkp = -15.0\n"
      "\n[[plot]]\nname = \"tu\"\nkind = \"tradeoff\"\nx = \"exact_var_du\"\ny = \"exact_var_e\"\n"
      "series_by = \"controller\"\nalong = { PI = \"controller.kp\" }\n";
  const ExperimentRun r = run_experiment_text(s, "tu", text);
  INFO(r.err);
  REQUIRE(r.code == 0);
  const json l = layout_of(r.out / "tu.png");
  REQUIRE_FALSE(l.is_null());
  std::string notes;
  for (const auto& n : l["notes"]) notes += n.get<std::string>() + "\n";
  INFO(notes);
  // a line's point: its knob value and why; a cell of its own: why, not its index
  CHECK_THAT(notes, Catch::Contains("'PI' has no finite") && Catch::Contains("at K_p = -15 (unstable: spectral radius"));
  CHECK_THAT(notes, Catch::Contains("'P' has no finite") && Catch::Contains("(unstable: spectral radius") &&
                        Catch::Contains("it is not drawn"));
  CHECK_THAT(notes, !Catch::Contains("at cell "));
}

TEST_CASE("a timeseries over a run that failed: the caption says where it stops and why, and the CSV keeps every "
          "sample of the others",
          "[figures][failed]") {
  Scratch s("failed-run");
  const std::string text = std::string("[experiment]\nname = \"div\"\nsamples = 300\n") + first_order_plant +
                           "\n[predictor]\nplugin = \"smith\"\n\n[controller]\n" + pi_controller + "\n" +
                           setpoint_step + "\n[grid]\n\"controller.kp\" = [-1.36, -15.0]\n" +
                           "\n[[plot]]\nname = \"ts\"\nkind = \"timeseries\"\n";
  const ExperimentRun r = run_experiment_text(s, "div", text);
  REQUIRE(r.code == 1);  // a run failed: it diverged
  // header and 300 samples: the stable cell's trace is not cut at the failed one's end
  std::istringstream csv(slurp(r.out / "ts.csv"));
  std::size_t rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  CHECK(rows == 301);
  const json l = layout_of(r.out / "ts.png");
  REQUIRE_FALSE(l.is_null());
  std::string notes;
  for (const auto& n : l["notes"]) notes += n.get<std::string>() + "\n";
  CHECK_THAT(notes, Catch::Contains("'K_p = -15' stops at t = 29: diverged at sample 30"));
}
