// incremental_predictive — the incremental (ARIMA) predictive law of Eq. 32,
// aligned like Eq. 31 (docs/conventions.md, convention 11). With p(t) = ŷ(t+d|t):
//
//   b1 Δu(t) = y*(t+d+1) − p(t) + Σ_{i=1..n} a_i [p(t+1−i) − p(t−i)] − Σ_{j=2..n} b_j Δu(t+1−j)
//   u(t) = u(t−1) + Δu(t)
//
// It follows from A Δy(t+d+1) = B' Δu(t) with y(t+d+1) = y*(t+d+1) and
// y(t+d−k) read as p(t−k). The integration in u makes it offset-free with the
// MKFP for steps; with a noise-free perfect model y(t+d+1) = y*(t+d+1).
// Without look-ahead, y*(t+d+1) is read as y*(t).
// With limits, u(t) = u(t−1) + Δu(t) is clamped to [u_min, u_max] and the
// law keeps the applied increment u(t) − u(t−1) and the applied u(t−1):
// the integrator holds the input the plant got and does not wind up.
#include "../predictive_law.hpp"

#include <algorithm>

namespace {
using namespace delaylab;

class IncrementalPredictive final : public Controller {
 public:
  static constexpr PluginInfo info{"incremental_predictive", "1.0.0",
                                   "incremental predictive control law (Eq. 32, ARIMA form)"};
  static std::vector<ParamDecl> parameters() { return plugins::predictive_law_parameters(); }
  explicit IncrementalPredictive(const BuildContext& ctx)
      : law_(ctx, "Eq. 32"), du_past_(law_.b.size(), 0.0), p_past_(law_.a.size() + 1, 0.0) {}

 protected:
  double do_compute(const ControlInput& in) override {
    // p_past_[k] = p(t−k) once p(t) is shifted in
    std::rotate(p_past_.rbegin(), p_past_.rbegin() + 1, p_past_.rend());
    p_past_[0] = in.prediction->delay_compensated();
    const std::vector<double>& a = law_.a;
    const std::vector<double>& b = law_.b;
    double acc = law_.target(in) - p_past_[0];
    for (std::size_t i = 1; i <= a.size(); ++i) acc += a[i - 1] * (p_past_[i - 1] - p_past_[i]);
    for (std::size_t j = 1; j < b.size(); ++j) acc -= b[j] * du_past_[j - 1];  // b_{j+1} Δu(t−j)
    const double u = law_.limit(u_ + acc / b[0]);
    std::rotate(du_past_.rbegin(), du_past_.rbegin() + 1, du_past_.rend());
    du_past_[0] = u - u_;  // the applied Δu(t)
    u_ = u;
    return u_;
  }
  bool do_restart(const RandomStream&) override {
    std::fill(du_past_.begin(), du_past_.end(), 0.0);
    std::fill(p_past_.begin(), p_past_.end(), 0.0);
    u_ = 0.0;
    return true;
  }
  std::unique_ptr<ControllerLanes> do_lanes() const override { return std::make_unique<Lanes>(law_); }
  // Linear: state [u(t−1); p(t−1) … p(t−n); Δu(t−1) … Δu(t−n)]; inputs
  // y*(t … t+d+1), ŷ(t … t+d|t), y; p(t) = ŷ(t+d|t).
  Linearity do_linearity() const override {
    if (law_.limited())
      return Linearity::none(
          "the output is limited to [u_min, u_max], the integrator keeping the applied u (anti-windup)");
    const std::vector<double>& a = law_.a;
    const std::vector<double>& b = law_.b;
    const int n = static_cast<int>(a.size()), nb = static_cast<int>(b.size()), d = law_.d;
    const int S = 1 + n + nb, m = 2 * d + 4, p_now = d + 2 + d, ip = 1, idu = 1 + n;
    // b1 Δu = y*(…) − p(t) + Σ a_i [p(t+1−i) − p(t−i)] − Σ_{j≥2} b_j Δu(t+1−j)
    Eigen::RowVectorXd cx = Eigen::RowVectorXd::Zero(S), cs = Eigen::RowVectorXd::Zero(m);
    cs(law_.lookahead ? d + 1 : 0) = 1.0;
    cs(p_now) -= 1.0;
    for (int i = 1; i <= n; ++i) {
      const double ai = a[static_cast<std::size_t>(i - 1)];
      if (i == 1)
        cs(p_now) += ai;  // p(t)
      else
        cx(ip + i - 2) += ai;  // p(t+1−i)
      cx(ip + i - 1) -= ai;    // p(t−i)
    }
    for (int j = 1; j < nb; ++j) cx(idu + j - 1) -= b[static_cast<std::size_t>(j)];
    cx /= b[0];
    cs /= b[0];
    LinearRealization r;
    r.A = Eigen::MatrixXd::Zero(S, S);
    r.B = Eigen::MatrixXd::Zero(S, m);
    r.C = cx;  // u = u(t−1) + Δu
    r.C(0) += 1.0;
    r.D = cs;
    r.A.row(0) = r.C;  // u(t−1)⁺ = u(t)
    r.B.row(0) = cs;
    r.B(ip, p_now) = 1.0;  // p(t−1)⁺ = p(t)
    for (int k = 1; k < n; ++k) r.A(ip + k, ip + k - 1) = 1.0;
    r.A.row(idu) = cx;  // Δu(t−1)⁺ = Δu(t)
    r.B.row(idu) = cs;
    for (int k = 1; k < nb; ++k) r.A(idu + k, idu + k - 1) = 1.0;
    return Linearity::of(std::move(r));
  }

 private:
  // do_compute on every lane at once (<delaylab/lanes.hpp>)
  class Lanes final : public ControllerLanes {
   public:
    explicit Lanes(const plugins::PredictiveLaw& law) : law_(law), du_past_(law.b.size()), p_past_(law.a.size() + 1) {}
    void restart(std::span<const RandomStream, lane_width>) override {
      std::fill(du_past_.begin(), du_past_.end(), LaneDouble(0.0));
      std::fill(p_past_.begin(), p_past_.end(), LaneDouble(0.0));
      u_ = LaneDouble(0.0);
    }
    void compute(long, const double*, std::span<const double> setpoint, const double* yhat, const double*,
                 double* out) override {
      std::rotate(p_past_.rbegin(), p_past_.rbegin() + 1, p_past_.rend());
      p_past_[0] = LaneDouble::load(yhat + static_cast<std::size_t>(law_.d) * lane_width);
      const std::vector<double>& a = law_.a;
      const std::vector<double>& b = law_.b;
      LaneDouble acc = law_.target(setpoint) - p_past_[0];
      for (std::size_t i = 1; i <= a.size(); ++i) acc += a[i - 1] * (p_past_[i - 1] - p_past_[i]);
      for (std::size_t j = 1; j < b.size(); ++j) acc -= b[j] * du_past_[j - 1];
      const LaneDouble u = law_.limit(u_ + acc / b[0]);
      std::rotate(du_past_.rbegin(), du_past_.rbegin() + 1, du_past_.rend());
      du_past_[0] = u - u_;
      u_ = u;
      u.store(out);
    }

   private:
    plugins::PredictiveLaw law_;
    std::vector<LaneDouble> du_past_, p_past_;
    LaneDouble u_;
  };

  plugins::PredictiveLaw law_;
  std::vector<double> du_past_, p_past_;
  double u_ = 0.0;
};
}  // namespace

DELAYLAB_PLUGIN(IncrementalPredictive)
