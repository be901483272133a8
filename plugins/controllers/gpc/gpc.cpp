// gpc — generalized predictive control (Clarke, Mohtadi & Tuffs, "Generalized
// predictive control", Automatica 23, 1987, Parts I and II; the T filter as in
// Clarke & Mohtadi, "Properties of generalized predictive control",
// Automatica 25, 1989) on the CARIMA form of the design model
//
//   A(q⁻¹) Δy(t) = q⁻⁽¹⁺ᵈ⁾ B'(q⁻¹) Δu(t) + T(q⁻¹) ε(t),   Δ = 1 − q⁻¹.
//
// At each sample it minimises
//   J = Σ_{j=n1..n2} [ŷ(t+j) − w(t+j)]² + λ Σ_{j=1..nu} Δu(t+j−1)²,   Δu(t+j) = 0 for j ≥ nu,
// and applies the first move: Δu(t) = k·(w − f), k the first row of
// (GᵀG + λI)⁻¹Gᵀ, G the step-response matrix of B'/A and f the free response
// (the future outputs if Δu stayed 0 from t on).
//
// Predictions (our reading of "the predictor's ŷ(t+i|t), then the design
// model"): the outputs y(t+1 … t+d) cannot be changed by Δu(t…), so their
// terms drop out of the minimisation whatever the predictor says of them;
// the horizon that matters starts at y(t+d+1). From there the design model
// carries on from the predictor's p(t) = ŷ(t+d|t), with the past increments
// of p standing for the past outputs, aligned as Eq. 32 is (convention 11):
// p is the output of the delay-free model, A Δp(t+1) = B' Δu(t) + T ε(t+1).
// With T: p_f = p/T and Δu_f = Δu/T (T p_f = p), the filtered free response
//   p_f(t+j) = p_f(t+j−1) − Σ a_i [p_f(t+j−i) − p_f(t+j−i−1)] + Σ b_l Δu_f(t+j−l),
// where the future Δu_f continue from their past (Δu = 0 from t on), and
// f(t+d+j) = T p_f(t+j): the optimal predictor when the noise is T ε/(AΔ).
// T shapes the disturbance rejection only; the set-point response and G do
// not depend on it. So n1 = n2 = d + 1, nu = 1, λ = 0, T = 1 is Eq. 32,
// sample for sample.
//
// The λ trade-off (a larger λ: smaller var(Δu), larger var(e)) is monotone
// from λ = 0 where p is itself an output of the CARIMA model above: then
// λ = 0 is the minimum-variance law of p, and e differs from p's error by a
// term no controller changes, independent of it. So with a CARIMA load (ξ a
// random walk through c/A: T = 1) and d = 0 with no predictor (p = y), or
// any d with the Smith predictor (α = 1: p = G_p u + the load itself). Not
// on the Kalman predictors' p: it moves by the filter gain times each
// innovation, a coloured term that is not T ε, which the deadbeat λ = 0
// passes into Δu and e, so var(e) first falls as λ grows (the MKFP at d = 3:
// 0.282 at λ = 0, 0.245 at λ = 0.01) and rises after. Nor with measurement
// noise in p. tests/unit/scheme_properties_test.cpp checks both.
//
// Targets: w(t+j) = y*(t) (look-ahead: y*(t+min(j, d+1)), the furthest the
// engine gives). The memory keeps u(t−1) and the applied Δu (anti-windup
// with limits: the next move starts from the limited u).
#include "../linear_law.hpp"

#include <Eigen/LU>

namespace {
using namespace delaylab;

constexpr std::int64_t max_horizon = 10'000;

class Gpc final : public plugins::LinearLawController {
 public:
  static constexpr PluginInfo info{"gpc", "1.0.0", "generalized predictive control on the CARIMA model (Clarke et al. 1987)"};
  static std::vector<ParamDecl> parameters() {
    std::vector<ParamDecl> p{
        ParamDecl::integer("n1", 1).range(1, max_horizon).in_unit("samples").written("N₁").describe(
            "first output of the horizon, y(t+n1); terms before y(t+d+1) drop out (Δu cannot change them)"),
        ParamDecl::integer("n2", 0).range(0, max_horizon).in_unit("samples").written("N₂").describe(
            "last output of the horizon, y(t+n2), at least d+1; 0: d+1"),
        ParamDecl::integer("nu", 1).range(1, max_horizon).in_unit("samples").written("N_u").describe(
            "control horizon: moves Δu(t … t+nu−1), at most the outputs in the horizon from y(t+d+1)"),
        ParamDecl::number("lambda", 0.0).at_least(0.0).written("λ").describe("weight λ on the moves Δu²"),
        ParamDecl::number_list("t", std::vector<double>{}).written("t₁ … t_m").describe(
            "T(q⁻¹) = 1 + t1 q⁻¹ + …: [t1, …] (roots inside the unit circle); empty: T = 1"),
        ParamDecl::boolean("lookahead", false).written("look-ahead").describe(
            "aim at y*(t+j) up to y*(t+d+1) (known ahead) instead of y*(t)")};
    for (auto& decl : plugins::output_limit_parameters()) p.push_back(std::move(decl));
    return p;
  }
  explicit Gpc(const BuildContext& ctx) : Gpc(ctx, ctx.params.numbers("t")) {}

 protected:
  double law(const Eigen::VectorXd& x, const Eigen::VectorXd& s) const override {
    const int d = delay();
    const int nt = static_cast<int>(t_.size()) - 1, n = static_cast<int>(a_.size()) - 1,
              nb = static_cast<int>(b_.size());
    // pf[Lp + τ] = p_f(t+τ), τ = −Lp … j2;  duf[Lu + τ] = Δu_f(t+τ), τ = −Lu … j2−1
    std::vector<double> pf(static_cast<std::size_t>(lp_ + j2_ + 1)), duf(static_cast<std::size_t>(lu_ + j2_));
    for (int k = 1; k <= lp_; ++k) pf[static_cast<std::size_t>(lp_ - k)] = x(pf_at_ + k - 1);
    for (int k = 1; k <= lu_; ++k) duf[static_cast<std::size_t>(lu_ - k)] = x(duf_at_ + k - 1);
    pf[static_cast<std::size_t>(lp_)] = filtered_prediction(x, s);
    auto P = [&](int tau) { return pf[static_cast<std::size_t>(lp_ + tau)]; };
    double acc = 0.0;
    for (int j = 1; j <= j2_; ++j) {
      double du_f = 0.0;  // Δu_f(t+j−1) with Δu(t+j−1) = 0
      for (int k = 1; k <= nt; ++k) du_f -= t_[static_cast<std::size_t>(k)] * duf[static_cast<std::size_t>(lu_ + j - 1 - k)];
      duf[static_cast<std::size_t>(lu_ + j - 1)] = du_f;
      double v = P(j - 1);
      for (int i = 1; i <= n; ++i) v -= a_[static_cast<std::size_t>(i)] * (P(j - i) - P(j - i - 1));
      for (int l = 1; l <= nb; ++l) v += b_[static_cast<std::size_t>(l - 1)] * duf[static_cast<std::size_t>(lu_ + j - l)];
      pf[static_cast<std::size_t>(lp_ + j)] = v;
      if (j < j1_) continue;
      double f = 0.0;  // f(t+d+j) = T p_f(t+j)
      for (int k = 0; k <= nt; ++k) f += t_[static_cast<std::size_t>(k)] * P(j - k);
      const int ahead = lookahead_ ? std::min(d + j, d + 1) : 0;
      acc += k_(j - j1_) * (s(setpoint_index(ahead)) - f);
    }
    return x(0) + acc;  // u(t−1) + Δu(t)
  }
  Eigen::VectorXd next(const Eigen::VectorXd& x, const Eigen::VectorXd& s, double u) const override {
    const int nt = static_cast<int>(t_.size()) - 1;
    Eigen::VectorXd out = x;
    double du_f = u - x(0);  // the applied Δu(t), filtered: T Δu_f = Δu
    for (int k = 1; k <= nt; ++k) du_f -= t_[static_cast<std::size_t>(k)] * x(duf_at_ + k - 1);
    const double pf = filtered_prediction(x, s);
    out(0) = u;
    for (int k = lp_ - 1; k > 0; --k) out(pf_at_ + k) = x(pf_at_ + k - 1);
    if (lp_ > 0) out(pf_at_) = pf;
    for (int k = lu_ - 1; k > 0; --k) out(duf_at_ + k) = x(duf_at_ + k - 1);
    if (lu_ > 0) out(duf_at_) = du_f;
    return out;
  }

 private:
  Gpc(const BuildContext& ctx, const std::vector<double>& t_tail)
      : LinearLawController(ctx, 1 + history(*ctx.model, t_tail).first + history(*ctx.model, t_tail).second),
        a_(plugins::monic(ctx.model->a)),
        b_(ctx.model->b_padded()),
        t_(plugins::monic(t_tail)),
        lookahead_(ctx.params.boolean("lookahead")),
        lp_(history(*ctx.model, t_tail).first),
        lu_(history(*ctx.model, t_tail).second),
        pf_at_(1),
        duf_at_(1 + lp_) {
    plugins::require_stable_monic(t_tail, "t", "the T filter T(q⁻¹)");
    const int d = ctx.model->delay;
    const auto n1 = ctx.params.integer("n1"), n2_given = ctx.params.integer("n2"), nu = ctx.params.integer("nu");
    const std::int64_t n2 = n2_given == 0 ? d + 1 : n2_given;
    if (n2 < d + 1)
      throw ParamError("n2", "the horizon must reach y(t+d+1) = y(t+" + std::to_string(d + 1) +
                                 "), the first output Δu(t) changes; n2 = " + std::to_string(n2));
    if (n1 > n2) throw ParamError("n1", "n1 = " + std::to_string(n1) + " must not exceed n2 = " + std::to_string(n2));
    j1_ = static_cast<int>(std::max<std::int64_t>(1, n1 - d));  // in samples after t+d
    j2_ = static_cast<int>(n2 - d);
    const int rows = j2_ - j1_ + 1;
    if (nu > rows)
      throw ParamError("nu", "nu = " + std::to_string(nu) + " moves but only " + std::to_string(rows) +
                                 " outputs of the horizon from y(t+d+1) on (n1 … n2 = " + std::to_string(n1) + " … " +
                                 std::to_string(n2) + "): give nu ≤ " + std::to_string(rows));
    // step response of B'/A: s_m = Σ_{l ≤ m} h_l, h the impulse response
    std::vector<double> step(static_cast<std::size_t>(j2_), 0.0);
    std::vector<double> h(static_cast<std::size_t>(j2_), 0.0);
    double sum = 0.0;
    for (int m = 0; m < j2_; ++m) {
      double hm = m < static_cast<int>(b_.size()) ? b_[static_cast<std::size_t>(m)] : 0.0;
      for (int i = 1; i < static_cast<int>(a_.size()) && i <= m; ++i)
        hm -= a_[static_cast<std::size_t>(i)] * h[static_cast<std::size_t>(m - i)];
      h[static_cast<std::size_t>(m)] = hm;
      step[static_cast<std::size_t>(m)] = sum += hm;
    }
    Eigen::MatrixXd G = Eigen::MatrixXd::Zero(rows, nu);  // p(t+j) from Δu(t+i): s_{j−1−i}
    for (int r = 0; r < rows; ++r)
      for (int i = 0; i < nu; ++i)
        if (j1_ + r - 1 - i >= 0) G(r, i) = step[static_cast<std::size_t>(j1_ + r - 1 - i)];
    const double lambda = ctx.params.number("lambda");
    const Eigen::MatrixXd H = G.transpose() * G + lambda * Eigen::MatrixXd::Identity(nu, nu);
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(H);
    if (lu.rank() < nu || !H.allFinite())
      throw ParamError(lambda == 0.0 ? "lambda" : "nu",
                       "GᵀG + λI is singular: the moves Δu(t … t+nu−1) cannot be told apart by the horizon's outputs "
                       "(b1 = 0, or nu too large for the horizon); give lambda > 0 or a smaller nu");
    k_ = lu.solve(G.transpose()).row(0).transpose();
  }
  // Past p_f values and past Δu_f values the recursions read.
  static std::pair<int, int> history(const ArxModel& m, const std::vector<double>& t_tail) {
    const int n = m.order(), nb = static_cast<int>(m.b_padded().size()), nt = static_cast<int>(t_tail.size());
    return {std::max(n, nt), std::max(nb - 1, nt)};
  }
  // p_f(t) = p(t) − Σ t_k p_f(t−k), p(t) = ŷ(t+d|t)
  double filtered_prediction(const Eigen::VectorXd& x, const Eigen::VectorXd& s) const {
    double v = s(prediction_index(delay()));
    for (int k = 1; k < static_cast<int>(t_.size()); ++k) v -= t_[static_cast<std::size_t>(k)] * x(pf_at_ + k - 1);
    return v;
  }

  std::vector<double> a_, b_, t_;  // A, T from q⁰; B' = b1 …
  bool lookahead_;
  int lp_, lu_, pf_at_, duf_at_;
  int j1_ = 1, j2_ = 1;
  Eigen::VectorXd k_;
};
}  // namespace

DELAYLAB_PLUGIN(Gpc)
