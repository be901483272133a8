// Report assembly (reports/assembly/report.hpp) through the CLI: the index
// page and the PNGs it names, the images by structure (size, not blank, the
// series colours where they belong — never byte for byte), the CSV behind
// each plot against summary.json, cells.csv's shape, no temporary files left
// behind; and plot declarations that cannot be drawn, refused with the plot's
// name.
#include "test_support.hpp"

#include "grid.hpp"
#include "metrics.hpp"
#include "plots.hpp"
#include "report.hpp"

#include <delaylab/reports/palette.hpp>
#include <delaylab/reports/plot.hpp>

#include "cli_support.hpp"
#include "png_read.hpp"

#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

using namespace delaylab;
using namespace delaylab::test;
namespace fs = std::filesystem;

namespace {





std::vector<std::vector<std::string>> read_csv(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(slurp(p));
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> row;
    std::string field;
    std::istringstream ls(line);
    while (std::getline(ls, field, ',')) {
      if (field.size() >= 2 && field.front() == '"' && field.back() == '"') field = field.substr(1, field.size() - 2);
      row.push_back(field);
    }
    rows.push_back(row);
  }
  return rows;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

// Files under `dir` (recursively) whose name has a temporary's marker.
std::vector<std::string> leftovers(const fs::path& dir) {
  std::vector<std::string> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp-") != std::string::npos) out.push_back(e.path().string());
  return out;
}

// Pixels within `tol` of colour c, per channel.
std::size_t count_colour(const cv::Mat& img, reports::Color c, int row0 = 0, int row1 = -1, int tol = 12) {
  if (row1 < 0) row1 = img.rows;
  std::size_t n = 0;
  for (int y = row0; y < row1; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      n += std::abs(p[2] - c.r) <= tol && std::abs(p[1] - c.g) <= tol && std::abs(p[0] - c.b) <= tol;
    }
  return n;
}

double non_white_fraction(const cv::Mat& img) {
  std::size_t n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      n += p[0] < 240 || p[1] < 240 || p[2] < 240;
    }
  return double(n) / double(img.total());
}

// The height of a figure's title band: a titled one-subplot figure's height
// less its subplot (the band depends on the font, not on the title text).
int title_band() {
  reports::Figure fig;
  fig.name = "probe";
  fig.title = "probe";
  auto& ax = fig.subplots.emplace_back();
  ax.series.push_back(reports::Series{"s", {0.0, 1.0}, {0.0, 1.0}});
  return reports::render(fig).rows - fig.subplot_height_px;
}

const std::string base =
    std::string("[experiment]\nname = \"rep\"\nsamples = 200\nreplicates = 2\nseed = 3\n") + first_order_plant +
    "process_noise_variance = 0.001\nmeasurement_noise_variance = 0.05\n"
    "\n[predictor]\nplugin = \"smith\"\n\n[controller]\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\n"
    "\n[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n\n[[disturbance]]\nplugin = \"step\"\nat = 100\nsize = 0.4\n";

// 3 α × 2 model gains = 6 cells; model.gain_factor varies slowest (its axis sorts first).
// axes vary in the order the file writes them: the gain slowest
const std::string grid = "\n[grid]\n\"model.gain_factor\" = [0.9, 1.1]\n\"predictor.alpha\" = [1.0, 0.6, 0.3]\n";

const std::string plots =
    "\n[[plot]]\nname = \"ts\"\nkind = \"timeseries\"\ntitle = \"Time response\"\n"
    "where = { \"predictor.alpha\" = 1.0, \"model.gain_factor\" = 0.9 }\n"
    "\n[[plot]]\nname = \"mvp\"\nkind = \"metric_vs_param\"\ntitle = \"var_e against alpha\"\nmetric = \"var_e\"\n"
    "x = \"predictor.alpha\"\nseries_by = \"model.gain_factor\"\n"
    "\n[[plot]]\nname = \"heat\"\nkind = \"heatmap\"\ntitle = \"var_e map\"\nmetric = \"var_e\"\n"
    "x = \"predictor.alpha\"\ny = \"model.gain_factor\"\n";

}  // namespace

TEST_CASE("a report: index.html, PNGs that decode to the expected size, CSVs that match summary.json") {
  // one run for all the sections below (Catch re-enters the test case for each)
  static const Scratch s("full");
  static const ExperimentRun r = run_experiment_text(s, "full", base + grid + plots);
  INFO(r.err);
  REQUIRE(r.code == 0);
  const fs::path& dir = r.out;
  const nlohmann::json summary = nlohmann::json::parse(slurp(dir / "summary.json"));
  REQUIRE(summary["cells"].size() == 6);

  SECTION("index.html names every PNG in the folder, and every image it shows exists") {
    const std::string html = slurp(dir / "index.html");
    std::set<std::string> pngs, shown;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".png") pngs.insert(e.path().filename().string());
    CHECK(pngs == std::set<std::string>{"heat.png", "mvp.png", "ts.png"});
    const std::regex img("<img src=\"([^\"]+)\"");
    for (auto it = std::sregex_iterator(html.begin(), html.end(), img); it != std::sregex_iterator(); ++it)
      shown.insert((*it)[1].str());
    CHECK(shown == pngs);
    for (const auto& p : shown) CHECK(fs::is_regular_file(dir / p));
    // each plot's data is linked and exists
    for (const char* csv : {"ts.csv", "mvp.csv", "heat.csv", "cells.csv", "summary.json"}) {
      INFO(csv);
      CHECK_THAT(html, Catch::Contains(std::string("href=\"") + csv + "\""));
      CHECK(fs::is_regular_file(dir / csv));
    }
  }

  SECTION("the PNGs decode, have the expected size and are not blank") {
    const int band = title_band();
    REQUIRE(band > 0);
    const cv::Mat ts = test::read_png(dir / "ts.png");
    const cv::Mat mvp = test::read_png(dir / "mvp.png");
    const cv::Mat heat = test::read_png(dir / "heat.png");
    REQUIRE_FALSE(ts.empty());
    REQUIRE_FALSE(mvp.empty());
    REQUIRE_FALSE(heat.empty());
    // timeseries: outputs above, u below, 320 px each under the title band
    CHECK(ts.cols == 1200);
    CHECK(ts.rows == band + 2 * 320);
    // metric_vs_param: one x axis, one 480 px subplot
    CHECK(mvp.cols == 1200);
    CHECK(mvp.rows == band + 480);
    CHECK(heat.cols == 900);
    CHECK(heat.rows == 700);
    for (const cv::Mat* img : {&ts, &mvp, &heat}) {
      CHECK(non_white_fraction(*img) > 0.01);
      CHECK(non_white_fraction(*img) < 0.9);
    }
    // Series colours by structure, not by palette order: the palette colours
    // (black aside, it is the set point's and the text's) drawn with > 300 px.
    auto drawn = [](const cv::Mat& img, int row0, int row1) {
      std::vector<std::size_t> out;
      for (std::size_t i = 0; i < reports::palette_size; ++i) {
        const reports::Color c = reports::palette(i);
        if (c.r + c.g + c.b < 60) continue;
        if (count_colour(img, c, row0, row1) > 300) out.push_back(i);
      }
      return out;
    };
    // metric_vs_param: two series, two colours
    CHECK(drawn(mvp, 0, mvp.rows).size() == 2);
    // timeseries: y and ŷ in the top subplot; u below, in a colour the top one does not use
    const int split = band + 320;
    const auto top = drawn(ts, 0, split), bottom = drawn(ts, split, ts.rows);
    CHECK(top.size() == 2);
    REQUIRE(bottom.size() == 1);
    CHECK(std::find(top.begin(), top.end(), bottom[0]) == top.end());
    CHECK(count_colour(ts, reports::palette(bottom[0]), 0, split) < 20);
    // heat map: viridis cells — many saturated colours
    std::set<int> saturated;
    for (int y = 0; y < heat.rows; ++y)
      for (int x = 0; x < heat.cols; ++x) {
        const cv::Vec3b p = heat.at<cv::Vec3b>(y, x);
        if (std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}) > 60) saturated.insert(p[0] << 16 | p[1] << 8 | p[2]);
      }
    CHECK(saturated.size() >= 6);
  }

  SECTION("the CSV behind each plot holds the summary's numbers") {
    // cells: index = 3·(gain index) + (alpha index)
    auto mean = [&](std::size_t cell, const char* m) { return summary["cells"][cell]["metrics"][m]["mean"].get<double>(); };
    auto ci = [&](std::size_t cell, const char* m) { return summary["cells"][cell]["metrics"][m]["ci95"].get<double>(); };
    for (std::size_t c = 0; c < 6; ++c) {
      CHECK(summary["cells"][c]["axes"]["model.gain_factor"] == (c < 3 ? 0.9 : 1.1));
      CHECK(summary["cells"][c]["axes"]["predictor.alpha"] == std::vector<double>{1.0, 0.6, 0.3}[c % 3]);
    }
    const auto mvp = read_csv(dir / "mvp.csv");
    REQUIRE(mvp.size() == 7);
    CHECK(join(mvp[0]) == "series,x_axis,x,var_e_mean,var_e_ci95");
    std::map<std::pair<std::string, double>, std::size_t> cell_of = {
        {{"0.9", 1.0}, 0}, {{"0.9", 0.6}, 1}, {{"0.9", 0.3}, 2}, {{"1.1", 1.0}, 3}, {{"1.1", 0.6}, 4}, {{"1.1", 0.3}, 5}};
    std::set<std::size_t> seen;
    for (std::size_t i = 1; i < mvp.size(); ++i) {
      REQUIRE(mvp[i].size() == 5);
      CHECK(mvp[i][1] == "predictor.alpha");
      const auto key = std::make_pair(mvp[i][0], std::stod(mvp[i][2]));
      REQUIRE(cell_of.count(key) == 1);
      const std::size_t c = cell_of[key];
      seen.insert(c);
      CHECK(std::stod(mvp[i][3]) == Approx(mean(c, "var_e")).epsilon(1e-9));
      CHECK(std::stod(mvp[i][4]) == Approx(ci(c, "var_e")).epsilon(1e-9));
      CHECK(ci(c, "var_e") > 0.0);  // 2 replicates: a real spread
    }
    CHECK(seen.size() == 6);

    const auto heat = read_csv(dir / "heat.csv");
    REQUIRE(heat.size() == 7);
    CHECK(join(heat[0]) == "predictor.alpha,model.gain_factor,var_e_mean");
    for (std::size_t i = 1; i < heat.size(); ++i) {
      const std::size_t c = cell_of.at({std::stod(heat[i][1]) == 0.9 ? "0.9" : "1.1", std::stod(heat[i][0])});
      CHECK(std::stod(heat[i][2]) == Approx(mean(c, "var_e")).epsilon(1e-9));
    }

    // the timeseries CSV is cell 0, replicate 0: the same numbers as its trace
    const auto ts = read_csv(dir / "ts.csv");
    const auto trace = read_csv(dir / "traces" / "cell0_rep0.csv");
    REQUIRE(ts.size() == 201);
    REQUIRE(trace.size() == 201);
    CHECK(join(ts[0]) == "t,y_sp,y,yhat,u");
    std::map<std::string, std::size_t> col;
    for (std::size_t j = 0; j < trace[0].size(); ++j) col[trace[0][j]] = j;
    for (std::size_t i = 1; i < ts.size(); ++i) {
      CHECK(std::stod(ts[i][0]) == double(i - 1));
      CHECK(std::stod(ts[i][2]) == Approx(std::stod(trace[i][col.at("y")])).epsilon(1e-9));
      CHECK(std::stod(ts[i][4]) == Approx(std::stod(trace[i][col.at("u")])).epsilon(1e-9));
      CHECK(std::stod(ts[i][1]) == (i - 1 >= 10 ? 1.0 : 0.0));
    }
  }

  SECTION("cells.csv: one row per cell × replicate; the header has the axes and every metric") {
    const auto rows = read_csv(dir / "cells.csv");
    REQUIRE(rows.size() == 1 + 6 * 2);
    CHECK(join(rows[0]) == "cell,replicate,model.gain_factor,predictor.alpha,seed,status," + join(metric_names()));
    std::set<std::string> seeds;
    for (std::size_t i = 1; i < rows.size(); ++i) {
      REQUIRE(rows[i].size() == rows[0].size());
      CHECK(rows[i][0] == std::to_string((i - 1) / 2));
      CHECK(rows[i][1] == std::to_string((i - 1) % 2));
      CHECK(rows[i][2] == ((i - 1) / 2 < 3 ? "0.9" : "1.1"));
      CHECK(rows[i][5] == "ok");
      seeds.insert(rows[i][4]);
      CHECK(std::isfinite(std::stod(rows[i][6])));  // var_e
    }
    CHECK(seeds.size() == 12);
  }

  SECTION("outputs are written atomically: no temporary files are left") {
    CHECK(leftovers(dir).empty());
    CHECK(fs::is_regular_file(dir / "traces" / "cell0_rep0.csv"));
  }
}

TEST_CASE("plot declarations that do not fit the grid are refused before anything runs, naming the plot") {
  const Scratch s("bad");
  struct Case {
    const char* name;
    std::string plot;
    const char* says;
  };
  const Case cases[] = {
      {"unknown_axis",
       "name = \"bad_axis\"\nkind = \"metric_vs_param\"\nmetric = \"var_e\"\nx = \"predictor.beta\"\n",
       "'predictor.beta' is not a grid axis"},
      {"unknown_metric", "name = \"bad_metric\"\nkind = \"heatmap\"\nmetric = \"var_ee\"\nx = \"predictor.alpha\"\ny = \"model.gain_factor\"\n",
       "did you mean 'var_e'"},
      {"unknown_key", "name = \"bad_key\"\nkind = \"timeseries\"\nsignal = [\"y\"]\n", "did you mean 'signals'"},
      {"no_cell", "name = \"bad_where\"\nkind = \"timeseries\"\nwhere = { \"predictor.alpha\" = 0.5 }\n", "matches no grid cell"},
  };
  for (const auto& c : cases) {
    INFO(c.name);
    const std::string text = base + grid + "\n[[plot]]\n" + c.plot;
    const ExperimentRun r = run_experiment_text(s, c.name, text);
    INFO(r.err);
    CHECK(r.code == 2);
    const std::string plot_name = c.plot.substr(8, c.plot.find('"', 8) - 8);
    CHECK_THAT(r.err, Catch::Contains("plot '" + plot_name + "'"));
    CHECK_THAT(r.err, Catch::Contains(c.says));
    // with the file and line of the [[plot]]
    const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(text.find("[[plot]]")), '\n');
    CHECK_THAT(r.err, Catch::Contains(std::string(c.name) + ".toml:" + std::to_string(line) + ":"));
    CHECK_FALSE(fs::exists(r.out / "summary.json"));
  }
}

TEST_CASE("a log axis over non-positive values: the plot error names the plot, and no temporary is left") {
  const Scratch s("log");
  const std::string text = base + "\n[grid]\n\"disturbance[0].size\" = [-0.4, 0.0, 0.4]\n" +
                           "\n[[plot]]\nname = \"fine\"\nkind = \"metric_vs_param\"\nmetric = \"iae\"\n"
                           "x = \"disturbance[0].size\"\n"
                           "\n[[plot]]\nname = \"bad_log\"\nkind = \"metric_vs_param\"\nmetric = \"iae\"\n"
                           "x = \"disturbance[0].size\"\nlog_x = true\n";
  const ExperimentRun r = run_experiment_text(s, "log", text);
  INFO(r.err);
  CHECK(r.code != 0);
  CHECK(r.code != 3);
  CHECK_THAT(r.err, Catch::Contains("plot 'bad_log'"));
  CHECK_THAT(r.err, Catch::Contains("log x axis needs positive values"));
  CHECK_FALSE(fs::exists(r.out / "bad_log.png"));
  CHECK(leftovers(r.out).empty());
}

TEST_CASE("check_plots in process: every refusal names the plot and its line") {
  const std::string text = base + grid;
  struct Case {
    std::string plot;
    const char* says;
  };
  const Case cases[] = {
      {"name = \"p\"\nkind = \"metric_vs_param\"\nmetric = \"var_e\"\nx = \"predictor.alpha\"\nseries_by = \"model.gain\"\n",
       "'model.gain' is not a grid axis"},
      {"name = \"p\"\nkind = \"metric_vs_param\"\nmetric = \"var_e\"\n", "x: missing"},
      {"name = \"p\"\nkind = \"metric_vs_param\"\nmetric = \"var_e\"\nx = { SP = \"predictor.alpha\", KFP = \"kfp.rw\" }\n",
       "'kfp.rw' is not a grid axis"},
      {"name = \"p\"\nkind = \"heatmap\"\nmetric = \"var_e\"\nx = \"predictor.alpha\"\ny = \"plant.delay\"\n",
       "'plant.delay' is not a grid axis"},
      {"name = \"p\"\nkind = \"timeseries\"\nlabel_by = \"predictor\"\n", "'predictor' is not a grid axis"},
      {"name = \"p\"\nkind = \"timeseries\"\nreplicate = -1\n", "integer ≥ 0"},
      {"name = \"p\"\nkind = \"timeseries\"\nsignals = \"y\"\n", "list of signal names"},
      {"name = \"p\"\nkind = \"metric_vs_param\"\nmetric = \"var_e\"\nx = \"predictor.alpha\"\nlog_x = \"yes\"\n",
       "true or false"},
      {"name = \"p\"\nkind = \"frequency_response\"\nlabel_by = \"predictor\"\n", "'predictor' is not a grid axis"},
  };
  for (const auto& c : cases) {
    INFO(c.plot);
    const std::string doc_text = text + "\n[[plot]]\n" + c.plot;
    const ExperimentDocument doc = ExperimentDocument::parse_string(doc_text, "test.toml");
    const Grid g = expand_grid(doc);
    const auto cells = resolve_cells(g, registry());
    const auto specs = parse_plots(doc);
    REQUIRE(specs.size() == 1);
    std::string msg;
    try {
      reports::check_plots(specs, g, cells);
    } catch (const ConfigError& e) {
      msg = e.what();
    }
    CHECK_THAT(msg, Catch::Contains("plot 'p'"));
    CHECK_THAT(msg, Catch::Contains(c.says));
    const auto line = 1 + std::count(doc_text.begin(), doc_text.begin() + static_cast<long>(doc_text.find("[[plot]]")), '\n');
    CHECK_THAT(msg, Catch::Contains("test.toml:" + std::to_string(line) + ":"));
  }
  // parse_plots itself: a kind it does not know, a name that is not a file name, a second plot of one name
  for (const char* bad : {"[[plot]]\nname = \"p\"\nkind = \"scatter\"\n", "[[plot]]\nname = \"a/b\"\nkind = \"heatmap\"\n",
                          "[[plot]]\nname = \"p\"\nkind = \"timeseries\"\n[[plot]]\nname = \"p\"\nkind = \"timeseries\"\n"}) {
    INFO(bad);
    const ExperimentDocument doc = ExperimentDocument::parse_string(text + "\n" + bad, "test.toml");
    CHECK_THROWS_AS(parse_plots(doc), ConfigError);
  }
  // a name is 1 to 100 of letters, digits, - and _ (it becomes the file name)
  const std::string longest = "Az09-_" + std::string(94, 'x');
  for (const auto& [name, ok] : std::vector<std::pair<std::string, bool>>{
           {"", false}, {longest, true}, {longest + "x", false}, {"α", false}, {"a.b", false}, {"a b", false}}) {
    INFO(name);
    const ExperimentDocument doc =
        ExperimentDocument::parse_string(text + "\n[[plot]]\nname = \"" + name + "\"\nkind = \"timeseries\"\n", "test.toml");
    if (ok)
      CHECK(parse_plots(doc).at(0).name == name);
    else
      CHECK_THROWS_WITH(parse_plots(doc), Catch::Contains(".name: a plot needs name = "));
  }
  // a declaration that fits gives the traces the plots need
  const ExperimentDocument ok = ExperimentDocument::parse_string(text + plots, "test.toml");
  const Grid ok_grid = expand_grid(ok);
  const auto traces = reports::check_plots(parse_plots(ok), ok_grid, resolve_cells(ok_grid, registry()));
  CHECK(traces == std::vector<std::pair<std::size_t, long>>{{0, 0}});
}

TEST_CASE("a metric_vs_param line joins only cells that agree on every other axis, and says which") {
  const Scratch s("lines");
  // x = α, series by nothing: the gain factor is another axis, so two lines, not one saw-tooth
  const std::string plot = "\n[[plot]]\nname = \"mvp\"\nkind = \"metric_vs_param\"\nmetric = \"var_e\"\nx = \"predictor.alpha\"\n";
  const ExperimentRun r = run_experiment_text(s, "lines", base + grid + plot);
  INFO(r.err);
  REQUIRE(r.code == 0);
  const auto rows = read_csv(r.out / "mvp.csv");
  REQUIRE(rows.size() == 7);
  CHECK(join(rows[0]) == "series,x_axis,x,model.gain_factor,var_e_mean,var_e_ci95");
  // each line is one gain factor, its α in order
  for (std::size_t i = 1; i < rows.size(); ++i) {
    CHECK(rows[i][3] == (i <= 3 ? "0.9" : "1.1"));
    CHECK(std::stod(rows[i][2]) == std::vector<double>{0.3, 0.6, 1.0}[(i - 1) % 3]);
  }
  // two lines, two colours
  const cv::Mat img = test::read_png(r.out / "mvp.png");
  std::size_t colours = 0;
  for (std::size_t i = 0; i < reports::palette_size; ++i)
    if (reports::palette(i).r + reports::palette(i).g + reports::palette(i).b >= 60)
      colours += count_colour(img, reports::palette(i)) > 300;
  CHECK(colours == 2);

  // more lines than the palette tells apart: refused before the runs, saying which axis to fix
  const std::string many = "\n[grid]\n\"model.gain_factor\" = { linspace = [0.8, 1.2, 9] }\n\"predictor.alpha\" = [1.0, 0.5]\n";
  const ExperimentRun m = run_experiment_text(s, "many", base + many + plot);
  CHECK(m.code == 2);
  CHECK_THAT(m.err, Catch::Contains("plot 'mvp'.x: 9 lines over x = predictor.alpha, one for each combination of model.gain_factor"));
  CHECK_THAT(m.err, Catch::Contains("fix model.gain_factor with where = { \"model.gain_factor\" = … }"));
  CHECK_FALSE(std::filesystem::exists(m.out / "cells.csv"));
}

TEST_CASE("a timeseries over several cells names each by what differs, as a person writes it") {
  const Scratch s("legends");
  const std::string plot =
      "\n[[plot]]\nname = \"ts\"\nkind = \"timeseries\"\nwhere = { \"model.gain_factor\" = 0.9 }\nsignals = [\"y\"]\n"
      "\n[[plot]]\nname = \"two\"\nkind = \"timeseries\"\nwhere = { \"predictor.alpha\" = 0.6 }\nsignals = [\"y\", \"yhat\"]\n"
      "lower = []\n";
  const ExperimentRun r = run_experiment_text(s, "legends", base + grid + plot);
  INFO(r.err);
  REQUIRE(r.code == 0);
  // the column names are the legend entries: α by its symbol, the gain factor in words
  CHECK(join(read_csv(r.out / "ts.csv")[0]) == "t,y (α = 1),u (α = 1),y (α = 0.6),u (α = 0.6),y (α = 0.3),u (α = 0.3)");
  CHECK(join(read_csv(r.out / "two.csv")[0]) ==
        "t,y (model gain factor = 0.9),yhat (model gain factor = 0.9),y (model gain factor = 1.1),"
        "yhat (model gain factor = 1.1)");
}

TEST_CASE("a one-cell experiment without [[plot]] draws the response figure") {
  const Scratch s("default_plot");
  const ExperimentRun r = run_experiment_text(s, "one", base);
  INFO(r.err);
  REQUIRE(r.code == 0);
  REQUIRE(fs::is_regular_file(r.out / "response.png"));
  CHECK(join(read_csv(r.out / "response.csv")[0]) == "t,y_sp,y,yhat,u");
  CHECK_THAT(slurp(r.out / "index.html"), Catch::Contains("<img src=\"response.png\""));
  const cv::Mat img = test::read_png(r.out / "response.png");
  CHECK(img.rows == title_band() + 2 * 320);
  // with a [[plot]] of its own, or over several cells, there is none
  const ExperimentRun g = run_experiment_text(s, "grid", base + grid);
  REQUIRE(g.code == 0);
  CHECK_FALSE(fs::exists(g.out / "response.png"));
}

TEST_CASE("a claim's numbers do not wrap in index.html: each is one unbreakable span, its sign included") {
  const std::string html = reports::html_numbers("var_e 0.1181 ≈ 0.1058 within ±0.02; offset −1e-5 < 3");
  CHECK_THAT(html, Catch::Contains("<span class=n>0.1181</span> ≈ <span class=n>0.1058</span>"));
  CHECK_THAT(html, Catch::Contains("within <span class=n>±0.02</span>"));
  CHECK_THAT(html, Catch::Contains("<span class=n>−1e-5</span>"));  // a browser broke "1e-5" after its "-"
  // what is not a whole number stays text: a trailing point or e, a sign without digits
  CHECK(reports::html_numbers("a<b 1. 2e -x 1e+5 3.5.2 +7") ==
        "a&lt;b <span class=n>1</span>. <span class=n>2</span>e -x <span class=n>1e+5</span> "
        "<span class=n>3.5</span>.<span class=n>2</span> <span class=n>+7</span>");
  CHECK(reports::html_numbers("") == "");
  CHECK(reports::html_numbers("−") == "−");
}

TEST_CASE("an axis over a key of [model] from = \"<form>\" is written as the model's") {
  const Scratch s("model_form_axis");
  const std::string text =
      "[experiment]\nname = \"mf\"\nsamples = 60\n"
      "\n[plant]\nplugin = \"fopdt\"\ngain = 2.0\ntau = 10.0\ntheta = 3.0\nts = 1.0\n"
      "\n[model]\nfrom = \"fopdt\"\n"
      "\n[predictor]\nplugin = \"smith\"\n\n[controller]\nplugin = \"pid\"\nkp = 1.0\nti = 10.0\n"
      "\n[setpoint]\nsteps = [{ at = 5, value = 1.0 }]\n"
      "\n[grid]\n\"model.theta\" = [2.0, 3.0, 4.0]\n"
      "\n[[plot]]\nname = \"mvp\"\nkind = \"metric_vs_param\"\nmetric = \"iae\"\nx = \"model.theta\"\n";
  const ExperimentRun r = run_experiment_text(s, "mf", text);
  INFO(r.err);
  REQUIRE(r.code == 0);
  // the metrics table heads the axis by its label: the model's θ, not the plant's, nor "model.theta"
  CHECK_THAT(slurp(r.out / "index.html"), Catch::Contains("<th class=l>model θ<br><small>model.theta</small>"));
}
