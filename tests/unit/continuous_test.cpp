// Continuous models sampled with a zero-order hold (<delaylab/continuous.hpp>)
// against the continuous step responses in closed form: for a unit step of u
// from sample 0, the sampled output y(k) equals s(k·Ts − θ) at every sampling
// instant to 1e-12 (relative to max(1, |s|)), for dead times on and off the
// sampling grid; the plant plugins simulate exactly that; a tf equal to a
// named form gives the form's coefficients.
#include "test_support.hpp"

#include "exact.hpp"

#include <delaylab/continuous.hpp>
#include <delaylab/errors.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <functional>

using namespace delaylab;
using namespace delaylab::test;

namespace {

using StepResponse = std::function<double(double)>;  // s(τ), τ ≥ 0 seconds after the step

// The sampled model's response to u = 1 from sample 0, y(0) … y(samples − 1),
// run as the plants run it (Eqs. 6-7).
std::vector<double> sampled_step(const ArxModel& m, long samples) {
  StateSimulation sim(augmented_state_space(m));
  std::vector<double> y;
  for (long k = 0; k < samples; ++k) {
    y.push_back(sim.outputs()[0]);
    sim.step(1.0);
  }
  return y;
}

// Largest |y(k) − s(k Ts − θ)| / max(1, |s|) over the samples.
double worst_error(const std::vector<double>& y, const StepResponse& s, double ts, double theta) {
  double w = 0.0;
  for (std::size_t k = 0; k < y.size(); ++k) {
    const double tau = static_cast<double>(k) * ts - theta;
    const double ref = tau > 0.0 ? s(tau) : 0.0;
    w = std::max(w, std::fabs(y[k] - ref) / std::max(1.0, std::fabs(ref)));
  }
  return w;
}

Params params_of(std::string_view form, const std::vector<std::pair<std::string, ParamValue>>& given) {
  std::vector<std::pair<std::string, ParamValue>> values;
  for (const ParamDecl& d : continuous_form_parameters(form)) {
    ParamValue v = d.default_value.value_or(ParamValue(0.0));
    for (const auto& [name, value] : given)
      if (name == d.name) v = value;
    values.emplace_back(d.name, v);
  }
  return Params(std::move(values));
}

ArxModel sampled(std::string_view form, const std::vector<std::pair<std::string, ParamValue>>& given, double ts) {
  return sample_zoh(continuous_form_model(form, params_of(form, given)), ts);
}

const std::vector<double> dead_times = {0.0, 3.0, 7.5, 7.25, 0.4, 2.999};

}  // namespace

TEST_CASE("fopdt: the sampled step response is the continuous one at every sample") {
  for (double ts : {1.0, 0.3}) {
    for (double tau : {10.0, 2.5, -20.0}) {
      for (double theta : dead_times) {
        const double K = 2.0;
        const ArxModel m = sampled("fopdt", {{"gain", K}, {"tau", tau}, {"theta", theta}}, ts);
        INFO("Ts = " << ts << ", τ = " << tau << ", θ = " << theta);
        const auto s = [&](double t) { return K * (1.0 - std::exp(-t / tau)); };
        CHECK(worst_error(sampled_step(m, 80), s, ts, theta) < 1e-12);
        CHECK(m.ts == ts);
      }
    }
  }
}

TEST_CASE("ipdt: the sampled step response is the continuous ramp at every sample") {
  for (double theta : dead_times) {
    const double K = 0.05;
    INFO("θ = " << theta);
    CHECK(worst_error(sampled_step(sampled("ipdt", {{"gain", K}, {"theta", theta}}, 1.0), 100),
                      [&](double t) { return K * t; }, 1.0, theta) < 1e-12);
    const double tau = 4.0;
    CHECK(worst_error(sampled_step(sampled("ipdt", {{"gain", K}, {"tau", tau}, {"theta", theta}}, 0.5), 100),
                      [&](double t) { return K * (t - tau * (1.0 - std::exp(-t / tau))); }, 0.5, theta) < 1e-12);
  }
}

TEST_CASE("sopdt: both forms, distinct, equal and complex poles, at every sample") {
  const double K = -1.5;
  for (double theta : dead_times) {
    INFO("θ = " << theta);
    for (const auto& taus : {std::pair{8.0, 3.0}, std::pair{5.0, 5.0}}) {
      const double t1 = taus.first, t2 = taus.second;  // not a structured binding: clang 14 cannot capture one
      INFO("τ1 = " << t1 << ", τ2 = " << t2);
      const StepResponse s = t1 != t2 ? StepResponse([&](double t) {
        return K * (1.0 - (t1 * std::exp(-t / t1) - t2 * std::exp(-t / t2)) / (t1 - t2));
      })
                                      : StepResponse([&](double t) { return K * (1.0 - (1.0 + t / t1) * std::exp(-t / t1)); });
      CHECK(worst_error(sampled_step(sampled("sopdt", {{"gain", K}, {"tau1", t1}, {"tau2", t2}, {"theta", theta}}, 1.0), 80),
                        s, 1.0, theta) < 1e-12);
    }
    for (double zeta : {0.0, 0.3, 1.0, 2.0}) {
      const double wn = 0.4;
      INFO("ζ = " << zeta);
      StepResponse s;
      if (zeta < 1.0) {
        const double wd = wn * std::sqrt(1.0 - zeta * zeta);
        s = [=](double t) {
          return K * (1.0 - std::exp(-zeta * wn * t) *
                                (std::cos(wd * t) + zeta / std::sqrt(1.0 - zeta * zeta) * std::sin(wd * t)));
        };
      } else if (zeta == 1.0) {
        s = [=](double t) { return K * (1.0 - std::exp(-wn * t) * (1.0 + wn * t)); };
      } else {
        const double r = std::sqrt(zeta * zeta - 1.0), t1 = 1.0 / (wn * (zeta - r)), t2 = 1.0 / (wn * (zeta + r));
        s = [=](double t) { return K * (1.0 - (t1 * std::exp(-t / t1) - t2 * std::exp(-t / t2)) / (t1 - t2)); };
      }
      CHECK(worst_error(sampled_step(sampled("sopdt", {{"gain", K}, {"zeta", zeta}, {"omega_n", wn}, {"theta", theta}}, 1.0), 80),
                        s, 1.0, theta) < 1e-12);
    }
  }
}

TEST_CASE("a fractional dead time adds one coefficient to B' and pads A with a zero") {
  const ArxModel whole = sampled("fopdt", {{"gain", 2.0}, {"tau", 10.0}, {"theta", 7.0}}, 1.0);
  CHECK(whole.delay == 7);
  CHECK(whole.a.size() == 1);
  CHECK(whole.b.size() == 1);
  CHECK(whole.a[0] == Approx(-std::exp(-0.1)).epsilon(1e-15));
  CHECK(whole.b[0] == Approx(2.0 * (1.0 - std::exp(-0.1))).epsilon(1e-14));
  const ArxModel half = sampled("fopdt", {{"gain", 2.0}, {"tau", 10.0}, {"theta", 7.5}}, 1.0);
  CHECK(half.delay == 7);
  REQUIRE(half.a.size() == 2);
  REQUIRE(half.b.size() == 2);
  CHECK(half.a[0] == Approx(-std::exp(-0.1)).epsilon(1e-15));
  CHECK(half.a[1] == 0.0);
  // the modified z-transform: b1 = K(1 − e^{−(1−f)Ts/τ}), b2 = K(e^{−(1−f)Ts/τ} − e^{−Ts/τ})
  CHECK(half.b[0] == Approx(2.0 * (1.0 - std::exp(-0.05))).epsilon(1e-14));
  CHECK(half.b[1] == Approx(2.0 * (std::exp(-0.05) - std::exp(-0.1))).epsilon(1e-14));
  CHECK(half.static_gain() == Approx(2.0).epsilon(1e-14));
  CHECK_NOTHROW(half.validate());
  // θ a hair off the grid is on it
  const DeadTimeSplit near = split_dead_time(0.3, 0.1);
  CHECK(near.samples == 3);
  CHECK(near.fraction == 0.0);
}

TEST_CASE("a tf equal to a named form gives the form's coefficients") {
  for (double theta : {0.0, 7.5}) {
    const ArxModel f = sampled("fopdt", {{"gain", 2.0}, {"tau", 10.0}, {"theta", theta}}, 1.0);
    const ArxModel t = sampled("tf", {{"gain", 1.0}, {"num", std::vector<double>{2.0}}, {"den", std::vector<double>{10.0, 1.0}},
                                      {"theta", theta}}, 1.0);
    const ArxModel s = sampled("sopdt", {{"gain", 3.0}, {"tau1", 8.0}, {"tau2", 3.0}, {"theta", theta}}, 1.0);
    const ArxModel t2 = sampled("tf", {{"gain", 3.0}, {"num", std::vector<double>{0.0, 1.0}},
                                       {"den", std::vector<double>{24.0, 11.0, 1.0}}, {"theta", theta}}, 1.0);
    for (const auto& [x, y] : {std::pair{&f, &t}, std::pair{&s, &t2}}) {
      REQUIRE(x->a.size() == y->a.size());
      REQUIRE(x->b.size() == y->b.size());
      CHECK(x->delay == y->delay);
      for (std::size_t i = 0; i < x->a.size(); ++i) CHECK(std::fabs(x->a[i] - y->a[i]) <= 1e-15);
      for (std::size_t i = 0; i < x->b.size(); ++i) CHECK(std::fabs(x->b[i] - y->b[i]) <= 1e-15);
    }
  }
}

TEST_CASE("a biproper tf feeds u through one sample later, and a pure gain is a delay") {
  // (s + 1)/(2s + 1) = 1/2 + (1/2)/(2s + 1): y(k) = s(k Ts − θ) with s(t) = 1 − e^{−t/2}/2, left limit at 0
  const ArxModel m = sampled("tf", {{"num", std::vector<double>{1.0, 1.0}}, {"den", std::vector<double>{2.0, 1.0}}}, 1.0);
  CHECK(m.b.size() == 2);
  CHECK(worst_error(sampled_step(m, 40), [](double t) { return 1.0 - 0.5 * std::exp(-t / 2.0); }, 1.0, 0.0) < 1e-12);
  const ArxModel gain = sampled("tf", {{"gain", 3.0}, {"den", std::vector<double>{1.0}}, {"theta", 2.5}}, 1.0);
  CHECK(gain.delay == 2);
  CHECK(worst_error(sampled_step(gain, 10), [](double) { return 3.0; }, 1.0, 2.5) < 1e-15);
}

TEST_CASE("models that are not models are refused, naming the parameter") {
  auto refused = [](std::string_view form, const std::vector<std::pair<std::string, ParamValue>>& given, double ts) {
    try {
      sampled(form, given, ts);
    } catch (const ParamError& e) {
      return e.param();
    }
    return std::string("(accepted)");
  };
  CHECK(refused("fopdt", {{"gain", 2.0}, {"tau", 0.0}}, 1.0) == "tau");
  CHECK(refused("fopdt", {{"gain", 0.0}, {"tau", 1.0}}, 1.0) == "gain");
  CHECK(refused("fopdt", {{"gain", 1.0}, {"tau", 1.0}}, 0.0) == "ts");
  CHECK(refused("fopdt", {{"gain", 1.0}, {"tau", 1.0}, {"theta", 1e6}}, 1.0) == "theta");
  CHECK(refused("sopdt", {{"gain", 1.0}, {"tau1", 2.0}}, 1.0) == "tau2");
  CHECK(refused("sopdt", {{"gain", 1.0}, {"tau1", 2.0}, {"tau2", 1.0}, {"omega_n", 1.0}}, 1.0) == "tau1");
  CHECK(refused("sopdt", {{"gain", 1.0}, {"zeta", 0.5}}, 1.0) == "omega_n");
  CHECK(refused("tf", {{"num", std::vector<double>{1.0, 0.0, 0.0}}, {"den", std::vector<double>{1.0, 1.0}}}, 1.0) == "num");
  CHECK(refused("tf", {{"den", std::vector<double>{0.0, 1.0}}}, 1.0) == "den");
}

TEST_CASE("the plant plugins simulate the sampled model, with ξ at the input or at the output") {
  // a unit step of u from sample 0 through each plugin, noise-free
  struct Case {
    std::string plant;
    StepResponse s;
    double theta;
  };
  const std::vector<Case> cases = {
      {"plugin = \"fopdt\"\ngain = 2.0\ntau = 10.0\ntheta = 7.5\nts = 1.0\n",
       [](double t) { return 2.0 * (1.0 - std::exp(-t / 10.0)); }, 7.5},
      {"plugin = \"ipdt\"\ngain = 0.05\ntheta = 4.2\nts = 1.0\n", [](double t) { return 0.05 * t; }, 4.2},
      {"plugin = \"sopdt\"\ngain = 1.0\nzeta = 0.3\nomega_n = 0.4\ntheta = 2.5\nts = 1.0\n",
       [](double t) {
         const double z = 0.3, w = 0.4, wd = w * std::sqrt(1 - z * z);
         return 1.0 - std::exp(-z * w * t) * (std::cos(wd * t) + z / std::sqrt(1 - z * z) * std::sin(wd * t));
       },
       2.5},
      {"plugin = \"tf\"\nnum = [2.0]\nden = [10.0, 1.0]\ntheta = 7.5\nts = 1.0\n",
       [](double t) { return 2.0 * (1.0 - std::exp(-t / 10.0)); }, 7.5},
  };
  for (const auto& c : cases) {
    for (const char* entry : {"input", "output"}) {
      INFO(c.plant << "disturbance_entry = " << entry);
      const Experiment e = resolve(experiment("[plant]\n" + c.plant + "disturbance_entry = \"" + entry + "\"\n",
                                              "plugin = \"none\"\n", "plugin = \"pid\"\nkp = 1.0\n"));
      const RandomStream rng(1);
      auto plant = PluginRegistry::create<Plant>(*e.plant.entry, BuildContext{e.plant.params, nullptr, rng, 100});
      std::vector<double> y;
      for (int k = 0; k < 100; ++k) {
        y.push_back(plant->measure(0.0).y);
        plant->advance(1.0);
      }
      CHECK(worst_error(y, c.s, 1.0, c.theta) < 1e-12);
      // a unit step of ξ: at the input, the same response; at the output, c/A(q⁻¹) without delay
      auto loaded = PluginRegistry::create<Plant>(*e.plant.entry, BuildContext{e.plant.params, nullptr, rng, 100});
      const ArxModel m = *loaded->model();
      std::vector<double> yl, d(m.a.size() + 1, 0.0);
      double worst_output = 0.0;
      for (int k = 0; k < 100; ++k) {
        yl.push_back(loaded->measure(1.0).y);
        loaded->advance(0.0);
        double dk = 1.0;  // A(q⁻¹) D = ξ
        for (std::size_t i = 0; i < m.a.size(); ++i) dk -= m.a[i] * d[i];
        d.insert(d.begin(), dk);
        d.pop_back();
        worst_output = std::max(worst_output, std::fabs(yl.back() - dk) / std::max(1.0, std::fabs(dk)));
      }
      if (std::string(entry) == "input")
        CHECK(worst_error(yl, c.s, 1.0, c.theta) < 1e-12);
      else
        CHECK(worst_output < 1e-12);
    }
  }
}

TEST_CASE("an unstable process: a loop rejects a load at its input and at its output (one difference equation)") {
  // K/(τs + 1) with τ = −20 s: K is the static gain, the high-frequency gain
  // has the other sign, so a stabilizing PI has K·Kp < −1
  const std::string loop = experiment("[plant]\nplugin = \"fopdt\"\ngain = 1.0\ntau = -20.0\ntheta = 2.5\nts = 1.0\n",
                                      "plugin = \"none\"\n", "plugin = \"pid\"\nkp = -3.0\nti = 20.0\n",
                                      setpoint_step + "[[disturbance]]\nplugin = \"step\"\nat = 200\nsize = 0.1\n", 400);
  const ExactAnalysis input = analyze_exactly(resolve(loop), ExactDepth::exact);
  REQUIRE(input.linear());
  CHECK(input.stable);
  CHECK(std::fabs(input.offset_load) < 1e-12);
  const RunResult run = test::run(resolve(loop));
  REQUIRE(run.status.ok());
  CHECK(std::fabs(run.trace.column("y").back() - 1.0) < 1e-6);  // back at the set point after the load
  // ξ through c/A at the output drives the same unstable root e^{Ts/|τ|} as u does (the process is one
  // difference equation, issue 23): the loop that stabilizes the process rejects this load too
  const Experiment at_output = resolve(loop, {"plant.disturbance_entry=output"});
  const ExactAnalysis output = analyze_exactly(at_output, ExactDepth::exact);
  CHECK(output.stable);
  CHECK(output.spectral_radius == Approx(input.spectral_radius).epsilon(1e-12));  // the same loop
  CHECK(std::fabs(output.offset_load) < 1e-9);
  const RunResult run_output = test::run(at_output);
  REQUIRE(run_output.status.ok());
  CHECK(std::fabs(run_output.trace.column("y").back() - 1.0) < 1e-5);  // 200 samples after the load
}

namespace {
// B'(1) / A(1): the sampled model's static gain (for a model without a pole at 1)
double static_gain(const ArxModel& m) {
  double a = 1.0, b = 0.0;
  for (double c : m.a) a += c;
  for (double c : m.b) b += c;
  return b / a;
}
std::vector<double> repeated_pole_den(int order) {  // (s + 1)^order, highest power first
  std::vector<double> den = {1.0};
  for (int k = 0; k < order; ++k) {
    std::vector<double> next(den.size() + 1, 0.0);
    for (std::size_t i = 0; i < den.size(); ++i) {
      next[i] += den[i];
      next[i + 1] += den[i];
    }
    den = next;
  }
  return den;
}
}  // namespace

TEST_CASE("a model that cannot be sampled to double precision is refused, naming the parameter, never silently wrong") {
  // Issue 24 §5: 1/(s+1)^40 sampled to a static gain of 1.038, 1/(s+1)^60 to
  // a plant that never responds, fopdt τ = 1e-17 at Ts = 1 s to a gain of 0.27
  // (τ = 1e-20: 0). Each is either sampled right (its static gain K to 1e-9)
  // or refused with a ParamError naming the parameter that sets the lag.
  struct Case {
    std::string form;
    std::vector<std::pair<std::string, ParamValue>> given;
    double gain;
    std::string param;
  };
  std::vector<Case> cases = {
      {"fopdt", {{"gain", 2.0}, {"tau", 1e-17}}, 2.0, "tau"},
      {"fopdt", {{"gain", 2.0}, {"tau", 1e-20}}, 2.0, "tau"},
      {"fopdt", {{"gain", 2.0}, {"tau", 1e-17}, {"theta", 2.5}}, 2.0, "tau"},
      {"sopdt", {{"gain", 1.5}, {"tau1", 1e-18}, {"tau2", 3.0}}, 1.5, "tau1"},
  };
  for (int order : {40, 60, 100}) cases.push_back({"tf", {{"den", repeated_pole_den(order)}}, 1.0, "den"});
  for (const Case& c : cases) {
    INFO(c.form << " " << c.param << (c.form == "tf" ? " of order " + std::to_string(std::get<std::vector<double>>(c.given[0].second).size() - 1) : ""));
    try {
      const ArxModel m = sampled(c.form, c.given, 1.0);
      const double g = static_gain(m);
      INFO("accepted with static gain " << g);
      CHECK(std::fabs(g - c.gain) <= 1e-9 * std::fabs(c.gain));
    } catch (const ParamError& e) {
      INFO("refused: " << e.what());
      CHECK(e.param() == c.param);
      CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains("Ts = 1.0 s") && Catch::Matchers::Contains("double precision"));
    }
  }
}

TEST_CASE("the sampling check accepts the models that sample well: moderate orders, integrators, unstable lags") {
  for (int order = 1; order <= 8; ++order) {
    INFO("1/(s+1)^" << order);
    const ArxModel m = sampled("tf", {{"den", repeated_pole_den(order)}, {"theta", 0.5}}, 1.0);
    CHECK(std::fabs(static_gain(m) - 1.0) < 1e-9);
  }
  CHECK_NOTHROW(sampled("ipdt", {{"gain", 0.1}, {"theta", 4.0}}, 1.0));
  CHECK_NOTHROW(sampled("ipdt", {{"gain", 0.1}, {"tau", 3.0}, {"theta", 4.5}}, 1.0));
  CHECK_NOTHROW(sampled("tf", {{"den", std::vector<double>{1.0, 0.0, 0.0}}}, 0.5));  // a double integrator
  CHECK_NOTHROW(sampled("fopdt", {{"gain", 1.0}, {"tau", -5.0}}, 1.0));
  CHECK_NOTHROW(sampled("fopdt", {{"gain", 1.0}, {"tau", 1e-3}}, 1.0));
  CHECK_NOTHROW(sampled("sopdt", {{"gain", 1.0}, {"zeta", 0.05}, {"omega_n", 2.0}}, 0.1));
}

TEST_CASE("lags far apart are sampled right, as a cascade, where the companion form cannot be") {
  // sopdt τ1 = 1e-18 s beside τ2 = 3 s at Ts = 1 s: the companion form's
  // coefficients are 1e18 and 3e17, and its sampled static gain came out
  // inf; the cascade's triangular A keeps each pole apart. The step
  // response is the continuous one in closed form at every sample.
  for (const auto& [t1, t2] : std::vector<std::pair<double, double>>{{1e-18, 3.0}, {3.0, 1e-15}, {1e-12, -4.0}}) {
    for (const double theta : {0.0, 2.5}) {
      INFO("tau1 = " << t1 << ", tau2 = " << t2 << ", theta = " << theta);
      const ArxModel m = sampled("sopdt", {{"gain", 1.5}, {"tau1", t1}, {"tau2", t2}, {"theta", theta}}, 1.0);
      CHECK(std::fabs(static_gain(m) - 1.5) < 1e-9 * 1.5);
      const double slow = std::fabs(t1) > std::fabs(t2) ? t1 : t2;
      // the fast lag settles within 1e-12 s: what is left is K(1 − e^{−t/τ_slow})
      const StepResponse s = [&](double tau) { return 1.5 * (1.0 - std::exp(-tau / slow)); };
      CHECK(worst_error(sampled_step(m, 40), s, 1.0, theta) < 1e-12);
    }
  }
}
