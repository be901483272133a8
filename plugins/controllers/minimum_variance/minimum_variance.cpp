// minimum_variance — Åström's minimum-variance controller (Åström 1970,
// "Introduction to Stochastic Control Theory", ch. 6; Åström & Wittenmark,
// "Computer-Controlled Systems", ch. 12) for the design model in ARMAX form
//
//   A(q⁻¹) y(t) = q⁻ᵏ B'(q⁻¹) u(t) + C(q⁻¹) ε(t),   k = d + 1   (Eqs. 1-5; ε white)
//
// The paper's output disturbance c/A(q⁻¹) ξ(t) is C = 1 with ε = c ξ: the
// gain c scales the noise, not the law. The Diophantine identity
//
//   C = A F + q⁻ᵏ G,   F = 1 + f1 q⁻¹ + … + f_{k−1} q⁻⁽ᵏ⁻¹⁾
//
// (F: the first k terms of the series C/A) splits y(t+k) into the part known
// at t, [G y(t) + B'F u(t)]/C, and F ε(t+k), which no input can change. The
// law sets the known part to the target w(t) = y*(t+k) (look-ahead) or y*(t):
//
//   B'(q⁻¹) F(q⁻¹) u(t) = C(q⁻¹) w(t) − G(q⁻¹) y(t)
//
// so that y(t+k) − w(t) = F ε(t+k) and var(y) = σ_ε² Σ f_i², the k-step
// prediction-error variance, the least any controller reaches (for the
// first-order plant, f_i = (−a1)^i: c²σ² Σ_{i=0}^{d} a1^{2i}). Noise-free, y
// follows w k samples late, as Eq. 31 does. The law reads y(t) itself, not the
// predictor's output: it is its own predictor (the predictor plugin is unused).
//
// Our choices: C is the parameter `c` (default 1), not fitted; the law cancels
// B', so a B' with a zero on or outside the unit circle makes u unbounded
// (the exact analysis shows it; use lqg or gpc there); b1 ≠ 0 is required.
// Memory: u(t−1 …), y(t−1 …), w(t−1 …) as the law needs them; with limits the
// memory keeps the applied u (linear_law.hpp).
#include "../linear_law.hpp"

namespace {
using namespace delaylab;

class MinimumVariance final : public plugins::LinearLawController {
 public:
  static constexpr PluginInfo info{"minimum_variance", "1.0.0",
                                   "Åström's minimum-variance controller (Diophantine identity, ARMAX model)"};
  static std::vector<ParamDecl> parameters() {
    std::vector<ParamDecl> p{
        ParamDecl::number_list("c", std::vector<double>{}).written("c₁ … c_m").describe(
            "noise polynomial C(q⁻¹) = 1 + c1 q⁻¹ + …: [c1, …] (roots inside the unit circle); empty: C = 1, the "
            "paper's c/A(q⁻¹) ξ"),
        ParamDecl::boolean("lookahead", false).written("look-ahead").describe("aim at y*(t+d+1) (known ahead) instead of y*(t)")};
    for (auto& decl : plugins::output_limit_parameters()) p.push_back(std::move(decl));
    return p;
  }
  explicit MinimumVariance(const BuildContext& ctx) : MinimumVariance(ctx, design(ctx)) {}

 protected:
  double law(const Eigen::VectorXd& x, const Eigen::VectorXd& s) const override {
    const double w = s(setpoint_index(lookahead_ ? delay() + 1 : 0));
    double acc = c_[0] * w - g_[0] * s(output_index());
    for (std::size_t j = 1; j < c_.size(); ++j) acc += c_[j] * x(w_at_ + Eigen::Index(j - 1));   // c_j w(t−j)
    for (std::size_t i = 1; i < g_.size(); ++i) acc -= g_[i] * x(y_at_ + Eigen::Index(i - 1));   // g_i y(t−i)
    for (std::size_t i = 1; i < bf_.size(); ++i) acc -= bf_[i] * x(u_at_ + Eigen::Index(i - 1));  // (B'F)_i u(t−i)
    return acc / bf_[0];
  }
  Eigen::VectorXd next(const Eigen::VectorXd& x, const Eigen::VectorXd& s, double u) const override {
    Eigen::VectorXd n = x;
    shift_in(n, u_at_, bf_.size() - 1, u);
    shift_in(n, y_at_, g_.size() - 1, s(output_index()));
    shift_in(n, w_at_, c_.size() - 1, s(setpoint_index(lookahead_ ? delay() + 1 : 0)));
    return n;
  }

 private:
  struct Design {
    std::vector<double> c, g, bf;  // C, G, B'F, from q⁰
  };
  static Design design(const BuildContext& ctx) {
    const ArxModel& m = *ctx.model;
    const std::vector<double>& c_tail = ctx.params.numbers("c");
    plugins::require_stable_monic(c_tail, "c", "the noise polynomial C(q⁻¹)");
    const std::vector<double> b = m.b_padded();
    if (b[0] == 0.0) throw ParamError("b", "the minimum-variance law divides by b1; the design model has b1 = 0");
    const int k = m.delay + 1, n = m.order();
    Design out;
    out.c = plugins::monic(c_tail);
    const std::vector<double> a = plugins::monic(m.a);
    // F: the first k terms of C/A (a0 = 1)
    std::vector<double> f(static_cast<std::size_t>(k), 0.0);
    for (int i = 0; i < k; ++i) {
      double fi = i < static_cast<int>(out.c.size()) ? out.c[static_cast<std::size_t>(i)] : 0.0;
      for (int j = 1; j <= std::min(i, n); ++j) fi -= a[static_cast<std::size_t>(j)] * f[static_cast<std::size_t>(i - j)];
      f[static_cast<std::size_t>(i)] = fi;
    }
    // G = qᵏ (C − A F): what is left from the power k on
    std::vector<double> rest = plugins::multiply(a, f);
    rest.resize(std::max(rest.size(), out.c.size()), 0.0);
    for (std::size_t i = 0; i < rest.size(); ++i) rest[i] = (i < out.c.size() ? out.c[i] : 0.0) - rest[i];
    out.g.assign(rest.begin() + k, rest.end());
    if (out.g.empty()) out.g.push_back(0.0);
    out.bf = plugins::multiply(b, f);
    return out;
  }
  MinimumVariance(const BuildContext& ctx, Design d)
      : LinearLawController(ctx, static_cast<int>(d.bf.size() + d.g.size() + d.c.size()) - 3),
        c_(std::move(d.c)),
        g_(std::move(d.g)),
        bf_(std::move(d.bf)),
        lookahead_(ctx.params.boolean("lookahead")),
        u_at_(0),
        y_at_(static_cast<Eigen::Index>(bf_.size()) - 1),
        w_at_(y_at_ + static_cast<Eigen::Index>(g_.size()) - 1) {}

  // x[at … at+len−1] = v(t−1), v(t−2), … ← the newest value v(t) in front
  static void shift_in(Eigen::VectorXd& x, Eigen::Index at, std::size_t len, double value) {
    if (len == 0) return;
    for (Eigen::Index i = at + Eigen::Index(len) - 1; i > at; --i) x(i) = x(i - 1);
    x(at) = value;
  }

  std::vector<double> c_, g_, bf_;
  bool lookahead_;
  Eigen::Index u_at_, y_at_, w_at_;
};
}  // namespace

DELAYLAB_PLUGIN(MinimumVariance)
