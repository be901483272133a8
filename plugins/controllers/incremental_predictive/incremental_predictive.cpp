// incremental_predictive — the incremental (ARIMA) predictive law of Eq. 32,
// aligned like Eq. 31 (DESIGN.md convention 11). With p(t) = ŷ(t+d|t):
//
//   b1 Δu(t) = y*(t+d+1) − p(t) + Σ_{i=1..n} a_i [p(t+1−i) − p(t−i)] − Σ_{j=2..n} b_j Δu(t+1−j)
//   u(t) = u(t−1) + Δu(t)
//
// It follows from A Δy(t+d+1) = B' Δu(t) with y(t+d+1) = y*(t+d+1) and
// y(t+d−k) read as p(t−k). The integration in u makes it offset-free with the
// MKFP for steps; with a noise-free perfect model y(t+d+1) = y*(t+d+1).
// Without look-ahead, y*(t+d+1) is read as y*(t).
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
    const double du = acc / b[0];
    std::rotate(du_past_.rbegin(), du_past_.rbegin() + 1, du_past_.rend());
    du_past_[0] = du;
    u_ += du;
    return u_;
  }
  bool do_restart(const RandomStream&) override {
    std::fill(du_past_.begin(), du_past_.end(), 0.0);
    std::fill(p_past_.begin(), p_past_.end(), 0.0);
    u_ = 0.0;
    return true;
  }

 private:
  plugins::PredictiveLaw law_;
  std::vector<double> du_past_, p_past_;
  double u_ = 0.0;
};
}  // namespace

DELAYLAB_PLUGIN(IncrementalPredictive)
