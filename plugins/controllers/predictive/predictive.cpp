// predictive — the predictive control law of Eq. 31 on the design model
// (docs/conventions.md, convention 10):
//
//   u(t) = (1/b1) { y*(t+d+1) − [1 − A(q⁻¹)] ŷ(t+d+1) + [b1 − B'(q⁻¹)] u(t) }
//        = (1/b1) [ y*(t+d+1) + Σ_{k=1..n} a_k ŷ(t+d+1−k|t) − Σ_{j=2..n} b_j u(t+1−j) ]
//
// with the predictor's current estimates ŷ(t+i|t); for n > d+1 the terms with
// t+d+1−k < t use the past filtered outputs ŷ(s|s). A deadbeat law for a model
// without disturbance: with a perfect model and no noise, y(t+d+1) = y*(t+d+1).
// Without look-ahead, y*(t+d+1) is read as y*(t): y follows y* d+1 samples late.
// With limits, u(t) is clamped to [u_min, u_max] and the history keeps the
// applied u(t−j), so that the law's B' u term is the input the plant got
// (our anti-windup; the law has no integrator to wind up otherwise).
#include "../predictive_law.hpp"

#include <algorithm>

namespace {
using namespace delaylab;

class Predictive final : public Controller {
 public:
  static constexpr PluginInfo info{"predictive", "1.0.0", "predictive control law (Eq. 31) on the design model"};
  static std::vector<ParamDecl> parameters() { return plugins::predictive_law_parameters(); }
  explicit Predictive(const BuildContext& ctx)
      : law_(ctx, "Eq. 31"), u_past_(law_.b.size(), 0.0), y_past_(law_.a.size(), 0.0) {}
  int needs_horizon_from(int delay) const override {
    return std::max(0, delay + 1 - static_cast<int>(law_.a.size()));
  }

 protected:
  double do_compute(const ControlInput& in) override {
    const Prediction& p = *in.prediction;
    const std::vector<double>& a = law_.a;
    const std::vector<double>& b = law_.b;
    const int n = static_cast<int>(a.size());
    double acc = law_.target(in);
    for (int k = 1; k <= n; ++k) {
      const int i = law_.d + 1 - k;  // ŷ(t+i|t)
      acc += a[static_cast<std::size_t>(k - 1)] * (i >= 0 ? p.at(i) : y_past_[static_cast<std::size_t>(-i - 1)]);
    }
    for (std::size_t j = 1; j < b.size(); ++j) acc -= b[j] * u_past_[j - 1];  // b_{j+1} u(t−j)
    const double u = law_.limit(acc / b[0]);
    // histories: u(t−1), u(t−2), …  and ŷ(t−1|t−1), ŷ(t−2|t−2), …
    std::rotate(u_past_.rbegin(), u_past_.rbegin() + 1, u_past_.rend());
    u_past_[0] = u;
    std::rotate(y_past_.rbegin(), y_past_.rbegin() + 1, y_past_.rend());
    y_past_[0] = p.at(0);
    return u;
  }
  bool do_restart(const RandomStream&) override {
    std::fill(u_past_.begin(), u_past_.end(), 0.0);
    std::fill(y_past_.begin(), y_past_.end(), 0.0);
    return true;
  }
  std::unique_ptr<ControllerLanes> do_lanes() const override { return std::make_unique<Lanes>(law_); }
  // Linear: state [u(t−1) … u(t−n); ŷ(t−1|t−1) … ŷ(t−n|t−n)], the histories
  // above; inputs y*(t … t+d+1), ŷ(t … t+d|t), y.
  Linearity do_linearity() const override {
    if (law_.limited())
      return Linearity::none("the output is limited to [u_min, u_max], the history keeping the applied u (anti-windup)");
    const std::vector<double>& a = law_.a;
    const std::vector<double>& b = law_.b;
    const int n = static_cast<int>(a.size()), nu = static_cast<int>(b.size()), d = law_.d, S = nu + n;
    const int m = 2 * d + 4, yhat0 = d + 2;
    Eigen::RowVectorXd cx = Eigen::RowVectorXd::Zero(S), du = Eigen::RowVectorXd::Zero(m);  // b1 u = cx·x + du·s
    du(law_.lookahead ? d + 1 : 0) = 1.0;
    for (int k = 1; k <= n; ++k) {
      const int i = d + 1 - k;  // ŷ(t+i|t), or a past ŷ(s|s) for i < 0
      if (i >= 0)
        du(yhat0 + i) += a[static_cast<std::size_t>(k - 1)];
      else
        cx(nu + (-i - 1)) += a[static_cast<std::size_t>(k - 1)];
    }
    for (int j = 1; j < nu; ++j) cx(j - 1) -= b[static_cast<std::size_t>(j)];
    cx /= b[0];
    du /= b[0];
    LinearRealization r;
    r.A = Eigen::MatrixXd::Zero(S, S);
    r.B = Eigen::MatrixXd::Zero(S, m);
    r.A.row(0) = cx;  // u(t−1)⁺ = u(t)
    r.B.row(0) = du;
    for (int k = 1; k < nu; ++k) r.A(k, k - 1) = 1.0;
    r.B(nu, yhat0) = 1.0;  // ŷ(t|t)
    for (int k = 1; k < n; ++k) r.A(nu + k, nu + k - 1) = 1.0;
    r.C = cx;
    r.D = du;
    return Linearity::of(std::move(r));
  }

 private:
  // do_compute on every lane at once (<delaylab/lanes.hpp>)
  class Lanes final : public ControllerLanes {
   public:
    explicit Lanes(const plugins::PredictiveLaw& law) : law_(law), u_past_(law.b.size()), y_past_(law.a.size()) {}
    void restart(std::span<const RandomStream, lane_width>) override {
      std::fill(u_past_.begin(), u_past_.end(), LaneDouble(0.0));
      std::fill(y_past_.begin(), y_past_.end(), LaneDouble(0.0));
    }
    void compute(long, const double*, std::span<const double> setpoint, const double* yhat, const double*,
                 double* out) override {
      const std::vector<double>& a = law_.a;
      const std::vector<double>& b = law_.b;
      const int n = static_cast<int>(a.size());
      LaneDouble acc = law_.target(setpoint);
      for (int k = 1; k <= n; ++k) {
        const int i = law_.d + 1 - k;
        acc += a[static_cast<std::size_t>(k - 1)] *
               (i >= 0 ? LaneDouble::load(yhat + static_cast<std::size_t>(i) * lane_width) : y_past_[static_cast<std::size_t>(-i - 1)]);
      }
      for (std::size_t j = 1; j < b.size(); ++j) acc -= b[j] * u_past_[j - 1];
      const LaneDouble u = law_.limit(acc / b[0]);
      std::rotate(u_past_.rbegin(), u_past_.rbegin() + 1, u_past_.rend());
      u_past_[0] = u;
      std::rotate(y_past_.rbegin(), y_past_.rbegin() + 1, y_past_.rend());
      y_past_[0] = LaneDouble::load(yhat);
      u.store(out);
    }

   private:
    plugins::PredictiveLaw law_;
    std::vector<LaneDouble> u_past_, y_past_;
  };

  plugins::PredictiveLaw law_;
  std::vector<double> u_past_, y_past_;
};
}  // namespace

DELAYLAB_PLUGIN(Predictive)
