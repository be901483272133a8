// pid — PI/PID on the predicted output (Eq. 13, DESIGN.md convention 7).
//
//   e(t) = y*(t) − ŷ(t+d|t)        (lookahead: y*(t+d) − ŷ(t+d|t))
//   I(t) = I(t−1) + e(t)           the rectangle (backward) sum Σ_{k≤t} e(k)
//   D(t) = Tf/(Tf+1) · D(t−1) + Td/(Tf+1) · (e(t) − e(t−1)),   Tf = Td/N
//          the backward-difference derivative through a first-order filter
//   u(t) = Kp [e(t) + I(t)/Ti + D(t)],  clamped to [u_min, u_max]
//
// Times Ti, Td are in samples; ti = 0 means no integral action. Anti-windup
// by conditional integration: when u saturates and e(t) would push it further
// out, I(t) keeps its previous value. The paper's τ_I = 574 (its own time
// unit) is the first-order plant's time constant, −1/ln 0.9321 ≈ 14.2 samples.
#include <delaylab/plugin.hpp>

#include <limits>

namespace {
using namespace delaylab;

class PidController final : public Controller {
 public:
  static constexpr PluginInfo info{"pid", "1.0.0", "PI/PID on the predicted output (Eq. 13), with anti-windup"};
  static std::vector<ParamDecl> parameters() {
    constexpr double inf = std::numeric_limits<double>::infinity();
    return {ParamDecl::number("kp").describe("proportional gain Kp (the paper: −1.36)"),
            ParamDecl::number("ti", 0.0).at_least(0.0).in_unit("samples").describe(
                "integral time Ti; 0 = no integral action"),
            ParamDecl::number("td", 0.0).at_least(0.0).in_unit("samples").describe("derivative time Td"),
            ParamDecl::number("derivative_filter", 10.0).above(0.0).describe("N: the derivative filter's Tf = Td/N"),
            ParamDecl::boolean("lookahead", false).describe("use y*(t+d) in e(t) instead of y*(t)"),
            ParamDecl::number("u_min", -inf).describe("lower output limit"),
            ParamDecl::number("u_max", inf).describe("upper output limit")};
  }
  explicit PidController(const BuildContext& ctx)
      : kp_(ctx.params.number("kp")),
        ti_(ctx.params.number("ti")),
        td_(ctx.params.number("td")),
        tf_(td_ / ctx.params.number("derivative_filter")),
        u_min_(ctx.params.number("u_min")),
        u_max_(ctx.params.number("u_max")),
        setpoint_index_(ctx.params.boolean("lookahead") ? static_cast<std::size_t>(ctx.model->delay) : 0) {
    if (u_min_ >= u_max_) throw ParamError("u_max", "u_max must be greater than u_min");
  }

 protected:
  double do_compute(const ControlInput& in) override {
    const double e = in.setpoint[setpoint_index_] - in.prediction->delay_compensated();
    if (td_ > 0.0) {
      if (first_) e_prev_ = e, first_ = false;  // no derivative kick at t = 0
      deriv_ = (tf_ * deriv_ + td_ * (e - e_prev_)) / (tf_ + 1.0);
      e_prev_ = e;
    }
    const double integral = integral_ + e;
    double v = ti_ > 0.0 ? e + integral / ti_ : e;
    if (td_ > 0.0) v += deriv_;
    const double u = kp_ * v;
    // conditional integration: keep I(t) when saturated and e pushes outward
    if (u > u_max_) {
      if (kp_ * e <= 0.0) integral_ = integral;
      return u_max_;
    }
    if (u < u_min_) {
      if (kp_ * e >= 0.0) integral_ = integral;
      return u_min_;
    }
    integral_ = integral;
    return u;
  }
  bool do_restart(const RandomStream&) override {
    integral_ = e_prev_ = deriv_ = 0.0;
    first_ = true;
    return true;
  }

 private:
  double kp_, ti_, td_, tf_, u_min_, u_max_;
  std::size_t setpoint_index_;  // 0: y*(t); d: y*(t+d) (lookahead)
  double integral_ = 0.0, e_prev_ = 0.0, deriv_ = 0.0;
  bool first_ = true;
};
}  // namespace

DELAYLAB_PLUGIN(PidController)
