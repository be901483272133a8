// [model] from = "<form>": a design model of its own, sampled as the plant
// is, so that a mismatch in gain, time constant or dead time (fractional
// included) is a grid axis; its parameters default to the plant's of the
// same form; what does not fit is refused naming the key.
#include "test_support.hpp"

#include "grid.hpp"

#include <delaylab/continuous.hpp>

#include <catch2/catch.hpp>

using namespace delaylab;
using namespace delaylab::test;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

namespace {

const std::string fopdt_plant =
    "[plant]\nplugin = \"fopdt\"\ngain = 2.0\ntau = 10.0\ntheta = 7.5\nts = 1.0\ndisturbance_gain = 0.5\n";

Experiment with_model(const std::string& plant, const std::string& model) {
  return resolve(experiment(plant + "[model]\n" + model, "plugin = \"smith\"\n", "plugin = \"pid\"\nkp = 0.5\nti = 10.0\n"));
}

ArxModel fopdt(double gain, double tau, double theta, double ts) {
  ContinuousModel m;
  m.gain = gain;
  m.den = {tau, 1.0};
  m.dead_time = theta;
  return sample_zoh(m, ts);
}

void check_same(const ArxModel& x, const ArxModel& y) {
  CHECK(x.a == y.a);
  CHECK(x.b == y.b);
  CHECK(x.delay == y.delay);
  CHECK(x.ts == y.ts);
}

}  // namespace

TEST_CASE("the plant's sampled model is the default design model, with its sample time") {
  const Experiment e = with_model(fopdt_plant, "");
  check_same(e.design_model, fopdt(2.0, 10.0, 7.5, 1.0));
  CHECK(e.design_model.disturbance_gain == 0.5);
  CHECK(e.sample_time_s == 1.0);
  CHECK(e.to_json()["experiment"]["sample_time_s"] == 1.0);
  const Experiment arx = resolve(experiment(first_order_plant, "plugin = \"smith\"\n", pi_controller));
  CHECK(arx.sample_time_s == 0.0);
  CHECK(arx.to_json()["experiment"]["sample_time_s"].is_null());
}

TEST_CASE("from = \"fopdt\": the plant's parameters unless given, sampled at the plant's Ts") {
  const Experiment e = with_model(fopdt_plant, "from = \"fopdt\"\ntheta = 6.25\n");
  check_same(e.design_model, fopdt(2.0, 10.0, 6.25, 1.0));
  CHECK(e.design_model.delay == 6);
  CHECK(e.design_model.b.size() == 2);
  CHECK(e.design_model.disturbance_gain == 0.5);
  // every parameter its own, and the gain factor on top
  const Experiment g = with_model(fopdt_plant, "from = \"fopdt\"\ngain = 1.5\ntau = 8.0\ntheta = 7.0\ngain_factor = 2.0\n");
  check_same(g.design_model, fopdt(1.5, 8.0, 7.0, 1.0).with_gain_factor(2.0));
  // another form than the plant's: its parameters are all needed
  const Experiment s = with_model(fopdt_plant, "from = \"sopdt\"\ngain = 2.0\ntau1 = 9.0\ntau2 = 1.0\ntheta = 7.0\n");
  CHECK(s.design_model.a.size() == 2);
  CHECK(s.design_model.delay == 7);
  CHECK_THROWS_WITH(with_model(fopdt_plant, "from = \"sopdt\"\ntau1 = 9.0\ntau2 = 1.0\n"),
                    Contains("model.gain: missing required parameter of [model] from = \"sopdt\""));
  // an ARX plant has no sample time: the model's is needed
  const Experiment a = with_model(first_order_plant, "from = \"fopdt\"\ngain = -2.5\ntau = 14.2\ntheta = 3.0\nts = 1.0\n");
  check_same(a.design_model, fopdt(-2.5, 14.2, 3.0, 1.0));
  CHECK_THROWS_WITH(with_model(first_order_plant, "from = \"fopdt\"\ngain = -2.5\ntau = 14.2\n"),
                    Contains("model.ts: plant 'arx' has no sample time"));
}

TEST_CASE("from = … refuses what does not fit, naming the key and its line") {
  CHECK_THROWS_WITH(with_model(fopdt_plant, "from = \"fopdt\"\ndelay = 3\n"),
                    StartsWith("test.toml:13:1: model.delay: unknown parameter of [model] from = \"fopdt\"") &&
                        Contains("theta"));
  CHECK_THROWS_WITH(with_model(fopdt_plant, "from = \"fodpt\"\n"),
                    StartsWith("test.toml:12:8: model.from:") && Contains("\"fopdt\", \"sopdt\", \"ipdt\", \"tf\""));
  CHECK_THROWS_WITH(with_model(fopdt_plant, "from = \"fopdt\"\nts = 0.5\n"),
                    StartsWith("test.toml:13:6: model.ts:") && Contains("leave model.ts out"));
  CHECK_THROWS_WITH(with_model(fopdt_plant, "from = \"fopdt\"\ntau = 0.0\n"), StartsWith("test.toml:13:7: model.tau:"));
  CHECK_THROWS_WITH(with_model(fopdt_plant, "from = \"fopdt\"\ntheta = -1.0\n"), StartsWith("test.toml:13:9: model.theta:"));
}

TEST_CASE("a grid over the model's dead time, fractional included, is a grid like any other") {
  const Grid grid = expand_grid(ExperimentDocument::parse_string(
      experiment(fopdt_plant + "[model]\nfrom = \"fopdt\"\n", "plugin = \"kfp\"\n", "plugin = \"pid\"\nkp = 0.5\nti = 10.0\n",
                 "[grid]\n\"model.theta\" = { linspace = [5.25, 9.75, 7] }\n"),
      "grid.toml"));
  REQUIRE(grid.cells.size() == 7);
  const std::vector<int> delays = {5, 6, 6, 7, 8, 9, 9};
  const std::vector<std::size_t> lengths = {2, 1, 2, 2, 2, 1, 2};
  for (std::size_t c = 0; c < 7; ++c) {
    const Experiment e = grid.cells[c].document().resolve(registry());
    const double theta = grid.cells[c].coords["model.theta"].get<double>();
    INFO("θ = " << theta);
    check_same(e.design_model, fopdt(2.0, 10.0, theta, 1.0));
    CHECK(e.design_model.delay == delays[c]);
    CHECK(e.design_model.b.size() == lengths[c]);
    CHECK(test::run(e).status.ok());
  }
}
