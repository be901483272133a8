// lqg — steady-state LQ state feedback on the states a Kalman filter
// predictor estimates (kfp, Eqs. 6-12; Bialkowski's KFP extended to LQG, as
// the paper suggests; Åström & Wittenmark, "Computer-Controlled Systems",
// ch. 11). With a kfp tuned to the plant's true Rw/Rv this is the LQG
// controller: by the separation principle no causal controller of y has a
// lower J = var(y) + ρ var(u) (+ ρ_Δu var(Δu)).
//
// The cost. Minimise the stationary mean of
//   y_true(t)² + ρ u(t)² + ρ_Δu Δu(t)²
// (measured about the set-point target below). The delay states carry no
// weight in the gain: y(t … t+d) are fixed before u(t) acts, and the delay
// chain feeds nothing back into the process states. So the Riccati equation
// is solved on the n process states of Eq. 6 alone, x = [x1 … xn] with
// x_n(t) = y_true(t+d): Φ1, Λ1 (augmented_state_space with d = 0) and the
// weight on x_n (our choice; the (n+d)-state problem has the same gain, to
// rounding, and a test checks it).
// With ρ_Δu > 0 and ρ > 0 the state gets u(t−1), z = [x; u(t−1)], input
// u(t), and the stage cost has a cross term −2ρ_Δu u u(t−1). Over an infinite
// horizon a weight can be moved between u(t−1)² and u(t)² at no cost (the
// sums differ by the initial term only), so we write the stage cost as
//   y² + α u(t−1)² + β u² − 2ρ_Δu u u(t−1),  α + β = ρ + 2ρ_Δu,  α = ρ_Δu²/β,
//   β = [ρ + 2ρ_Δu + √(ρ² + 4ρρ_Δu)]/2,
// which with v = u − κ u(t−1), κ = ρ_Δu/β, is y² + β v² with no cross term,
// for z⁺ = (A + κ B e_uᵀ) z + B v: a rank-one state weight again.
// With ρ = 0 and ρ_Δu > 0 (J = var(y) + ρ_Δu var(Δu)) the law is written in
// the incremental (velocity) form instead, state [Δx(t); x_n(t) − w], input
// Δu(t): u(t) = u(t−1) − K [Δx̂(t); x̂_n(t) − w]. At rest Δx̂ = 0, so
// x̂_n = ŷ(t+d|t) = w: offset-free for loads with the mkfp, whose prediction
// settles on y (Eq. 30), as Eq. 32 is.
// Every form is a rank-one state weight, which the solver of
// <delaylab/kalman.hpp> takes by duality (Φ = Aᵀ, Θ = Bᵀ, Γ = the weight,
// Rw = 1, Rv = the input weight: its M is the control Riccati solution, its
// L gives K = Lᵀ A).
//
// The set point: the steady state (x_ss, u_ss) with Φ1 x_ss + Λ1 u_ss = x_ss,
// x_n = w solves a linear system (also for an integrating plant, u_ss = 0),
// and u = u_ss w − K (z − z_ss w) [+ κ (u(t−1) − u_ss w)], with
// w = y*(t) (look-ahead: y*(t+d+1)): a perfect model reaches w without
// offset. In these positional forms a load leaves an offset (as with Eq. 31);
// the incremental form removes it with the mkfp.
//
// The states, from what a controller sees (our reconstruction): the
// predictions are the delay-line states, ŷ(t+i|t) = x̂_{n+d−i}(t)
// (convention 4), and x̂_n(t) = ŷ(t+d|t). The other process states follow
// from the observer-form recursion of Eq. 6 unrolled,
//   x_k(t) = Σ_{j=1..k} [−a_{n−k+j} x_n(t−j) + b_{n−k+j} u(t−j)] + Σ Γ1 w(t−j) terms,
// with x̂_n(t−j|t) = ŷ(t+d−j|t). The noise w(t−j), j ≤ d, first reaches y at
// t−j+1+d > t, so its estimate is 0: for n ≤ d+1 this is exactly the KFP's
// x̂_k(t|t). For n > d+1 the older x_n(t−j) are read as the past filtered
// ŷ(t+d−j | t+d−j), an approximation. With the mkfp the disturbance state
// x̂_p is left out of the recursion (exact for n = 1, where x̂_1 = ŷ(t+d|t)).
#include "../linear_law.hpp"

#include <delaylab/kalman.hpp>
#include <delaylab/model.hpp>

#include <Eigen/LU>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

namespace {
using namespace delaylab;

class Lqg final : public plugins::LinearLawController {
 public:
  static constexpr PluginInfo info{"lqg", "1.0.0", "steady-state LQ state feedback on the Kalman filter's estimated states (LQG)"};
  static std::vector<ParamDecl> parameters() {
    std::vector<ParamDecl> p{
        ParamDecl::number("rho", 0.01).at_least(0.0).written("ρ").describe(
            "weight ρ on u² in J = var(y) + ρ var(u) + ρ_Δu var(Δu); 0 with rho_du > 0: the incremental, offset-free form"),
        ParamDecl::number("rho_du", 0.0).at_least(0.0).written("ρ_Δu").describe("weight ρ_Δu on Δu²"),
        ParamDecl::boolean("lookahead", false).written("look-ahead").describe("aim at y*(t+d+1) (known ahead) instead of y*(t)")};
    for (auto& decl : plugins::output_limit_parameters()) p.push_back(std::move(decl));
    return p;
  }
  explicit Lqg(const BuildContext& ctx) : Lqg(ctx, form_of(ctx.params)) {}

  int needs_horizon_from(int delay) const override { return std::max(0, delay - (n_ - 1)); }

 protected:
  double law(const Eigen::VectorXd& x, const Eigen::VectorXd& s) const override {
    const double w = s(setpoint_index(lookahead_ ? delay() + 1 : 0));
    const Eigen::VectorXd xhat = process_states(x, s);
    const int n = n_;
    switch (form_) {
      case Form::positional:
        return u_ss_ * w - gain_.dot(xhat - x_ss_ * w);
      case Form::weighted: {  // u = v + κ u(t−1), v about its target (1 − κ) u_ss w
        const double du = x(0) - u_ss_ * w;
        return u_ss_ * w - gain_.head(n).dot(xhat - x_ss_ * w) - gain_(n) * du + kappa_ * du;
      }
      case Form::incremental:
        return x(0) - gain_.head(n).dot(xhat - x.segment(previous_at_, n)) - gain_(n) * (xhat(n - 1) - w);
    }
    return 0.0;
  }
  Eigen::VectorXd next(const Eigen::VectorXd& x, const Eigen::VectorXd& s, double u) const override {
    Eigen::VectorXd out = x;
    for (int i = u_memory_ - 1; i > 0; --i) out(i) = x(i - 1);
    if (u_memory_ > 0) out(0) = u;
    for (int i = y_memory_ - 1; i > 0; --i) out(u_memory_ + i) = x(u_memory_ + i - 1);
    if (y_memory_ > 0) out(u_memory_) = s(prediction_index(0));  // ŷ(t|t)
    if (form_ == Form::incremental) out.segment(previous_at_, n_) = process_states(x, s);
    return out;
  }

 private:
  enum class Form { positional, weighted, incremental };
  static Form form_of(const Params& p) {
    if (p.number("rho_du") == 0.0) return Form::positional;
    return p.number("rho") == 0.0 ? Form::incremental : Form::weighted;
  }
  Lqg(const BuildContext& ctx, Form form)
      : LinearLawController(ctx, memory(*ctx.model, form)),
        n_(ctx.model->order()),
        form_(form),
        lookahead_(ctx.params.boolean("lookahead")),
        u_memory_(std::max(n_ - 1, form == Form::positional ? 0 : 1)),
        y_memory_(std::max(0, n_ - 1 - ctx.model->delay)),
        previous_at_(u_memory_ + y_memory_),
        a_(ctx.model->a),
        b_(ctx.model->b_padded()) {
    design(*ctx.model, ctx.params.number("rho"), ctx.params.number("rho_du"));
  }
  // u(t−1 …), ŷ(t−1|t−1 …), and for the incremental form x̂(t−1)
  static int memory(const ArxModel& m, Form form) {
    const int n = m.order();
    return std::max(n - 1, form == Form::positional ? 0 : 1) + std::max(0, n - 1 - m.delay) +
           (form == Form::incremental ? n : 0);
  }

  void design(const ArxModel& model, double rho, double rho_du) {
    if (!std::isfinite(rho)) throw ParamError("rho", "rho must be finite");
    if (!std::isfinite(rho_du)) throw ParamError("rho_du", "rho_du must be finite");
    if (rho + rho_du <= 0.0) throw ParamError("rho", "rho = 0 needs rho_du > 0 (the cost must weigh u or Δu)");
    ArxModel process = model;
    process.delay = 0;
    const StateSpace p = augmented_state_space(process);  // Φ1, Λ1: x_n(t) = y_true(t+d)
    const int n = n_, S = n + (form_ == Form::positional ? 0 : 1);
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(S, S);
    Eigen::VectorXd B = Eigen::VectorXd::Zero(S), weight = Eigen::VectorXd::Zero(S);
    A.topLeftCorner(n, n) = p.phi;
    B.head(n) = p.lambda;
    double input_weight = rho;
    switch (form_) {
      case Form::positional:
        weight(n - 1) = 1.0;
        break;
      case Form::weighted:
        weight(n - 1) = 1.0;
        B(n) = 1.0;  // u(t−1)⁺ = u(t)
        input_weight = 0.5 * (rho + 2.0 * rho_du + std::sqrt(rho * rho + 4.0 * rho * rho_du));
        kappa_ = rho_du / input_weight;
        A.col(n) += kappa_ * B;  // u = v + κ u(t−1)
        break;
      case Form::incremental:  // [Δx; x_n − w]⁺: Δx⁺ = Φ1 Δx + Λ1 Δu, x_n⁺ = x_n + (Φ1 Δx + Λ1 Δu)_n
        A(n, n) = 1.0;
        A.row(n).head(n) = p.phi.row(n - 1);
        B(n) = p.lambda(n - 1);
        weight(n) = 1.0;
        input_weight = rho_du;
        break;
    }
    StateSpace dual;  // the control Riccati equation as the filter one
    dual.phi = A.transpose();
    dual.theta = B.transpose();
    dual.gamma = weight;
    dual.lambda = Eigen::VectorXd::Zero(S);
    dual.n = S;
    SteadyStateSolution sol;
    try {
      sol = solve_filter_riccati(dual, KalmanNoise{1.0, input_weight});
    } catch (const RiccatiError& e) {
      throw ParamError(form_ == Form::incremental ? "rho_du" : "rho",
                       "no stabilizing LQ state feedback for this design model and weights" +
                           beyond_double_precision(model) + " (the control Riccati equation, solved as its dual: " +
                           e.what() + ")");
    }
    gain_ = (sol.L.transpose() * A).transpose();  // K = (R + BᵀPB)⁻¹ BᵀPA = Lᵀ A
    if (form_ == Form::incremental) return;       // its target is x_n = w, Δx = 0
    // the set-point target: (Φ1 − I) x + Λ1 u = 0, x_n = 1
    Eigen::MatrixXd target = Eigen::MatrixXd::Zero(n + 1, n + 1);
    target.topLeftCorner(n, n) = p.phi - Eigen::MatrixXd::Identity(n, n);
    target.topRightCorner(n, 1) = p.lambda;
    target(n, n - 1) = 1.0;
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(target);
    if (!lu.isInvertible())
      throw ParamError("b", "the design model's gain B'(1) is 0: no steady input holds the set point");
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n + 1);
    rhs(n) = 1.0;
    const Eigen::VectorXd ss = lu.solve(rhs);
    x_ss_ = ss.head(n);
    u_ss_ = ss(n);
  }

  // Why the Riccati solution may be out of reach although LQ is defined (a
  // stable model, which K = 0 already stabilizes): in the design model's
  // observer-form states, the cost of a state is the energy of 1/A(q⁻¹)'s
  // impulse response, and where A's roots cluster (a high-order lag sampled
  // fast: (s + 1)⁸ at Ts = 0.1 s, eight roots at 0.905) that response peaks
  // in the millions, so the solution spans more orders of magnitude than
  // double precision resolves and every Riccati iteration (doubling or not)
  // loses it. Empty when that is not the reason.
  static std::string beyond_double_precision(const ArxModel& model) {
    const std::vector<double>& a = model.a;
    std::vector<double> h{1.0};
    double peak = 1.0, energy = 1.0;
    long at = 0;
    for (long k = 1; k < 1'000'000; ++k) {  // h_k = −Σ a_i h_{k−i}
      double v = 0.0;
      for (std::size_t i = 1; i <= a.size() && i <= static_cast<std::size_t>(k); ++i) v -= a[i - 1] * h[static_cast<std::size_t>(k) - i];
      h.push_back(v);
      energy += v * v;
      if (std::fabs(v) > peak) peak = std::fabs(v), at = k;
      if (!std::isfinite(energy)) return "";                         // unstable: not this reason
      if (k > at + 64 && std::fabs(v) < 1e-17 * peak) break;          // decayed
    }
    if (!(energy > 1e12)) return "";
    std::ostringstream o;
    o.precision(3);
    o << ": LQ is defined for it (the model is stable), but not computable in double precision, since the roots of "
         "A(q⁻¹) cluster (a multiple pole, as a high-order lag sampled fast has): the impulse response of 1/A peaks at "
      << peak << " (sample " << at << ") and its squares sum to " << energy
      << ", so the Riccati solution spans more orders of magnitude than double precision resolves; design on a "
         "lower-order model ([model] from = \"fopdt\" or \"sopdt\") or sample more slowly";
    return o.str();
  }

  // x̂1 … x̂n (t|t) from the memory and the predictions (the header's recursion).
  Eigen::VectorXd process_states(const Eigen::VectorXd& x, const Eigen::VectorXd& s) const {
    const int n = n_, d = delay();
    Eigen::VectorXd z(n);
    auto xn_past = [&](int j) {  // x̂_n(t−j|t)
      return j <= d ? s(prediction_index(d - j)) : x(u_memory_ + (j - d - 1));
    };
    for (int k = 1; k < n; ++k) {
      double v = 0.0;
      for (int j = 1; j <= k; ++j) {
        const auto c = static_cast<std::size_t>(n - k + j - 1);  // a_{n−k+j}, b_{n−k+j}
        v += -a_[c] * xn_past(j) + b_[c] * x(j - 1);
      }
      z(k - 1) = v;
    }
    z(n - 1) = s(prediction_index(d));
    return z;
  }

  int n_;
  Form form_;
  bool lookahead_;
  int u_memory_, y_memory_, previous_at_;
  std::vector<double> a_, b_;
  double kappa_ = 0.0, u_ss_ = 0.0;
  Eigen::VectorXd gain_, x_ss_;
};
}  // namespace

DELAYLAB_PLUGIN(Lqg)
