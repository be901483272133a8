// Grid expansion (grid.hpp): axes from lists, linspace, logspace, zips and
// plugin choices with their own sub-axes, expanded into cells whose
// coordinates and documents are checked value by value; and the refusals
// (bad values, bad key forms), each naming the grid key and its file:line.
#include "test_support.hpp"

#include "expect.hpp"
#include "grid.hpp"
#include "runner.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <set>
#include <string>
#include <vector>

using namespace delaylab;
using namespace delaylab::test;

namespace {

// The paper's first-order plant under Smith + PI; `grid` is appended.
std::string with_grid(const std::string& grid, const std::string& extra = "") {
  return std::string("[experiment]\nname = \"g\"\nsamples = 50\n") + first_order_plant +
         "\n[predictor]\nplugin = \"smith\"\nalpha = 0.7\n"
         "\n[controller]\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\n"
         "\n[[disturbance]]\nplugin = \"step\"\nat = 20\nsize = 0.4\n" +
         extra + "\n" + grid;
}

Grid expand(const std::string& text) { return expand_grid(ExperimentDocument::parse_string(text, "test.toml")); }

// 1-based line of the first line of `text` containing `needle`.
int line_of(const std::string& text, const std::string& needle) {
  const auto pos = text.find(needle);
  REQUIRE(pos != std::string::npos);
  int line = 1;
  for (std::size_t i = 0; i < pos; ++i) line += text[i] == '\n';
  return line;
}

// "test.toml:<line>:" — where an error should point.
std::string at_line(const std::string& text, const std::string& needle) {
  return "test.toml:" + std::to_string(line_of(text, needle)) + ":";
}

std::string config_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  FAIL("expected a ConfigError");
  return "";
}

double coord(const GridCell& c, const std::string& axis) {
  REQUIRE(c.coords.contains(axis));
  REQUIRE(c.coords[axis].is_number());
  return c.coords[axis].get<double>();
}

}  // namespace

TEST_CASE("no [grid]: one cell with no coordinates, the document unchanged") {
  const Grid g = expand(with_grid(""));
  REQUIRE(g.cells.size() == 1);
  CHECK(g.axes.empty());
  CHECK(g.cells[0].index == 0);
  CHECK(g.cells[0].coords.empty());
  CHECK(g.cells[0].document().resolve(registry()).predictor.params.number("alpha") == 0.7);
}

TEST_CASE("an explicit list: one cell per value, applied to the cell's document") {
  const Grid g = expand(with_grid("[grid]\n\"predictor.alpha\" = [1.0, 0.8, 0.25]\n"));
  REQUIRE(g.cells.size() == 3);
  REQUIRE(g.axes == std::vector<std::string>{"predictor.alpha"});
  const double want[] = {1.0, 0.8, 0.25};
  for (std::size_t i = 0; i < 3; ++i) {
    CHECK(g.cells[i].index == i);
    CHECK(coord(g.cells[i], "predictor.alpha") == want[i]);
    const Experiment e = g.cells[i].document().resolve(registry());
    CHECK(e.predictor.params.number("alpha") == want[i]);
    CHECK(e.controller.params.number("kp") == -1.36);  // untouched
  }
}

TEST_CASE("linspace: count values, both ends included exactly") {
  SECTION("0.8 … 1.2 in 5") {
    const Grid g = expand(with_grid("[grid]\n\"model.gain_factor\" = { linspace = [0.8, 1.2, 5] }\n"));
    REQUIRE(g.cells.size() == 5);
    const double want[] = {0.8, 0.9, 1.0, 1.1, 1.2};
    for (std::size_t i = 0; i < 5; ++i) CHECK(coord(g.cells[i], "model.gain_factor") == Approx(want[i]).epsilon(1e-15));
    CHECK(coord(g.cells.front(), "model.gain_factor") == 0.8);
    CHECK(coord(g.cells.back(), "model.gain_factor") == 1.2);
    // the design model's gain is scaled: b1 = −0.1717 × factor
    for (std::size_t i = 0; i < 5; ++i)
      CHECK(g.cells[i].document().resolve(registry()).design_model.b[0] == Approx(-0.1717 * want[i]).epsilon(1e-12));
  }
  SECTION("an end that lo + (hi − lo)·1 misses in floating point") {
    // −1 + (0.3 − (−1)) = 0.30000000000000004: the last value must still be 0.3
    const Grid g = expand(with_grid("[grid]\n\"controller.kp\" = { linspace = [-1.0, 0.3, 7] }\n"));
    REQUIRE(g.cells.size() == 7);
    CHECK(coord(g.cells.front(), "controller.kp") == -1.0);
    CHECK(coord(g.cells.back(), "controller.kp") == 0.3);
    for (std::size_t i = 0; i < 7; ++i)
      CHECK(coord(g.cells[i], "controller.kp") == Approx(-1.0 + 1.3 * double(i) / 6.0).epsilon(1e-14));
  }
  SECTION("count 1 is the start value") {
    const Grid g = expand(with_grid("[grid]\n\"controller.kp\" = { linspace = [-0.5, 2.0, 1] }\n"));
    REQUIRE(g.cells.size() == 1);
    CHECK(coord(g.cells[0], "controller.kp") == -0.5);
  }
  SECTION("whole numbers of an integer parameter are integers") {
    const Grid g = expand(with_grid("[grid]\n\"disturbance[0].at\" = { linspace = [10, 30, 3] }\n"));
    REQUIRE(g.cells.size() == 3);
    for (std::size_t i = 0; i < 3; ++i)
      CHECK(g.cells[i].document().resolve(registry()).disturbances[0].params.integer("at") == 10 + 10 * long(i));
  }
}

TEST_CASE("logspace: 10^e for count exponents from..to") {
  const Grid g = expand(with_grid("[grid]\n\"controller.ti\" = { logspace = [-2, 1, 4] }\n"));
  REQUIRE(g.cells.size() == 4);
  const double want[] = {0.01, 0.1, 1.0, 10.0};
  for (std::size_t i = 0; i < 4; ++i) {
    CHECK(coord(g.cells[i], "controller.ti") == Approx(want[i]).epsilon(1e-14));
    CHECK(g.cells[i].document().resolve(registry()).controller.params.number("ti") == Approx(want[i]).epsilon(1e-14));
  }
}

TEST_CASE("zipped axes vary together — a length mismatch names the key and its line") {
  SECTION("pairs, not a product") {
    const Grid g = expand(with_grid(
        "[grid.zip.tuning]\n\"controller.kp\" = [-1.0, -1.36, -2.0]\n\"controller.ti\" = [10.0, 14.2, 20.0]\n"));
    REQUIRE(g.cells.size() == 3);
    const double kp[] = {-1.0, -1.36, -2.0}, ti[] = {10.0, 14.2, 20.0};
    for (std::size_t i = 0; i < 3; ++i) {
      CHECK(coord(g.cells[i], "controller.kp") == kp[i]);
      CHECK(coord(g.cells[i], "controller.ti") == ti[i]);
      const Experiment e = g.cells[i].document().resolve(registry());
      CHECK(e.controller.params.number("kp") == kp[i]);
      CHECK(e.controller.params.number("ti") == ti[i]);
    }
  }
  SECTION("a zip times a list: 3 × 2 cells") {
    const Grid g = expand(with_grid("[grid]\n\"predictor.alpha\" = [1.0, 0.5]\n"
                                     "[grid.zip.tuning]\n\"controller.kp\" = [-1.0, -1.36, -2.0]\n"
                                     "\"controller.ti\" = [10.0, 14.2, 20.0]\n"));
    REQUIRE(g.cells.size() == 6);
    // the list axis varies slowest, the zip fastest
    for (std::size_t i = 0; i < 6; ++i) {
      CHECK(coord(g.cells[i], "predictor.alpha") == (i < 3 ? 1.0 : 0.5));
      CHECK(coord(g.cells[i], "controller.kp") == std::vector<double>{-1.0, -1.36, -2.0}[i % 3]);
    }
  }
  SECTION("mismatch") {
    const std::string text =
        with_grid("[grid.zip.tuning]\n\"controller.kp\" = [-1.0, -1.36, -2.0]\n\"controller.ti\" = [10.0, 14.2]\n");
    const std::string msg = config_error([&] { expand(text); });
    CHECK_THAT(msg, Catch::Contains("grid.zip.tuning.controller.ti"));
    CHECK_THAT(msg, Catch::Contains(at_line(text, "\"controller.ti\" = [10.0, 14.2]")));
    CHECK_THAT(msg, Catch::Contains("2 vs 3"));
  }
}

TEST_CASE("plugin-choice axes: label, plugin, fixed parameters and per-choice sub-axes") {
  const std::string choices =
      "[[grid.predictor]]\nlabel = \"SP\"\nplugin = \"smith\"\ngrid = { alpha = [1.0, 0.6, 0.2] }\n"
      "[[grid.predictor]]\nlabel = \"SP-half\"\nplugin = \"smith\"\nalpha = 0.5\n"
      "[[grid.predictor]]\nplugin = \"none\"\n";
  SECTION("alone: SP × 3 α, SP-half, none") {
    const Grid g = expand(with_grid("[grid]\n" + choices));
    REQUIRE(g.cells.size() == 5);
    REQUIRE(g.axes == std::vector<std::string>{"predictor", "predictor.alpha"});
    const double alpha[] = {1.0, 0.6, 0.2};
    for (std::size_t i = 0; i < 3; ++i) {
      CHECK(g.cells[i].coords["predictor"] == "SP");
      CHECK(coord(g.cells[i], "predictor.alpha") == alpha[i]);
      const Experiment e = g.cells[i].document().resolve(registry());
      CHECK(e.predictor.entry->name == "smith");
      CHECK(e.predictor.params.number("alpha") == alpha[i]);
    }
    // a fixed parameter is not a coordinate
    CHECK(g.cells[3].coords == nlohmann::json{{"predictor", "SP-half"}});
    CHECK(g.cells[3].document().resolve(registry()).predictor.params.number("alpha") == 0.5);
    // the label defaults to the plugin name; the section is replaced, so the
    // base file's alpha = 0.7 does not reach a predictor that has no alpha
    CHECK(g.cells[4].coords == nlohmann::json{{"predictor", "none"}});
    const Experiment none = g.cells[4].document().resolve(registry());
    CHECK(none.predictor.entry->name == "none");
    CHECK(none.predictor.params.entries().empty());
  }
  SECTION("times a parameter axis: 5 × 2 cells, every coordinate combination once") {
    const Grid g = expand(with_grid("[grid]\n\"model.gain_factor\" = [0.9, 1.1]\n" + choices));
    REQUIRE(g.cells.size() == 10);
    std::set<std::string> seen;
    for (const auto& c : g.cells) {
      CHECK(seen.insert(c.coords.dump()).second);
      const Experiment e = c.document().resolve(registry());
      CHECK(e.design_model.b[0] == Approx(-0.1717 * coord(c, "model.gain_factor")).epsilon(1e-12));
      CHECK(e.predictor.entry->name == (c.coords["predictor"] == "none" ? "none" : "smith"));
    }
    // choices vary slowest: the first two cells are SP α = 1.0 at both gains
    CHECK(g.cells[0].coords == nlohmann::json{{"predictor", "SP"}, {"predictor.alpha", 1.0}, {"model.gain_factor", 0.9}});
    CHECK(g.cells[1].coords == nlohmann::json{{"predictor", "SP"}, {"predictor.alpha", 1.0}, {"model.gain_factor", 1.1}});
    CHECK(g.cells[9].coords == nlohmann::json{{"predictor", "none"}, {"model.gain_factor", 1.1}});
  }
  SECTION("two choice axes multiply") {
    const Grid g = expand(with_grid("[grid]\n" + choices +
                                     "[[grid.controller]]\nlabel = \"PI\"\nplugin = \"pid\"\nkp = -1.36\nti = 14.2\n"
                                     "[[grid.controller]]\nlabel = \"P\"\nplugin = \"pid\"\nkp = -0.5\n"));
    REQUIRE(g.cells.size() == 10);
    std::size_t p_only = 0;
    for (const auto& c : g.cells) {
      const Experiment e = c.document().resolve(registry());
      if (c.coords["controller"] == "P") {
        ++p_only;
        CHECK(e.controller.params.number("kp") == -0.5);
        CHECK(e.controller.params.number("ti") == 0.0);  // the default, not the base file's 14.2
      }
    }
    CHECK(p_only == 5);
  }
}

TEST_CASE("a choice that sets another section `with` it: one axis of (predictor, controller) schemes") {
  const std::string schemes =
      "[[grid.controller]]\nlabel = \"SP+PI\"\nplugin = \"pid\"\nti = 14.2\ngrid = { kp = [-0.5, -1.0] }\n"
      "with = { predictor = { plugin = \"smith\", alpha = 1.0 } }\n"
      "[[grid.controller]]\nlabel = \"IMC+PI\"\nplugin = \"pid\"\nkp = -0.5\nti = 14.2\n"
      "with = { predictor = { plugin = \"imc\" } }\n"
      "grid = { \"predictor.lambda\" = [0.0, 0.5, 0.9] }\n"
      "[[grid.controller]]\nlabel = \"MV\"\nplugin = \"minimum_variance\"\n";
  SECTION("each scheme's cells have its predictor and its own knob; a choice without `with` keeps [predictor]") {
    const Grid g = expand(with_grid("[grid]\n" + schemes));
    REQUIRE(g.cells.size() == 6);  // 2 + 3 + 1: the schemes, not every pairing
    REQUIRE(g.axes == std::vector<std::string>{"controller", "controller.kp", "predictor.lambda"});
    for (std::size_t i = 0; i < 2; ++i) {
      const Experiment e = g.cells[i].document().resolve(registry());
      CHECK(g.cells[i].coords["controller"] == "SP+PI");
      CHECK(e.predictor.entry->name == "smith");
      CHECK(e.predictor.params.number("alpha") == 1.0);  // the choice's, not the base file's 0.7
      CHECK(e.controller.params.number("kp") == coord(g.cells[i], "controller.kp"));
    }
    const double lambda[] = {0.0, 0.5, 0.9};
    for (std::size_t i = 0; i < 3; ++i) {
      const GridCell& c = g.cells[2 + i];
      CHECK(c.coords == nlohmann::json{{"controller", "IMC+PI"}, {"predictor.lambda", lambda[i]}});
      const Experiment e = c.document().resolve(registry());
      CHECK(e.predictor.entry->name == "imc");
      CHECK(e.predictor.params.number("lambda") == lambda[i]);
      CHECK(e.controller.params.number("kp") == -0.5);
    }
    const Experiment mv = g.cells[5].document().resolve(registry());
    CHECK(mv.controller.entry->name == "minimum_variance");
    CHECK(mv.predictor.entry->name == "smith");
    CHECK(mv.predictor.params.number("alpha") == 0.7);  // the file's [predictor]
  }
  SECTION("a bad key of the companion section names the choice's line") {
    const std::string text = with_grid(
        "[[grid.controller]]\nlabel = \"SP+PI\"\nplugin = \"pid\"\nkp = -1.0\nti = 14.2\n"
        "with = { predictor = { plugin = \"smith\", alhpa = 1.0 } }\n");
    const std::string msg = config_error([&] { resolve_cells(expand(text), registry()); });
    CHECK_THAT(msg, Catch::Contains("alhpa"));
    CHECK_THAT(msg, Catch::Contains("did you mean 'alpha'"));
    CHECK_THAT(msg, Catch::Contains(at_line(text, "[[grid.controller]]")));  // the choice that sets it
  }
  SECTION("refused: its own section, a section that is no plugin's, a table without plugin, a section another axis varies") {
    const std::string own = with_grid(
        "[[grid.controller]]\nplugin = \"pid\"\nwith = { controller = { plugin = \"pid\" } }\n");
    CHECK_THAT(config_error([&] { expand(own); }), Catch::Contains("controller[0].with.controller") &&
                                                     Catch::Contains("not 'controller'"));
    const std::string model = with_grid("[[grid.controller]]\nplugin = \"pid\"\nwith = { model = { gain_factor = 0.8 } }\n");
    CHECK_THAT(config_error([&] { expand(model); }), Catch::Contains("controller[0].with.model") &&
                                                       Catch::Contains(at_line(model, "with = {")));
    const std::string bare = with_grid("[[grid.controller]]\nplugin = \"pid\"\nwith = { predictor = { alpha = 0.5 } }\n");
    CHECK_THAT(config_error([&] { expand(bare); }), Catch::Contains("with its plugin"));
    const std::string twice = with_grid(
        "[[grid.predictor]]\nplugin = \"none\"\n"
        "[[grid.controller]]\nplugin = \"pid\"\nwith = { predictor = { plugin = \"smith\" } }\n");
    CHECK_THAT(config_error([&] { expand(twice); }), Catch::Contains("controller[0].with.predictor") &&
                                                       Catch::Contains("[[grid.predictor]]"));
  }
}

TEST_CASE("cartesian product: counts multiply and the first axis varies slowest") {
  const Grid g = expand(with_grid("[grid]\n\"controller.kp\" = [-1.0, -1.36]\n"
                                   "\"model.gain_factor\" = { linspace = [0.8, 1.2, 3] }\n"
                                   "\"predictor.alpha\" = [1.0, 0.8, 0.6, 0.4]\n"));
  REQUIRE(g.cells.size() == 2 * 3 * 4);
  REQUIRE(g.axes.size() == 3);
  std::set<std::string> seen;
  for (std::size_t i = 0; i < g.cells.size(); ++i) {
    const auto& c = g.cells[i];
    CHECK(c.index == i);
    CHECK(seen.insert(c.coords.dump()).second);
    CHECK(coord(c, "controller.kp") == (i / 12 == 0 ? -1.0 : -1.36));
    CHECK(coord(c, "model.gain_factor") == Approx(0.8 + 0.2 * double((i / 4) % 3)));
    CHECK(coord(c, "predictor.alpha") == Approx(1.0 - 0.2 * double(i % 4)));
  }
  // the cells resolve and can be run
  CHECK(resolve_cells(g, registry()).size() == 24);
}

TEST_CASE("a bad grid value is refused by resolve_cells, naming the grid key and its file:line") {
  SECTION("in a list") {
    const std::string text = with_grid("[grid]\n\"predictor.alpha\" = [1.0, 1.5]\n");
    const Grid g = expand(text);  // expansion does not know the plugin's ranges
    REQUIRE(g.cells.size() == 2);
    const std::string msg = config_error([&] { resolve_cells(g, registry()); });
    CHECK_THAT(msg, Catch::Contains("grid key \"predictor.alpha\""));
    CHECK_THAT(msg, Catch::Contains(at_line(text, "\"predictor.alpha\" = [1.0, 1.5]")));
    CHECK_THAT(msg, Catch::Contains("1.5"));
    CHECK_THAT(msg, Catch::Contains("[0.0, 1.0]"));
  }
  SECTION("in a choice's sub-axis") {
    const std::string text =
        with_grid("[[grid.predictor]]\nlabel = \"SP\"\nplugin = \"smith\"\ngrid = { alpha = [0.5, -0.1] }\n");
    const Grid g = expand(text);
    const std::string msg = config_error([&] { resolve_cells(g, registry()); });
    CHECK_THAT(msg, Catch::Contains("predictor[0].grid.alpha"));
    CHECK_THAT(msg, Catch::Contains(at_line(text, "grid = { alpha")));
  }
  SECTION("a linspace that makes a non-integer for an integer parameter") {
    const std::string text = with_grid("[grid]\n\"disturbance[0].at\" = { linspace = [10, 20, 4] }\n");
    const std::string msg = config_error([&] { resolve_cells(expand(text), registry()); });
    CHECK_THAT(msg, Catch::Contains("disturbance[0].at"));
    CHECK_THAT(msg, Catch::Contains(at_line(text, "\"disturbance[0].at\"")));
  }
  SECTION("a parameter the plugin does not declare") {
    const std::string text = with_grid("[grid]\n\"predictor.alhpa\" = [1.0]\n");
    const std::string msg = config_error([&] { resolve_cells(expand(text), registry()); });
    CHECK_THAT(msg, Catch::Contains("predictor.alhpa"));
    CHECK_THAT(msg, Catch::Contains(at_line(text, "\"predictor.alhpa\"")));
    CHECK_THAT(msg, Catch::Contains("did you mean 'alpha'"));
  }
}

TEST_CASE("bad grid key forms are refused with the key and its line") {
  struct Case {
    const char* grid;
    const char* key;     // named in the message
    const char* needle;  // the line it points at: the value, or a table's header
    const char* says;
  };
  const Case cases[] = {
      {"[grid]\nalpha = [1.0, 0.5]\n", "grid.alpha", "alpha = [1.0, 0.5]", "parameter path"},
      {"[grid]\n\"predictor.alpha\" = []\n", "grid.predictor.alpha", "\"predictor.alpha\" = []", "at least one value"},
      {"[grid]\n\"predictor.alpha\" = 0.5\n", "grid.predictor.alpha", "\"predictor.alpha\" = 0.5", "expected a list"},
      {"[grid]\n\"predictor.alpha\" = { linspace = [0.1, 1.0] }\n", "grid.predictor.alpha", "linspace", "count"},
      {"[grid]\n\"predictor.alpha\" = { linspace = [0.1, 1.0, 0] }\n", "grid.predictor.alpha", "linspace", "≥ 1"},
      {"[grid]\n\"predictor.alpha\" = { range = [0.1, 1.0, 3] }\n", "grid.predictor.alpha", "range", "linspace"},
      {"[grid]\n\"predictor.alpha\" = [1.0, [1, \"a\"]]\n", "grid.predictor.alpha", "[1, \"a\"]", "axis values"},
      {"[[grid.disturbance]]\nplugin = \"step\"\n", "grid.disturbance", "[[grid.disturbance]]", "plant, predictor or controller"},
      {"[[grid.predictor]]\nlabel = \"SP\"\n", "grid.predictor[0]", "[[grid.predictor]]", "plugin = "},
      {"[[grid.predictor]]\nplugin = \"smith\"\ngrid = [1.0]\n", "grid.predictor[0].grid", "grid = [1.0]", "sub-axes"},
      {"[grid.zip.tuning]\n\"controller.kp\" = 1.0\n", "grid.zip.tuning.controller.kp", "\"controller.kp\" = 1.0", "expected a list"},
  };
  for (const auto& c : cases) {
    INFO(c.grid);
    const std::string text = with_grid(c.grid);
    const std::string msg = config_error([&] { expand(text); });
    UNSCOPED_INFO(msg);
    CHECK_THAT(msg, Catch::Contains(c.key));
    CHECK_THAT(msg, Catch::Contains(c.says));
    // the line of the offending value, or the header of the offending table
    CHECK_THAT(msg, Catch::Contains(at_line(text, c.needle)));
  }
}

TEST_CASE("axes keep the order the file writes them, and the first varies slowest") {
  const Grid g = expand(with_grid("[grid]\n\"predictor.alpha\" = [1.0, 0.5]\n\"controller.kp\" = [-1.0, -1.2, -1.4]\n"));
  REQUIRE(g.axes == std::vector<std::string>{"predictor.alpha", "controller.kp"});
  REQUIRE(g.cells.size() == 6);
  CHECK(g.cells[0].coords["predictor.alpha"] == 1.0);
  CHECK(g.cells[2].coords["predictor.alpha"] == 1.0);
  CHECK(g.cells[3].coords["predictor.alpha"] == 0.5);
  CHECK(g.cells[1].coords["controller.kp"] == -1.2);
}

TEST_CASE("two choices with one label are refused naming both lines") {
  const std::string t = with_grid(
      "[[grid.predictor]]\nlabel = \"SP\"\nplugin = \"smith\"\nalpha = 1.0\n"
      "[[grid.predictor]]\nlabel = \"SP\"\nplugin = \"smith\"\nalpha = 0.5\n");
  // each choice is reported at its [[grid.predictor]] header
  const auto first_pos = t.find("[[grid.predictor]]");
  const auto second_pos = t.find("[[grid.predictor]]", first_pos + 1);
  const std::string first = "test.toml:" + std::to_string(line_of(t, "[[grid.predictor]]")) + ":";
  const std::string second = "test.toml:" + std::to_string(1 + std::count(t.begin(), t.begin() + long(second_pos), '\n')) + ":";
  const std::string msg = config_error([&] { expand(t); });
  CHECK_THAT(msg, Catch::Contains("grid.predictor[1].label: a second choice labelled \"SP\""));
  CHECK_THAT(msg, Catch::StartsWith(second));
  CHECK_THAT(msg, Catch::Contains("the first is at " + first));
  // a label defaults to the plugin name: two unlabelled smith choices collide too
  const std::string u = with_grid("[[grid.predictor]]\nplugin = \"smith\"\n[[grid.predictor]]\nplugin = \"smith\"\n");
  CHECK_THAT(config_error([&] { expand(u); }), Catch::Contains("a second choice labelled \"smith\""));
}

TEST_CASE("an axis value that comes twice is refused: its cells could not be told apart") {
  CHECK_THAT(config_error([] { expand(with_grid("[grid]\n\"predictor.alpha\" = [0.5, 1.0, 0.5]\n")); }),
             Catch::Contains("grid.predictor.alpha: the value {\"predictor.alpha\":0.5} comes twice"));
  CHECK_THAT(config_error([] { expand(with_grid("[grid]\n\"predictor.alpha\" = { linspace = [0.5, 0.5, 3] }\n")); }),
             Catch::Contains("comes twice"));
  // zipped: the pair repeats, not one value
  CHECK_NOTHROW(expand(with_grid("[grid.zip.t]\n\"controller.kp\" = [-1.0, -1.0]\n\"controller.ti\" = [10.0, 14.0]\n")));
  CHECK_THAT(config_error([] {
               expand(with_grid("[grid.zip.t]\n\"controller.kp\" = [-1.0, -1.0]\n\"controller.ti\" = [10.0, 10.0]\n"));
             }),
             Catch::Contains("grid.zip.t: the value"));
}

TEST_CASE("one coordinate on two axes is refused") {
  const std::string t = with_grid(
      "[grid]\n\"predictor.alpha\" = [1.0, 0.5]\n[grid.zip.z]\n\"predictor.alpha\" = [0.2, 0.3]\n"
      "\"controller.kp\" = [-1.0, -1.2]\n");
  CHECK_THAT(config_error([&] { expand(t); }),
             Catch::Contains("'predictor.alpha' is an axis of grid key \"predictor.alpha\" too"));
}

TEST_CASE("replicates and name are the grid's, not a cell's: refused as axes") {
  CHECK_THAT(config_error([] { expand(with_grid("[grid]\n\"experiment.replicates\" = [1, 2]\n")); }),
             Catch::Contains("grid.experiment.replicates: 'experiment.replicates' is one for the whole grid"));
  CHECK_THAT(config_error([] { expand(with_grid("[grid]\n\"experiment.name\" = [\"a\", \"b\"]\n")); }),
             Catch::Contains("is one for the whole grid"));
}

TEST_CASE("non-finite generated values are refused at the key's line") {
  const std::string t = with_grid("[grid]\n\"predictor.alpha\" = { logspace = [300, 400, 3] }\n");
  const std::string msg = config_error([&] { expand(t); });
  CHECK_THAT(msg, Catch::StartsWith(at_line(t, "logspace")));
  CHECK_THAT(msg, Catch::Contains("overflows a double"));
  CHECK_THAT(config_error([] { expand(with_grid("[grid]\n\"predictor.alpha\" = { linspace = [0, inf, 3] }\n")); }),
             Catch::Contains("linspace needs finite ends"));
  CHECK_THAT(config_error([] { expand(with_grid("[grid]\n\"predictor.alpha\" = [0.5, nan]\n")); }),
             Catch::Contains("nan is no value of any parameter"));
}

TEST_CASE("count_cells: the grid's size from its axes' lengths before anything is built") {
  auto count = [](const std::string& grid) { return count_cells(ExperimentDocument::parse_string(with_grid(grid), "t")); };
  CHECK(count("") == std::optional<std::size_t>(1));
  CHECK(count("[grid]\n\"predictor.alpha\" = [1.0, 0.8, 0.25]\n\"controller.kp\" = { linspace = [-1, -2, 4] }\n") ==
        std::optional<std::size_t>(12));
  CHECK(count("[grid.zip.t]\n\"controller.kp\" = [-1.0, -1.2]\n\"controller.ti\" = [10.0, 14.2]\n") ==
        std::optional<std::size_t>(2));
  // choices: the sum of their sub-grids, times the other axes
  const std::string choices =
      "[grid]\n\"controller.kp\" = [-1.0, -1.2]\n[[grid.predictor]]\nplugin = \"smith\"\ngrid = { alpha = [1.0, 0.5, 0.2] }\n"
      "[[grid.predictor]]\nplugin = \"kfp\"\n";
  CHECK(count(choices) == std::optional<std::size_t>(8));
  CHECK(count(choices) == expand(with_grid(choices)).cells.size());
  // a 10^6 × 10^6 grid is counted, not built; 10^10 × 10^10 overflows 2^64
  CHECK(count("[grid]\n\"controller.kp\" = { linspace = [-1, -2, 1000000] }\n"
              "\"controller.ti\" = { linspace = [1, 20, 1000000] }\n") == std::optional<std::size_t>(1000000000000));
  CHECK_FALSE(count("[grid]\n\"controller.kp\" = { linspace = [-1, -2, 10000000000] }\n"
                    "\"controller.ti\" = { linspace = [1, 20, 10000000000] }\n")
                  .has_value());
}

TEST_CASE("a list-valued axis: its coordinate is the list and `where` matches it whole") {
  const Grid g = expand(with_grid("[grid]\n\"model.a\" = [[-0.9321], [-0.9, 0.01]]\n"));
  REQUIRE(g.cells.size() == 2);
  CHECK(g.cells[1].coords["model.a"] == nlohmann::json::array({-0.9, 0.01}));
  CHECK(select_cells(g, nlohmann::json::parse(R"({"model.a": [-0.9, 0.01]})")) == std::vector<std::size_t>{1});
  CHECK(select_cells(g, nlohmann::json::parse(R"({"model.a": [[-0.9321], [-0.9, 0.01]]})")) ==
        std::vector<std::size_t>{0, 1});
}

TEST_CASE("a cell's document is the grid's with the cell's values set, without the grid's own tables") {
  const Grid g = expand(with_grid("[grid]\n\"experiment.samples\" = [60, 80]\n\"predictor.alpha\" = [1.0, 0.5]\n",
                                  "\n[metrics]\nstart = 5\n"));
  REQUIRE(g.cells.size() == 4);
  const ExperimentDocument doc = g.cells[3].document();
  CHECK(doc.integer_at("experiment.samples") == std::optional<std::int64_t>(80));
  CHECK_FALSE(doc.integer_at("grid.x").has_value());
  const Experiment e = doc.resolve(registry());
  CHECK(e.samples == 80);
  CHECK(e.predictor.params.number("alpha") == 0.5);
  // a cell's integers, its own or the file's, without making its document when nothing of it changed
  CHECK(g.cells[2].integer_at("experiment.samples") == std::optional<std::int64_t>(80));
  CHECK(g.cells[1].integer_at("experiment.samples") == std::optional<std::int64_t>(60));
  CHECK(g.cells[1].integer_at("metrics.start") == std::optional<std::int64_t>(5));
  // one cell's document does not change another's
  CHECK(g.cells[0].document().resolve(registry()).predictor.params.number("alpha") == 1.0);
}

TEST_CASE("a change that cannot apply is refused when the grid is expanded, as the first cell it fails in") {
  // the first choice has one [[disturbance]] to set; the second's sub-axis names one the file does not have
  const std::string t = with_grid(
      "[grid]\n\"disturbance[0].at\" = [10, 30]\n"
      "[[grid.predictor]]\nplugin = \"smith\"\n"
      "[[grid.predictor]]\nlabel = \"late\"\nplugin = \"smith\"\ngrid = { \"disturbance[3].size\" = [0.1, 0.2] }\n");
  const std::string msg = config_error([&] { expand(t); });
  CHECK_THAT(msg, Catch::Contains("'disturbance[3]' does not exist (the file has 1 [[disturbance]] entries)"));
  CHECK_THAT(msg, Catch::Contains("grid key \"predictor[1].grid.disturbance[3].size\""));
  // without the second choice every cell applies
  const Grid g = expand(with_grid("[grid]\n\"disturbance[0].at\" = [10, 30]\n[[grid.predictor]]\nplugin = \"smith\"\n"));
  CHECK(g.cells.size() == 2);
  CHECK(g.cells[1].document().resolve(registry()).disturbances[0].params.integer("at") == 30);
}
