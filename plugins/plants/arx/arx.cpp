// arx — the ARX/ARMAX process with delay of Eqs. 1-7 (DESIGN.md conventions 2, 3, 5, 6).
//
//   x(t+1) = Φ x(t) + Λ u(t) + Γ w(t)          w white, variance process_noise_variance,
//                                               added to each of the n process states via Γ1
//   A(q⁻¹) D(t) = c ξ(t)                        the disturbance, at the output, no delay
//   y_true(t) = Θ x(t) + D(t),   y(t) = y_true(t) + v(t)   v white, measurement_noise_variance
//
// Equivalently A y_true(t) = q⁻⁽¹⁺ᵈ⁾ B' u(t) + c ξ(t) + (noise): the paper's
// difference equations, e.g. y(t) − 0.9321 y(t−1) = −0.1717 u(t−4) + 0.9329 ξ(t).
// All states start at rest (convention 1).
#include <delaylab/limits.hpp>
#include <delaylab/plugin.hpp>

#include <algorithm>
#include <cmath>

namespace {

using namespace delaylab;

class ArxPlant final : public Plant {
 public:
  static constexpr PluginInfo info{"arx", "1.0.0", "ARX process with delay and process/measurement noise (Eqs. 1-7)"};

  static std::vector<ParamDecl> parameters() {
    return {
        ParamDecl::number_list("a", std::nullopt, 1).describe(
            "A(q⁻¹) = 1 + a1 q⁻¹ + … + an q⁻ⁿ: [a1, …, an] (Eq. 2), n ≤ " + std::to_string(max_order)),
        ParamDecl::number_list("b", std::nullopt, 1).describe("B'(q⁻¹) = b1 + b2 q⁻¹ + …: [b1, …, bn] (Eq. 5)"),
        ParamDecl::integer("delay").range(0, max_delay).in_unit("samples").describe(
            "d, the delay excluding the hold's one sample (Eq. 3)"),
        ParamDecl::number("disturbance_gain", 1.0).describe("c: ξ enters the output as c/A(q⁻¹) ξ(t)"),
        ParamDecl::number("process_noise_variance", 0.0).at_least(0.0).describe(
            "variance of the white noise w added to each process state through Γ1"),
        ParamDecl::number("measurement_noise_variance", 0.0).at_least(0.0).describe(
            "variance of the white noise v at the output"),
        ParamDecl::number_list("gamma1", std::vector<double>{}).describe("Γ1 (length n); empty: ones"),
    };
  }

  explicit ArxPlant(const BuildContext& ctx)
      : rng_(ctx.rng),
        model_(model_of(ctx.params)),
        gamma1_(ctx.params.numbers("gamma1")),
        sim_(augmented_state_space(model_, gamma1_)),
        dist_(model_.a.size(), 0.0),
        sw_(std::sqrt(ctx.params.number("process_noise_variance"))),
        sv_(std::sqrt(ctx.params.number("measurement_noise_variance"))) {}

  std::optional<ArxModel> model() const override { return model_; }

 protected:
  // State [x (Eqs. 6-7, n + d); D(t−1) … D(t−n)]; inputs u, ξ, then the
  // unit-variance noises w (scaled by the process noise's deviation, through
  // Γ) and v (scaled by the measurement noise's).
  Linearity do_linearity() const override {
    const StateSpace ss = augmented_state_space(model_, gamma1_);
    const int N = ss.size(), n = model_.order(), S = N + n;
    LinearRealization r;
    r.noises = {"w", "v"};
    r.A = Eigen::MatrixXd::Zero(S, S);
    r.B = Eigen::MatrixXd::Zero(S, 4);
    r.C = Eigen::MatrixXd::Zero(2, S);
    r.D = Eigen::MatrixXd::Zero(2, 4);
    r.A.topLeftCorner(N, N) = ss.phi;
    // D(t) = c ξ(t) − a1 D(t−1) − … − an D(t−n), the new first entry of the history
    for (int k = 0; k < n; ++k) r.A(N, N + k) = -model_.a[static_cast<std::size_t>(k)];
    for (int k = 1; k < n; ++k) r.A(N + k, N + k - 1) = 1.0;
    r.B.block(0, 0, N, 1) = ss.lambda;   // u
    r.B(N, 1) = model_.disturbance_gain;  // ξ
    r.B.block(0, 2, N, 1) = sw_ * ss.gamma;  // w
    // y_true = Θx + D(t), y = y_true + σ_v v
    for (int row = 0; row < 2; ++row) {
      r.C.block(row, 0, 1, N) = ss.theta;
      r.C.block(row, N, 1, n) = r.A.block(N, N, 1, n);
      r.D(row, 1) = model_.disturbance_gain;
    }
    r.D(0, 3) = sv_;
    return Linearity::of(std::move(r));
  }


  Measurement do_measure(double xi) override {
    // D(t) = c ξ(t) − a1 D(t−1) − … − an D(t−n); dist_[k] holds D(t−1−k).
    // One backward pass does the products and the shift.
    const double* a = model_.a.data();
    const std::size_t n = dist_.size();
    double dt = model_.disturbance_gain * xi;
    for (std::size_t k = n - 1; k > 0; --k) {
      dt -= a[k] * dist_[k];
      dist_[k] = dist_[k - 1];
    }
    dt -= a[0] * dist_[0];
    dist_[0] = dt;
    const double y_true = sim_.outputs()[0] + dt;  // Θx(t) + D(t)
    return {sv_ > 0.0 ? y_true + sv_ * rng_.normal() : y_true, y_true};
  }
  void do_advance(double u) override { sim_.step(u, sw_ > 0.0 ? sw_ * rng_.normal() : 0.0); }
  bool do_restart(const RandomStream& rng) override {  // at rest (convention 1)
    rng_ = rng;
    sim_.reset();
    std::fill(dist_.begin(), dist_.end(), 0.0);
    return true;
  }

 private:
  RandomStream rng_;
  ArxModel model_;
  std::vector<double> gamma1_;
  StateSimulation sim_;
  std::vector<double> dist_;  // D(t−1) … D(t−n)
  double sw_, sv_;

  static ArxModel model_of(const Params& p) {
    ArxModel m;
    m.a = p.numbers("a");
    m.b = p.numbers("b");
    if (m.a.size() > static_cast<std::size_t>(max_order))  // before the (n + d)² state space is built
      throw ParamError("a", "A(q⁻¹) has " + std::to_string(m.a.size()) + " coefficients; delaylab simulates orders n ≤ " +
                                std::to_string(max_order));
    m.delay = static_cast<int>(p.integer("delay"));  // declared in [0, max_delay]: an int holds it
    m.disturbance_gain = p.number("disturbance_gain");
    return m;
  }
};

}  // namespace

DELAYLAB_PLUGIN(ArxPlant)
