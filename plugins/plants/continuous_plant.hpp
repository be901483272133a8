// The plant of a continuous-time model, sampled exactly (fopdt, sopdt,
// ipdt, tf): the model K e^(−θs) N(s)/D(s) of the plugin's form, in seconds,
// sampled with a zero-order hold at `ts` (<delaylab/continuous.hpp>: the
// fractional dead time through the modified z-transform), once, when the
// instance is built. The sampled model is an ArxModel with ts set: the
// default design model, and what the plant simulates (../arx_process.hpp),
// with the same process noise (on each state of the sampled model's Eqs.
// 6-7 form), measurement noise and disturbance ξ as arx:
//
//   disturbance_entry = "input" (the default): a load at the process input,
//     y = G(s)(u + c ξ): ξ, held like u, goes through the process and its
//     dead time. A controller can act against it, on integrating and unstable
//     processes too; this is what a load disturbance means to engineers.
//   disturbance_entry = "output": c/A(q⁻¹) ξ(t) at the output, without
//     delay, A the sampled denominator: the paper's form (its examples'
//     y(t) − 0.9321 y(t−1) = … + 0.9329 ξ(t)). The process runs as one
//     difference equation, so ξ drives the same roots of A as u does, and a
//     loop that stabilizes an integrating or unstable process rejects it too.
//
// A sample y(t) is the output at t·Ts just before u(t) is applied, so that
// the sampled output equals the continuous one at every sampling instant.
#pragma once

#include "arx_process.hpp"

#include <delaylab/continuous.hpp>
#include <delaylab/plugin.hpp>

#include <string_view>

namespace delaylab::plants {

class ContinuousPlant : public Plant {
 public:
  // The form's parameters (gain, tau, theta, …), then ts and the noises and
  // disturbance entry shared by every continuous plant.
  static std::vector<ParamDecl> parameters_of(std::string_view form) {
    std::vector<ParamDecl> p = continuous_form_parameters(form);
    p.push_back(ParamDecl::number("ts").above(0.0).in_unit("s").written("T_s").for_example(1.0).describe(
        "sample time Ts: u is held over each sample; times may then be given in seconds (at_s, …)"));
    p.push_back(ParamDecl::string("disturbance_entry", "input", {"input", "output"})
                    .written("disturbance entry")
                    .describe("input: ξ is a load at the process input, y = G(s)(u + cξ); output: c/A(q⁻¹) ξ(t) at "
                              "the output without delay (the paper's form)"));
    p.push_back(ParamDecl::number("disturbance_gain", 1.0).written("disturbance gain c").describe("c: the gain of ξ at its entry"));
    p.push_back(ParamDecl::number("process_noise_variance", 0.0).written("process noise variance").at_least(0.0).describe(
        "variance of the white noise w added to each state of the sampled model (Eqs. 6-7, Γ1 = ones)"));
    p.push_back(ParamDecl::number("measurement_noise_variance", 0.0).written("measurement noise variance").at_least(0.0).describe(
        "variance of the white noise v at the output"));
    return p;
  }

  ContinuousPlant(const BuildContext& ctx, std::string_view form)
      : rng_(ctx.rng),
        process_(sampled(ctx.params, form), {}, ctx.params.number("process_noise_variance"),
                 ctx.params.number("measurement_noise_variance"),
                 ctx.params.string("disturbance_entry") == "input" ? ArxProcess::Entry::input
                                                                    : ArxProcess::Entry::output) {}

  std::optional<ArxModel> model() const override { return process_.model(); }

 protected:
  Linearity do_linearity() const override { return Linearity::of(process_.realization()); }
  Measurement do_measure(double xi) override { return process_.measure(xi, rng_); }
  void do_advance(double u) override { process_.advance_loaded(u, rng_); }
  std::unique_ptr<PlantLanes> do_lanes() const override {
    return std::make_unique<plants::ArxProcessLanes>(process_, false);
  }
  bool do_restart(const RandomStream& rng) override {
    rng_ = rng;
    process_.restart();
    return true;
  }

 private:
  RandomStream rng_;
  ArxProcess process_;

  static ArxModel sampled(const Params& p, std::string_view form) {
    ArxModel m = sample_zoh(continuous_form_model(form, p), p.number("ts"));
    m.disturbance_gain = p.number("disturbance_gain");
    return m;
  }
};

}  // namespace delaylab::plants
