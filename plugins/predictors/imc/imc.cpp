// imc — internal model control (Garcia and Morari, 1982) as the paper's
// Fig. 6 draws the KFP, with a designed filter G_F in place of the Kalman
// one (<delaylab/predictor_filters.hpp>):
//
//   y_e(t) = y(t) − G_m u(t)                    model error (Eq. 14's innovation)
//   y_f(t) = G_F(q⁻¹) y_e(t)
//   ŷ(t+i|t) = y_p(t+i−d) + y_f(t),  i = 0 … d  y_p = G_p u: ŷ(t+d|t) = G_p u(t) + G_F [y(t) − G_m u(t)]
//
// The filter is either designed, G_F = (1 − λ)^r / (1 − λq⁻¹)^r (`lambda`,
// `order`: unit static gain, so a step in the model error is removed from
// the prediction, as Eq. 30 asks), or given as polynomials in q⁻¹
// (`filter_num`, `filter_den`; our choice of names), which replace λ and r.
// λ = 0 is G_F = 1, the Smith predictor of Eq. 16 (`smith` with α = 1,
// sample for sample); r = 1 is `smith` with α = 1 − λ. Every ŷ(t+i|t)
// carries the same filtered model error, as the Smith predictor's do
// (convention 10), and the extra signal `y_f` records it.
//
// Realisation of G_F: the designed filter as r first-order sections in
// series, y_k(t) = (1 − λ) y_{k−1}(t) + λ y_k(t−1) (its poles are λ exactly;
// the expanded (1 − λq⁻¹)^r would move an r-fold pole by ε^(1/r)); the given
// one in transposed direct form II. As for `smith`, G_p u and G_m u come from
// the design model's state space (Eqs. 6-7) run open loop, so the design
// model must be stable: for integrating or unstable processes use
// `filtered_smith`.
#include <delaylab/plugin.hpp>
#include <delaylab/predictor_filters.hpp>

#include <algorithm>
#include <utility>
#include <vector>

namespace {
using namespace delaylab;

// s(t+1) = A s(t) + b x(t), y(t) = c s(t) + d x(t): G_F on the model error.
struct FilterRealization {
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  Eigen::RowVectorXd c;
  double d = 1.0;

  // y(t) from s(t) and x(t), and s moved on to s(t+1) (`next` is scratch of
  // s's size). On a double for a run, on a LaneDouble for lanes: one
  // definition of the arithmetic, each sum from its first term up.
  template <class S>
  S step(std::vector<S>& s, std::vector<S>& next, S x) const {
    const auto F = static_cast<std::size_t>(A.rows());
    const auto at = [](std::size_t j) { return static_cast<Eigen::Index>(j); };
    S y = F > 0 ? c(0) * s[0] : S(0.0);
    for (std::size_t j = 1; j < F; ++j) y += c(at(j)) * s[j];
    y = y + d * x;
    for (std::size_t i = 0; i < F; ++i) {
      S v = A(at(i), 0) * s[0];
      for (std::size_t j = 1; j < F; ++j) v += A(at(i), at(j)) * s[j];
      next[i] = v + b(at(i)) * x;
    }
    std::swap(s, next);
    return y;
  }
};

// r first-order sections (1 − λ)/(1 − λq⁻¹), state s_k = y_k(t−1).
FilterRealization sections(double lambda, int order) {
  FilterRealization f{Eigen::MatrixXd::Zero(order, order), Eigen::VectorXd::Zero(order),
                      Eigen::RowVectorXd::Zero(order), 1.0};
  Eigen::RowVectorXd out = Eigen::RowVectorXd::Zero(order);  // y_k as c s + d x, from y_0 = x
  double through = 1.0;
  for (int k = 0; k < order; ++k) {
    out = ((1.0 - lambda) * out).eval();
    out(k) += lambda;
    through *= 1.0 - lambda;
    f.A.row(k) = out;
    f.b(k) = through;
  }
  f.c = out;
  f.d = through;
  return f;
}

// num/den (den[0] = 1) in transposed direct form II: y = num0 x + s_0,
// s_j(t+1) = s_{j+1}(t) + num_{j+1} x(t) − den_{j+1} y(t).
FilterRealization direct_form(const FilterTransferFunction& tf) {
  const int N = static_cast<int>(std::max(tf.num.size(), tf.den.size())) - 1;
  auto coef = [](const std::vector<double>& p, int j) { return j < static_cast<int>(p.size()) ? p[std::size_t(j)] : 0.0; };
  FilterRealization f{Eigen::MatrixXd::Zero(N, N), Eigen::VectorXd::Zero(N), Eigen::RowVectorXd::Zero(N),
                      coef(tf.num, 0)};
  if (N > 0) f.c(0) = 1.0;
  for (int j = 0; j < N; ++j) {
    if (j + 1 < N) f.A(j, j + 1) = 1.0;
    f.A(j, 0) -= coef(tf.den, j + 1);
    f.b(j) = coef(tf.num, j + 1) - coef(tf.den, j + 1) * f.d;
  }
  return f;
}

class ImcPredictor final : public Predictor {
 public:
  static constexpr PluginInfo info{"imc", "1.0.0",
                                   "internal model control (Fig. 6) with the designed filter (1 − λ)^r/(1 − λq⁻¹)^r"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("lambda", 0.0).range(0.0, 1.0).written("λ").describe(
                "pole of the filter G_F = (1 − λ)^r/(1 − λq⁻¹)^r, 0 ≤ λ < 1; 0 = no filter (the Smith predictor)"),
            ParamDecl::integer("order", 1).range(1, 20).written("r").describe("order r of the filter G_F"),
            ParamDecl::number_list("filter_num", std::vector<double>{}).written("G_F numerator").describe(
                "G_F given instead: numerator [n0, n1, …] in powers of q⁻¹ (with filter_den; empty: designed)"),
            ParamDecl::number_list("filter_den", std::vector<double>{}).written("G_F denominator").describe(
                "G_F given instead: denominator [1, d1, …] in powers of q⁻¹, poles inside the unit circle")};
  }
  explicit ImcPredictor(const BuildContext& ctx)
      : Predictor(ctx.model->delay, {"y_f"}, {"y_f(t)"}),
        model_ss_(augmented_state_space(*ctx.model)),
        sim_(model_ss_),
        filter_(make_filter(ctx.params)),
        state_(static_cast<std::size_t>(filter_.A.rows()), 0.0),
        next_(state_) {}

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double> extra) override {
    const double* y_p = sim_.outputs();  // y_p[i] = x_{n+d−i}(t) = y_p(t+i−d)
    const double y_e = y - y_p[0];       // y(t) − G_m u(t)
    const double y_f = filter_.step(state_, next_, y_e);
    const std::size_t d = yhat.size() - 1;
    yhat[d] = y_p[d] + y_f;  // first: the controller reads it next (as smith does)
    for (std::size_t i = 0; i < d; ++i) yhat[i] = y_p[i] + y_f;
    extra[0] = y_f;
  }
  void do_advance(double u) override { sim_.step(u); }
  std::unique_ptr<PredictorLanes> do_lanes() const override { return std::make_unique<Lanes>(*this); }
  // State [x_m (Eqs. 6-7, open loop); s (G_F)]; inputs y, u. With
  // y_e = y − Θx_m: s⁺ = A_F s + b_F y_e, y_f = c_F s + d_F y_e and
  // ŷ(t+i|t) = x_m[k_i] + y_f (k_i = prediction_index(i)), extra y_f.
  Linearity do_linearity() const override {
    const StateSpace& ss = model_ss_;
    const int N = ss.size(), F = static_cast<int>(filter_.A.rows()), S = N + F, d = ss.d, P = d + 2;
    LinearRealization r;
    r.A = Eigen::MatrixXd::Zero(S, S);
    r.B = Eigen::MatrixXd::Zero(S, 2);
    r.C = Eigen::MatrixXd::Zero(P, S);
    r.D = Eigen::MatrixXd::Zero(P, 2);
    r.A.topLeftCorner(N, N) = ss.phi;
    r.B.block(0, 1, N, 1) = ss.lambda;
    r.A.block(N, 0, F, N) = -filter_.b * ss.theta;
    r.A.bottomRightCorner(F, F) = filter_.A;
    r.B.block(N, 0, F, 1) = filter_.b;
    Eigen::RowVectorXd y_f(S);  // y_f as a function of the state; its y column is d_F
    y_f << -filter_.d * ss.theta, filter_.c;
    for (int i = 0; i <= d + 1; ++i) {
      r.C.row(i) = y_f;
      if (i <= d) r.C(i, ss.prediction_index(i)) += 1.0;
      r.D(i, 0) = filter_.d;
    }
    return Linearity::of(std::move(r));
  }
  bool do_restart(const RandomStream&) override {
    sim_.reset();
    std::fill(state_.begin(), state_.end(), 0.0);
    return true;
  }

 private:
  // do_update and do_advance on every lane at once (<delaylab/lanes.hpp>)
  class Lanes final : public PredictorLanes {
   public:
    explicit Lanes(const ImcPredictor& p)
        : sim_(p.sim_), filter_(p.filter_), state_(p.state_.size()), next_(p.state_.size()),
          d_(static_cast<std::size_t>(p.delay())) {}
    void restart(std::span<const RandomStream, lane_width>) override {
      sim_.reset();
      std::fill(state_.begin(), state_.end(), LaneDouble(0.0));
    }
    void update(const double* y_in, double* yhat, double* extra) override {
      const LaneDouble* y_p = sim_.outputs();
      const LaneDouble y_e = LaneDouble::load(y_in) - y_p[0];
      const LaneDouble y_f = filter_.step(state_, next_, y_e);
      for (std::size_t i = 0; i <= d_; ++i) (y_p[i] + y_f).store(yhat + i * lane_width);
      y_f.store(extra);
    }
    void advance(const double* u) override { sim_.step(LaneDouble::load(u)); }

   private:
    StateSimulationLanes sim_;
    FilterRealization filter_;
    std::vector<LaneDouble> state_, next_;
    std::size_t d_;
  };

  static FilterRealization make_filter(const Params& p) {
    const std::vector<double>& num = p.numbers("filter_num");
    const std::vector<double>& den = p.numbers("filter_den");
    const double lambda = p.number("lambda");
    const int order = static_cast<int>(p.integer("order"));
    if (num.empty() && den.empty()) {
      imc_filter(lambda, order);  // checks λ < 1, which the declared range [0, 1] cannot say
      return sections(lambda, order);
    }
    if (num.empty() || den.empty())
      throw ParamError(num.empty() ? "filter_num" : "filter_den",
                       "a given filter needs both filter_num and filter_den (e.g. filter_num = [0.5], filter_den = "
                       "[1.0, -0.5])");
    if (lambda != 0.0 || order != 1)
      throw ParamError(lambda != 0.0 ? "lambda" : "order",
                       "the filter is given by filter_num and filter_den, which replace lambda and order: give "
                       "one or the other");
    return direct_form(rational_filter(num, den));
  }

  StateSpace model_ss_;
  StateSimulation sim_;
  FilterRealization filter_;
  std::vector<double> state_, next_;
};
}  // namespace

DELAYLAB_PLUGIN(ImcPredictor)
