// Expectations (expect.hpp): claims on metrics evaluated against aggregates
// written by hand, so every verdict and every value behind it is known;
// their parse errors, each a ConfigError with the file and line; and the
// CLI's exit codes and summary.json record for a real experiment.
#include "test_support.hpp"

#include "expect.hpp"
#include "grid.hpp"
#include "metrics.hpp"
#include "runner.hpp"

#include "cli_support.hpp"

#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace delaylab;
using namespace delaylab::test;
namespace fs = std::filesystem;

namespace {

constexpr double NaN = std::numeric_limits<double>::quiet_NaN();

// Six cells: SP (smith) and none, each at model.gain_factor 0.8, 1.0, 1.2.
// Choices vary slowest: cells 0-2 are SP, 3-5 none.
const std::string grid_text =
    "[grid]\n\"model.gain_factor\" = [0.8, 1.0, 1.2]\n"
    "[[grid.predictor]]\nlabel = \"SP\"\nplugin = \"smith\"\n"
    "[[grid.predictor]]\nplugin = \"none\"\n";

std::string document(const std::string& expectations) {
  return std::string("[experiment]\nname = \"x\"\nsamples = 50\n") + first_order_plant +
         "\n[predictor]\nplugin = \"smith\"\n\n[controller]\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\n\n" + grid_text +
         "\n" + expectations;
}

using Aggregates = std::vector<std::map<std::string, Aggregate>>;

// Known cell means: every metric NaN unless set.
struct Table {
  Aggregates agg = Aggregates(6);
  Table() {
    for (auto& cell : agg)
      for (const auto& m : metric_names()) cell[m] = Aggregate{NaN, 0, 0, 0};
    set("var_e", {1.0, 2.0, 3.0, 1.5, 2.5, 3.5});
    set("var_du", {0.1, 0.2, 0.4, 0.3, 0.2, 0.1});
    set("offset", {-0.5, 0.2, 0.3, 0.0, 0.0, 0.0});
  }
  Table& set(const std::string& metric, const std::vector<double>& means) {
    for (std::size_t c = 0; c < 6; ++c) agg[c][metric] = Aggregate{means[c], 0.1, 0.05, 4};
    return *this;
  }
};

struct Checked {
  Grid grid;
  std::vector<ExpectationResult> results;
};

Checked check(const std::string& expectations, const Table& table = Table()) {
  const ExperimentDocument doc = ExperimentDocument::parse_string(document(expectations), "test.toml");
  Checked c;
  c.grid = expand_grid(doc);
  REQUIRE(c.grid.cells.size() == 6);
  const auto list = parse_expectations(doc, c.grid);
  c.results = evaluate_expectations(list, c.grid, table.agg, {});
  REQUIRE(c.results.size() == list.size());
  return c;
}

ExpectationResult check_one(const std::string& expectation, const Table& table = Table()) {
  const Checked c = check("[[expect]]\n" + expectation, table);
  REQUIRE(c.results.size() == 1);
  return c.results[0];
}

std::vector<bool> holds(const ExpectationResult& r) {
  std::vector<bool> out;
  for (const auto& c : r.json["checks"]) out.push_back(c["holds"].get<bool>());
  return out;
}

int line_of(const std::string& text, const std::string& needle) {
  const auto pos = text.find(needle);
  REQUIRE(pos != std::string::npos);
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
}

// The ConfigError of parsing `expectations`, which must point at line `needle`.
std::string parse_error(const std::string& expectations, const std::string& needle = "[[expect]]") {
  const std::string text = document(expectations);
  const ExperimentDocument doc = ExperimentDocument::parse_string(text, "test.toml");
  const Grid grid = expand_grid(doc);
  try {
    parse_expectations(doc, grid);
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    CHECK_THAT(msg, Catch::Contains("test.toml:" + std::to_string(line_of(text, needle)) + ":"));
    return msg;
  }
  FAIL("expected a ConfigError");
  return "";
}

}  // namespace

TEST_CASE("value comparisons: each operator against a single cell's mean") {
  // SP at gain 1.0 has var_e = 2.0
  struct Case {
    const char* op;
    double value, tolerance;
    bool pass;
  };
  const Case cases[] = {{"<", 2.5, 0, true},   {"<", 2.0, 0, false},    {"<=", 2.0, 0, true},   {"<=", 1.99, 0, false},
                        {">", 1.9, 0, true},   {">", 2.0, 0, false},    {">=", 2.0, 0, true},   {">=", 2.01, 0, false},
                        {"==", 2.05, 0.1, true}, {"==", 2.2, 0.1, false}, {"!=", 2.2, 0.1, true}, {"!=", 2.05, 0.1, false},
                        {"==", 2.0, 0, true}};
  for (const auto& c : cases) {
    INFO(c.op << " " << c.value << " tolerance " << c.tolerance);
    std::ostringstream e;
    e << "name = \"c\"\nleft = { where = { predictor = \"SP\", \"model.gain_factor\" = 1.0 }, metric = \"var_e\" }\n"
      << "op = \"" << c.op << "\"\nvalue = " << c.value << "\ntolerance = " << c.tolerance << "\n";
    const ExpectationResult r = check_one(e.str());
    CHECK(r.pass == c.pass);
    CHECK(r.json["pass"] == c.pass);
    REQUIRE(r.json["checks"].size() == 1);
    CHECK(r.json["checks"][0]["left"] == 2.0);
    CHECK(r.json["checks"][0]["right"] == c.value);
    CHECK(r.json["checks"][0]["left_cell"] == nlohmann::json{{"predictor", "SP"}, {"model.gain_factor", 1.0}});
    CHECK(r.json["name"] == "c");
  }
}

TEST_CASE("reductions: min, max and mean pick the right value and cell") {
  const std::string sp = "left = { where = { predictor = \"SP\" }, metric = \"var_e\", reduce = \"";
  SECTION("min") {
    const auto r = check_one(sp + "min\" }\nop = \"==\"\nvalue = 1.0\n");
    CHECK(r.pass);
    REQUIRE(r.json["checks"].size() == 1);
    CHECK(r.json["checks"][0]["left"] == 1.0);
    CHECK(r.json["checks"][0]["left_cell"]["model.gain_factor"] == 0.8);
  }
  SECTION("max") {
    const auto r = check_one(sp + "max\" }\nop = \"<\"\nvalue = 3.0\n");
    CHECK_FALSE(r.pass);  // 3.0 < 3.0 does not hold
    CHECK(r.json["checks"][0]["left"] == 3.0);
    CHECK(r.json["checks"][0]["left_cell"]["model.gain_factor"] == 1.2);
  }
  SECTION("mean") {
    const auto r = check_one(sp + "mean\" }\nop = \"==\"\nvalue = 2.0\ntolerance = 1e-12\n");
    CHECK(r.pass);
    CHECK(r.json["checks"][0]["left"].get<double>() == Approx(2.0));
  }
  SECTION("a tolerance is shown with the comparison it widens") {
    const auto r = check_one(sp + "mean\" }\nop = \"==\"\nvalue = 2.1\ntolerance = 0.2\n");
    CHECK(r.pass);
    CHECK_THAT(r.detail, Catch::Contains("2 ≈ 2.1 within ±0.2"));
  }
  SECTION("min of one side against max of the other") {
    // none's max var_e 3.5 > SP's min 1.0
    const auto r = check_one(sp + "min\" }\nop = \"<\"\n"
                                  "right = { where = { predictor = \"none\" }, metric = \"var_e\", reduce = \"max\" }\n");
    CHECK(r.pass);
    CHECK(r.json["checks"][0]["right"] == 3.5);
    CHECK(r.json["checks"][0]["right_cell"] == nlohmann::json{{"predictor", "none"}, {"model.gain_factor", 1.2}});
  }
  SECTION("each against a value: every cell must hold") {
    const auto r = check_one(sp + "each\" }\nop = \"<\"\nvalue = 2.5\n");
    CHECK_FALSE(r.pass);
    CHECK(holds(r) == std::vector<bool>{true, true, false});
    CHECK(r.json["checks"][2]["left"] == 3.0);
    CHECK_THAT(r.detail, Catch::Contains("✗"));
    const auto ok = check_one(sp + "each\" }\nop = \"<=\"\nvalue = 3.0\n");
    CHECK(ok.pass);
    CHECK(holds(ok) == std::vector<bool>{true, true, true});
  }
  SECTION("each against a single cell") {
    const auto r = check_one(sp + "each\" }\nop = \"<=\"\n"
                                  "right = { where = { predictor = \"none\", \"model.gain_factor\" = 0.8 }, metric = \"var_e\" }\n");
    CHECK_FALSE(r.pass);  // 1.0 ≤ 1.5 holds; 2.0 and 3.0 do not
    CHECK(holds(r) == std::vector<bool>{true, false, false});
    for (const auto& c : r.json["checks"]) CHECK(c["right"] == 1.5);
  }
  SECTION("abs compares |mean|") {
    const std::string left = "left = { where = { predictor = \"SP\", \"model.gain_factor\" = 0.8 }, metric = \"offset\"";
    CHECK(check_one(left + " }\nop = \"<\"\nvalue = 0.4\n").pass);                    // −0.5 < 0.4
    CHECK_FALSE(check_one(left + ", abs = true }\nop = \"<\"\nvalue = 0.4\n").pass);  // 0.5 < 0.4
    const auto r = check_one(left + ", abs = true }\nop = \">\"\nvalue = 0.4\n");
    CHECK(r.pass);
    CHECK(r.json["checks"][0]["left"] == 0.5);
  }
  SECTION("a NaN mean never satisfies a claim") {
    Table t;
    t.set("var_e", {NaN, 2.0, 3.0, 1.5, 2.5, 3.5});
    const std::string left = "left = { where = { predictor = \"SP\", \"model.gain_factor\" = 0.8 }, metric = \"var_e\" }\n";
    CHECK_FALSE(check_one(left + "op = \"<\"\nvalue = 1e9\n", t).pass);
    CHECK_FALSE(check_one(left + "op = \"!=\"\nvalue = 0\n", t).pass);
    // min and max too, wherever the NaN is (a cell whose runs all failed, a
    // settling time never reached): the claim fails, whatever the other cells
    for (const char* reduce : {"min", "max", "mean"}) {
      INFO(reduce);
      for (std::size_t at = 0; at < 3; ++at) {
        INFO("NaN in SP cell " << at);
        std::vector<double> v = {1.0, 2.0, 3.0, 1.5, 2.5, 3.5};
        v[at] = NaN;
        Table u;
        u.set("var_e", v);
        const auto r = check_one(sp + reduce + "\" }\nop = \"<\"\nvalue = 1e9\n", u);
        CHECK_FALSE(r.pass);
        CHECK(r.json["checks"][0]["left"].dump() == "null");  // NaN, written as null
      }
    }
  }
}

TEST_CASE("each against each pairs cells by the coordinates neither side selects") {
  const std::string pair = "left = { where = { predictor = \"SP\" }, metric = \"var_e\", reduce = \"each\" }\nop = \"<\"\n"
                           "right = { where = { predictor = \"none\" }, metric = \"var_e\", reduce = \"each\" }\n";
  SECTION("by gain: SP 1, 2, 3 against none 1.5, 2.5, 3.5") {
    const auto r = check_one(pair);
    CHECK(r.pass);
    REQUIRE(r.json["checks"].size() == 3);
    const double l[] = {1.0, 2.0, 3.0}, rr[] = {1.5, 2.5, 3.5};
    for (std::size_t i = 0; i < 3; ++i) {
      const auto& c = r.json["checks"][i];
      CHECK(c["left"] == l[i]);
      CHECK(c["right"] == rr[i]);
      CHECK(c["left_cell"]["model.gain_factor"] == c["right_cell"]["model.gain_factor"]);
      CHECK(c["left_cell"]["predictor"] == "SP");
      CHECK(c["right_cell"]["predictor"] == "none");
    }
  }
  SECTION("one pair that does not hold fails the claim, at that pair") {
    Table t;
    t.set("var_e", {1.0, 2.0, 3.0, 1.5, 1.9, 3.5});
    const auto r = check_one(pair, t);
    CHECK_FALSE(r.pass);
    CHECK(holds(r) == std::vector<bool>{true, false, true});
    CHECK(r.json["checks"][1]["left_cell"]["model.gain_factor"] == 1.0);
    CHECK(r.json["checks"][1]["right"] == 1.9);
  }
  SECTION("by predictor: gain 0.8 against gain 1.2") {
    const auto r = check_one(
        "left = { where = { \"model.gain_factor\" = 0.8 }, metric = \"var_e\", reduce = \"each\" }\nop = \"<\"\n"
        "right = { where = { \"model.gain_factor\" = 1.2 }, metric = \"var_e\", reduce = \"each\" }\n");
    CHECK(r.pass);
    REQUIRE(r.json["checks"].size() == 2);
    for (const auto& c : r.json["checks"]) CHECK(c["left_cell"]["predictor"] == c["right_cell"]["predictor"]);
    CHECK(r.json["checks"][0]["left"] == 1.0);
    CHECK(r.json["checks"][0]["right"] == 3.0);
    CHECK(r.json["checks"][1]["left"] == 1.5);
    CHECK(r.json["checks"][1]["right"] == 3.5);
  }
}

TEST_CASE("monotonic trends along an axis, with tolerance") {
  auto trend = [](const std::string& predictor, const std::string& direction, double tolerance = 0.0) {
    std::ostringstream e;
    e << "kind = \"monotonic\"\nleft = { where = { predictor = \"" << predictor << "\" }, metric = \"var_du\" }\n"
      << "along = \"model.gain_factor\"\ntrend = \"" << direction << "\"\ntolerance = " << tolerance << "\n";
    return e.str();
  };
  // var_du: SP 0.1, 0.2, 0.4; none 0.3, 0.2, 0.1
  const auto up = check_one(trend("SP", "increasing"));
  CHECK(up.pass);
  REQUIRE(up.json["checks"].size() == 3);
  CHECK(up.json["checks"][0] == nlohmann::json{{"x", 0.8}, {"value", 0.1}});
  CHECK(up.json["checks"][2] == nlohmann::json{{"x", 1.2}, {"value", 0.4}});
  CHECK_FALSE(check_one(trend("SP", "decreasing")).pass);
  CHECK(check_one(trend("none", "decreasing")).pass);
  CHECK_FALSE(check_one(trend("none", "increasing")).pass);

  Table dip;  // SP 0.1, 0.2, 0.19: increasing within 0.02, not within 0.005
  dip.set("var_du", {0.1, 0.2, 0.19, 0.3, 0.2, 0.1});
  CHECK(check_one(trend("SP", "increasing", 0.02), dip).pass);
  CHECK_FALSE(check_one(trend("SP", "increasing", 0.005), dip).pass);

  Table hole;  // a NaN breaks the trend
  hole.set("var_du", {0.1, NaN, 0.4, 0.3, 0.2, 0.1});
  CHECK_FALSE(check_one(trend("SP", "increasing", 1.0), hole).pass);
}

TEST_CASE("monotonic: the trend is checked along each line of cells that agree on the other coordinates") {
  // both predictors: SP 0.1, 0.2, 0.4 and none 0.5, 0.6, 0.7 each increase along the gain, but the six
  // values taken as one sequence in x (0.1, 0.5, 0.2, …) do not
  const std::string both = "kind = \"monotonic\"\nleft = { where = {}, metric = \"var_du\" }\n"
                           "along = \"model.gain_factor\"\ntrend = \"increasing\"\n";
  Table rising;
  rising.set("var_du", {0.1, 0.2, 0.4, 0.5, 0.6, 0.7});
  const auto r = check_one(both, rising);
  CHECK(r.pass);
  REQUIRE(r.json["checks"].size() == 6);
  CHECK(r.json["checks"][0]["line"] == nlohmann::json{{"predictor", "SP"}});
  CHECK_THAT(r.detail, Catch::Contains("{\"predictor\":\"none\"}: 0.8→0.5 1→0.6 1.2→0.7"));
  Table one_falls;  // none falls: the claim fails and names that line
  one_falls.set("var_du", {0.1, 0.2, 0.4, 0.7, 0.6, 0.5});
  const auto f = check_one(both, one_falls);
  CHECK_FALSE(f.pass);
  CHECK_THAT(f.detail, Catch::Contains("1.2→0.5 ✗"));
  CHECK_THAT(f.detail, !Catch::Contains("0.4 ✗"));
}

TEST_CASE("a claim marked as a deviation is evaluated and recorded, not hidden") {
  const auto r = check_one(
      "name = \"paper\"\nclaim = \"SP beats none at every gain by 2x\"\n"
      "deviation = \"our faithful reading does not reproduce it\"\n"
      "left = { where = { predictor = \"SP\" }, metric = \"var_e\", reduce = \"max\" }\nop = \"<\"\nvalue = 1.0\n");
  CHECK_FALSE(r.pass);
  CHECK(r.json["pass"] == false);
  CHECK(r.json["deviation"] == "our faithful reading does not reproduce it");
  CHECK(r.json["claim"] == "SP beats none at every gain by 2x");
  CHECK(r.json["checks"][0]["left"] == 3.0);
  // an ordinary claim has no deviation key
  CHECK_FALSE(check_one("left = { where = { predictor = \"SP\" }, metric = \"var_e\", reduce = \"max\" }\n"
                        "op = \"<\"\nvalue = 1.0\n")
                  .json.contains("deviation"));
}

TEST_CASE("several claims are evaluated in file order, each with its own line") {
  const std::string exps =
      "[[expect]]\nname = \"first\"\nleft = { where = { predictor = \"SP\" }, metric = \"var_e\", reduce = \"min\" }\n"
      "op = \"<\"\nvalue = 10\n"
      "[[expect]]\nname = \"second\"\nleft = { where = { predictor = \"SP\" }, metric = \"var_e\", reduce = \"min\" }\n"
      "op = \">\"\nvalue = 10\n";
  const Checked c = check(exps);
  REQUIRE(c.results.size() == 2);
  CHECK(c.results[0].json["name"] == "first");
  CHECK(c.results[0].pass);
  CHECK(c.results[1].json["name"] == "second");
  CHECK_FALSE(c.results[1].pass);
  const std::string text = document(exps);
  const int first = line_of(text, "[[expect]]\nname = \"first\""), second = line_of(text, "[[expect]]\nname = \"second\"");
  CHECK(c.results[0].json["at"].get<std::string>().rfind("test.toml:" + std::to_string(first) + ":", 0) == 0);
  CHECK(c.results[1].json["at"].get<std::string>().rfind("test.toml:" + std::to_string(second) + ":", 0) == 0);
}

TEST_CASE("parse errors are ConfigErrors naming the entry, what is wrong and the line") {
  const std::string sp_min = "left = { where = { predictor = \"SP\" }, metric = \"var_e\", reduce = \"min\" }\n";
  SECTION("unknown metric, with did-you-mean") {
    const auto msg = parse_error("[[expect]]\nleft = { where = { predictor = \"SP\" }, metric = \"var_ee\", reduce = \"min\" }\n"
                                 "op = \"<\"\nvalue = 1\n");
    CHECK_THAT(msg, Catch::Contains("expect[0].left.metric"));
    CHECK_THAT(msg, Catch::Contains("unknown metric 'var_ee'"));
    CHECK_THAT(msg, Catch::Contains("did you mean 'var_e'"));
  }
  SECTION("a selector that matches no cell") {
    const auto msg = parse_error("[[expect]]\nleft = { where = { predictor = \"KFP\" }, metric = \"var_e\", reduce = \"min\" }\n"
                                 "op = \"<\"\nvalue = 1\n");
    CHECK_THAT(msg, Catch::Contains("expect[0].left.where"));
    CHECK_THAT(msg, Catch::Contains("matches no grid cell"));
    CHECK_THAT(msg, Catch::Contains("KFP"));
  }
  SECTION("a single selector that matches several cells") {
    const auto msg = parse_error("[[expect]]\nleft = { where = { predictor = \"SP\" }, metric = \"var_e\" }\n"
                                 "op = \"<\"\nvalue = 1\n");
    CHECK_THAT(msg, Catch::Contains("expect[0].left.where"));
    CHECK_THAT(msg, Catch::Contains("matches 3 cells"));
    CHECK_THAT(msg, Catch::Contains("reduce"));
  }
  SECTION("the right side is checked too, in the second entry") {
    const std::string exps = "[[expect]]\n" + sp_min + "op = \"<\"\nvalue = 1\n[[expect]]\nname = \"two\"\n" + sp_min +
                             "op = \"<\"\nright = { where = { \"model.gain_factor\" = 0.7 }, metric = \"var_e\", reduce = \"min\" }\n";
    const auto msg = parse_error(exps, "[[expect]]\nname = \"two\"");
    CHECK_THAT(msg, Catch::Contains("expect[1].right.where"));
    CHECK_THAT(msg, Catch::Contains("matches no grid cell"));
  }
  SECTION("an unknown key, with did-you-mean") {
    const auto msg = parse_error("[[expect]]\n" + sp_min + "oper = \"<\"\nvalue = 1\n", "oper = ");
    CHECK_THAT(msg, Catch::Contains("expect[0].oper"));
    CHECK_THAT(msg, Catch::Contains("did you mean 'op'"));
  }
  SECTION("a bad operator, reduction, kind, axis or trend") {
    CHECK_THAT(parse_error("[[expect]]\n" + sp_min + "op = \"=<\"\nvalue = 1\n"), Catch::Contains("expect[0].op"));
    CHECK_THAT(parse_error("[[expect]]\nleft = { where = {}, metric = \"var_e\", reduce = \"median\" }\nop = \"<\"\nvalue = 1\n"),
               Catch::Contains("'median' is not one of"));
    CHECK_THAT(parse_error("[[expect]]\nkind = \"trend\"\n" + sp_min), Catch::Contains("expect[0].kind"));
    CHECK_THAT(parse_error("[[expect]]\nkind = \"monotonic\"\nleft = { where = { predictor = \"SP\" }, metric = \"var_e\" }\n"
                           "along = \"predictor.alpha\"\ntrend = \"increasing\"\n"),
               Catch::Contains("'predictor.alpha' is not a grid axis"));
    CHECK_THAT(parse_error("[[expect]]\nkind = \"monotonic\"\nleft = { where = { predictor = \"SP\" }, metric = \"var_e\" }\n"
                           "along = \"model.gain_factor\"\ntrend = \"up\"\n"),
               Catch::Contains("expect[0].trend"));
  }
  SECTION("exactly one of right and value") {
    CHECK_THAT(parse_error("[[expect]]\n" + sp_min + "op = \"<\"\n"), Catch::Contains("exactly one of"));
    CHECK_THAT(parse_error("[[expect]]\n" + sp_min + "op = \"<\"\nvalue = 1\nright = { where = {}, metric = \"var_e\", "
                                                     "reduce = \"max\" }\n"),
               Catch::Contains("exactly one of"));
    CHECK_THAT(parse_error("[[expect]]\n" + sp_min + "op = \"<\"\nvalue = \"one\"\n"), Catch::Contains("expect[0].value"));
  }
}

// ---------------------------------------------------------------------------
// Through the CLI: exit codes and summary.json

namespace {





// Noise-free Smith + PI with a perfect model: after the set-point step the
// integral action removes the offset; no predictor gives the same loop a
// larger error. Metrics over [100, 300).
std::string real_experiment(const std::string& expectations) {
  return std::string("[experiment]\nname = \"e\"\nsamples = 300\n") + first_order_plant +
         "\n[predictor]\nplugin = \"smith\"\n\n[controller]\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\n"
         "\n[setpoint]\nsteps = [{ at = 10, value = 1.0 }]\n\n[metrics]\nstart = 100\n"
         "\n[grid]\n\"predictor.alpha\" = [1.0, 0.5]\n\n" + expectations;
}

const std::string offset_gone =
    "[[expect]]\nname = \"no-offset\"\nclaim = \"PI removes the offset\"\n"
    "left = { where = { \"predictor.alpha\" = 1.0 }, metric = \"offset\", abs = true }\nop = \"<\"\nvalue = 1e-3\n";
const std::string impossible =
    "[[expect]]\nname = \"impossible\"\nclaim = \"a negative IAE\"\n"
    "left = { where = {}, metric = \"iae\", reduce = \"min\" }\nop = \"<\"\nvalue = 0\n";

}  // namespace

TEST_CASE("the CLI: a passing expectation exits 0, a failing one 3, a deviation 0 — summary.json records each") {
  const Scratch s("cli");
  SECTION("pass") {
    const ExperimentRun r = run_experiment_text(s, "pass", real_experiment(offset_gone));
    INFO(r.err);
    CHECK(r.code == 0);
    REQUIRE(r.summary["expectations"].size() == 1);
    const auto& e = r.summary["expectations"][0];
    CHECK(e["name"] == "no-offset");
    CHECK(e["pass"] == true);
    const double left = e["checks"][0]["left"].get<double>();
    CHECK(left < 1e-3);
    CHECK(left >= 0.0);
    // the value is the cell's mean from the same summary
    CHECK(left == Approx(std::fabs(r.summary["cells"][0]["metrics"]["offset"]["mean"].get<double>())).margin(1e-15));
    CHECK(e["checks"][0]["right"] == 1e-3);
  }
  SECTION("fail") {
    const ExperimentRun r = run_experiment_text(s, "fail", real_experiment(offset_gone + impossible));
    INFO(r.err);
    CHECK(r.code == 3);
    CHECK_THAT(r.err, Catch::Contains("1 expectation(s) failed"));
    REQUIRE(r.summary["expectations"].size() == 2);
    CHECK(r.summary["expectations"][0]["pass"] == true);
    const auto& e = r.summary["expectations"][1];
    CHECK(e["name"] == "impossible");
    CHECK(e["pass"] == false);
    CHECK(e["checks"][0]["holds"] == false);
    const double min_iae = std::min(r.summary["cells"][0]["metrics"]["iae"]["mean"].get<double>(),
                                    r.summary["cells"][1]["metrics"]["iae"]["mean"].get<double>());
    CHECK(e["checks"][0]["left"].get<double>() == min_iae);
    CHECK(min_iae > 0.0);
  }
  SECTION("a failing claim marked as a deviation does not fail the run") {
    const ExperimentRun r = run_experiment_text(s, "deviation",
                          real_experiment(impossible + "deviation = \"recorded, not a failure\"\n" + offset_gone));
    INFO(r.err);
    CHECK(r.code == 0);
    REQUIRE(r.summary["expectations"].size() == 2);
    CHECK(r.summary["expectations"][0]["pass"] == false);
    CHECK(r.summary["expectations"][0]["deviation"] == "recorded, not a failure");
    CHECK(r.summary["expectations"][1]["pass"] == true);
  }
  SECTION("a bad expectation is refused before anything runs: exit 2 with the line") {
    const std::string text = real_experiment("[[expect]]\nleft = { where = {}, metric = \"var_ee\", reduce = \"min\" }\n"
                                             "op = \"<\"\nvalue = 1\n");
    const ExperimentRun r = run_experiment_text(s, "bad", text);
    CHECK(r.code == 2);
    CHECK_THAT(r.err, Catch::Contains("bad.toml:" + std::to_string(line_of(text, "[[expect]]")) + ":"));
    CHECK_THAT(r.err, Catch::Contains("did you mean 'var_e'"));
    CHECK(r.summary.is_null());  // nothing written
  }
}
