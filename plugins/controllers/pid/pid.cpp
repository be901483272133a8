// pid — PI/PID on the predicted output (Eq. 13, docs/conventions.md, convention 7).
//
//   e(t) = y*(t) − ŷ(t+d|t)        (lookahead: y*(t+d) − ŷ(t+d|t))
//   I(t) = I(t−1) + e(t)           the rectangle (backward) sum Σ_{k≤t} e(k)
//   D(t) = Tf/(Tf+1) · D(t−1) + Td/(Tf+1) · (e(t) − e(t−1)),   Tf = Td/N
//          the backward-difference derivative through a first-order filter,
//          from rest: e(−1) = D(−1) = 0 (convention 1)
//   u(t) = Kp [e(t) + I(t)/Ti + D(t)],  clamped to [u_min, u_max]
//
// Times Ti, Td are in samples; ti = 0 means no integral action. Anti-windup
// by conditional integration: when u saturates and e(t) would push it further
// out, I(t) keeps its previous value. The paper's τ_I = 574 (its own time
// unit) is the first-order plant's time constant, −1/ln 0.9321 ≈ 14.2 samples.
#include <delaylab/plugin.hpp>

#include <cmath>
#include <limits>

namespace {
using namespace delaylab;

class PidController final : public Controller {
 public:
  static constexpr PluginInfo info{"pid", "1.0.0", "PI/PID on the predicted output (Eq. 13), with anti-windup"};
  static std::vector<ParamDecl> parameters() {
    constexpr double inf = std::numeric_limits<double>::infinity();
    return {ParamDecl::number("kp").written("K_p").describe("proportional gain Kp (the paper: −1.36)"),
            ParamDecl::number("ti", 0.0).at_least(0.0).in_unit("samples").written("T_i").describe(
                "integral time Ti; 0 = no integral action"),
            ParamDecl::number("td", 0.0).at_least(0.0).in_unit("samples").written("T_d").describe("derivative time Td"),
            ParamDecl::number("derivative_filter", 10.0).above(0.0).written("N").describe(
                "N: the derivative filter's Tf = Td/N"),
            ParamDecl::boolean("lookahead", false).written("look-ahead").describe("use y*(t+d) in e(t) instead of y*(t)"),
            ParamDecl::number("u_min", -inf).written("u_min").describe("lower output limit"),
            ParamDecl::number("u_max", inf).written("u_max").describe("upper output limit")};
  }
  explicit PidController(const BuildContext& ctx)
      : kp_(ctx.params.number("kp")),
        ti_(ctx.params.number("ti")),
        td_(ctx.params.number("td")),
        tf_(td_ / ctx.params.number("derivative_filter")),
        u_min_(ctx.params.number("u_min")),
        u_max_(ctx.params.number("u_max")),
        setpoint_index_(ctx.params.boolean("lookahead") ? static_cast<std::size_t>(ctx.model->delay) : 0),
        delay_(ctx.model->delay) {
    if (u_min_ >= u_max_) throw ParamError("u_max", "u_max must be greater than u_min");
    // the law divides by Ti and by Td/N + 1: a Ti or N so small that it overflows is no tuning
    if (ti_ > 0.0 && !std::isfinite(1.0 / ti_)) throw ParamError("ti", "1/Ti overflows: give 0 (no integral action) or a Ti of at least 1e-300");
    if (!std::isfinite(tf_)) throw ParamError("derivative_filter", "Td/N overflows: N is too small for Td");
  }

 protected:
  double do_compute(const ControlInput& in) override {
    const double e = in.setpoint[setpoint_index_] - in.prediction->delay_compensated();
    if (td_ > 0.0) {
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
    return true;
  }
  std::unique_ptr<ControllerLanes> do_lanes() const override { return std::make_unique<Lanes>(*this); }
  // Without limits the law is linear: state [I(t−1), D(t−1), e(t−1)] (the
  // parts in use), inputs y*(t … t+d+1), ŷ(t … t+d|t), y, and
  //   e = y*(t or t+d) − ŷ(t+d|t),  u = Kp [e + (I(t−1) + e)/Ti + (Tf D(t−1) + Td (e − e(t−1)))/(Tf + 1)].
  Linearity do_linearity() const override {
    if (std::isfinite(u_min_) || std::isfinite(u_max_))
      return Linearity::none("the output is limited to [u_min, u_max], with conditional integration (anti-windup)");
    const int m = 2 * delay_ + 4;  // y*(t … t+d+1), ŷ(t … t+d|t), y
    Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(m);
    e(static_cast<Eigen::Index>(setpoint_index_)) = 1.0;
    e(delay_ + 2 + delay_) = -1.0;  // ŷ(t+d|t)
    const bool integral = ti_ > 0.0, derivative = td_ > 0.0;
    const int S = (integral ? 1 : 0) + (derivative ? 2 : 0);
    const int iI = 0, iD = integral ? 1 : 0, iE = iD + 1;
    LinearRealization r;
    r.A = Eigen::MatrixXd::Zero(S, S);
    r.B = Eigen::MatrixXd::Zero(S, m);
    r.C = Eigen::MatrixXd::Zero(1, S);
    r.D = kp_ * e;
    if (integral) {  // I(t) = I(t−1) + e
      r.A(iI, iI) = 1.0;
      r.B.row(iI) = e;
      r.C(0, iI) = kp_ / ti_;
      r.D += kp_ / ti_ * e;
    }
    if (derivative) {  // D(t) = (Tf D(t−1) + Td (e − e(t−1)))/(Tf + 1), e(t) kept
      const double g = 1.0 / (tf_ + 1.0);
      r.A(iD, iD) = tf_ * g;
      r.A(iD, iE) = -td_ * g;
      r.B.row(iD) = td_ * g * e;
      r.B.row(iE) = e;
      r.C(0, iD) = kp_ * tf_ * g;
      r.C(0, iE) = -kp_ * td_ * g;
      r.D += kp_ * td_ * g * e;
    }
    return Linearity::of(std::move(r));
  }

 private:
  // do_compute on every lane at once (<delaylab/lanes.hpp>): the law's
  // arithmetic on LaneDouble, the limits and the conditional integration
  // lane by lane, where a lane's u may leave [u_min, u_max]
  class Lanes final : public ControllerLanes {
   public:
    explicit Lanes(const PidController& c) : c_{c.kp_, c.ti_, c.td_, c.tf_, c.u_min_, c.u_max_, c.setpoint_index_, c.delay_} {}
    void restart(std::span<const RandomStream, lane_width>) override { integral_ = e_prev_ = deriv_ = LaneDouble(0.0); }
    void compute(long, const double*, std::span<const double> setpoint, const double* yhat, const double*,
                 double* out) override {
      const LaneDouble e =
          setpoint[c_.setpoint_index] - LaneDouble::load(yhat + static_cast<std::size_t>(c_.delay) * lane_width);
      if (c_.td > 0.0) {
        deriv_ = (c_.tf * deriv_ + c_.td * (e - e_prev_)) / (c_.tf + 1.0);
        e_prev_ = e;
      }
      const LaneDouble integral = integral_ + e;
      LaneDouble v = c_.ti > 0.0 ? e + integral / c_.ti : e;
      if (c_.td > 0.0) v += deriv_;
      const LaneDouble u = c_.kp * v;
      if (!c_.limited) {  // u never passes ±∞: the unlimited branch of do_compute in every lane
        integral_ = integral;
        u.store(out);
        return;
      }
      // do_compute's clamp and anti-windup in every lane, by selects instead
      // of branches (a lane's saturation comes and goes with its noise): where
      // u passes a limit it is the limit, and the sum moves on where u is
      // inside or the error drives it back inside
      const LaneDouble kpe = c_.kp * e;
      const auto clamp = [this](Half uk, Half kpe_k, Half summed, Half& sum) {
        const Half zero{0.0, 0.0}, hi{c_.u_max, c_.u_max}, lo{c_.u_min, c_.u_min};
        const HalfBits over = uk > hi, under = uk < lo;  // all ones or all zeros, lane by lane
        // kept where u passes a limit and the error does not drive it back (NaN: kept, as there)
        const HalfBits kept = (over & ~(kpe_k <= zero)) | (under & ~(kpe_k >= zero));
        sum = LaneDouble::select(kept, sum, summed);
        return LaneDouble::select(over, hi, LaneDouble::select(under, lo, uk));
      };
      LaneDouble::halves(clamp(u.lo, kpe.lo, integral.lo, integral_.lo), clamp(u.hi, kpe.hi, integral.hi, integral_.hi))
          .store(out);
    }

   private:
    using Half = LaneDouble::Half;
    using HalfBits = LaneDouble::HalfBits;
    struct Law {
      double kp, ti, td, tf, u_min, u_max;
      std::size_t setpoint_index;
      int delay;
      bool limited = std::isfinite(u_min) || std::isfinite(u_max);
    } c_;
    LaneDouble integral_, e_prev_, deriv_;
  };

  double kp_, ti_, td_, tf_, u_min_, u_max_;
  std::size_t setpoint_index_;  // 0: y*(t); d: y*(t+d) (lookahead)
  int delay_;
  double integral_ = 0.0, e_prev_ = 0.0, deriv_ = 0.0;
};
}  // namespace

DELAYLAB_PLUGIN(PidController)
