// filtered_smith — the filtered Smith predictor for stable, integrating and
// unstable processes (Normey-Rico and Camacho, "Dead-time compensators: a
// survey", Control Eng. Practice 16, 2008; "Unified approach for robust
// dead-time compensator design", J. Process Control 19, 2009), in its
// internally stable implementation, derived here in discrete time for the
// design model G_m = q⁻⁽¹⁺ᵈ⁾ B'/A, G_p = q⁻¹ B'/A (convention 2):
//
//   ŷ(t+d|t) = G_p u(t) + F_r(q⁻¹) [y(t) − G_m u(t)] = S(q⁻¹) u(t) + F_r(q⁻¹) y(t)
//   S = G_p (1 − q⁻ᵈ F_r)
//
// The Smith predictor runs G_p and G_m open loop, which an integrating or
// unstable A cannot allow (its states drift or diverge even when ŷ does
// not). Here F_r = N/(1 − λq⁻¹)^k is chosen so that 1 − q⁻ᵈ F_r vanishes at
// every root of A at or outside the unit circle (A = A_u A_s) and once more
// at q = 1 (F_r(1) = 1, an offset-free prediction; on an integrating model
// the zero at q = 1 is then double, which lets a PI controller reject a step
// load at the input without offset):
//
//   (1 − λq⁻¹)^k − q⁻ᵈ N = A_u (1 − q⁻¹) Q,   k = deg A_u + 1,  deg N = k − 1
//
// N solves q⁻ᵈ N ≡ (1 − λq⁻¹)^k mod A_u (1 − q⁻¹), and Q follows by exact
// polynomial division, so that S = q⁻¹ B' (1 − q⁻¹) Q / (A_s (1 − λq⁻¹)^k)
// has no unstable pole left; S and F_r are realised together, as the one
// stable difference equation
//
//   A_s (1 − λq⁻¹)^k ŷ(t+d|t) = q⁻¹ B' (1 − q⁻¹) Q u(t) + A_s N y(t)
//
// (<delaylab/predictor_filters.hpp>, filtered_smith_design). λ in [0, 1),
// the filter's pole, is the robustness knob: larger λ is slower and more
// tolerant of model error. On a stable model F_r = (1 − λ)/(1 − λq⁻¹), the
// Smith predictor with the exponential filter α = 1 − λ (convention 8).
//
// Our choices: the condition set (the unstable roots and q = 1, above), the
// form of F_r, and the other horizons. Each ŷ(t+i|t), 1 ≤ i < d, is the
// filtered Smith predictor of horizon i, q⁻⁽ᵈ⁻ⁱ⁾ G_p u + F_i [y − G_m u], with
// F_i designed as F_r with the delay i (the d-step F_r would leave
// q⁻⁽ᵈ⁻ⁱ⁾G_p(1 − q⁻ⁱF_r) unstable); ŷ(t|t) = y(t) for d > 0. For d = 0 the
// one prediction, ŷ(t|t) = ŷ(t+d|t), is the one the controller reads, and is
// the filtered Smith predictor itself, G_p u + F_r [y − G_m u] (horizon 0):
// on a stable model the Smith predictor with α = 1 − λ there too. (It read
// y(t) before, ignoring λ: on the process batch's members without dead time
// its margins differed from the Smith predictor's.) With a perfect model and
// no disturbance, ŷ(t+i|t) = y(t+i) exactly, as for the Smith predictor.
#include <delaylab/plugin.hpp>
#include <delaylab/predictor_filters.hpp>

#include <algorithm>
#include <utility>

namespace {
using namespace delaylab;

class FilteredSmithPredictor final : public Predictor {
 public:
  static constexpr PluginInfo info{"filtered_smith", "1.0.0",
                                   "filtered Smith predictor, internally stable on integrating and unstable processes"};
  static std::vector<ParamDecl> parameters() {
    return {ParamDecl::number("lambda", 0.0).range(0.0, 1.0).written("λ").describe(
        "pole of the predictor filter F_r = N/(1 − λq⁻¹)^k, 0 ≤ λ < 1: larger is slower and more robust")};
  }
  explicit FilteredSmithPredictor(const BuildContext& ctx) : Predictor(ctx.model->delay) {
    const ArxModel& m = *ctx.model;
    Equations& q = eq_;
    q.d = m.delay;
    const double lambda = ctx.params.number("lambda");
    q.first = q.d == 0 ? 0 : 1;
    std::vector<FilteredSmithDesign> designs;
    for (int h = q.first; h <= q.d; ++h) designs.push_back(filtered_smith_design(m, lambda, h));  // checks λ < 1
    q.horizons = static_cast<int>(designs.size());
    q.den = designs.front().den;  // A_s (1 − λq⁻¹)^k, the same for every horizon
    for (const auto& des : designs) {
      q.u_len = std::max(q.u_len, static_cast<int>(des.u_num.size()) - 1);
      q.y_len = std::max(q.y_len, static_cast<int>(des.y_num.size()) - 1);
    }
    q.p_len = static_cast<int>(q.den.size()) - 1;
    q.u_coef.assign(std::size_t(q.horizons) * std::size_t(q.u_len), 0.0);
    q.y_coef.assign(std::size_t(q.horizons) * std::size_t(q.y_len + 1), 0.0);
    for (int h = q.first; h <= q.d; ++h) {
      const FilteredSmithDesign& des = designs[std::size_t(h - q.first)];
      for (std::size_t j = 1; j < des.u_num.size(); ++j) q.u_coef[q.u_at(h, int(j))] = des.u_num[j];
      for (std::size_t j = 0; j < des.y_num.size(); ++j) q.y_coef[q.y_at(h, int(j))] = des.y_num[j];
    }
    hist_.resize(q);
  }

 protected:
  void do_update(double y, std::span<double> yhat, std::span<double>) override {
    yhat[0] = y;
    eq_.update(hist_, y, [&](int h, double v) { yhat[std::size_t(h)] = v; });
  }
  void do_advance(double u) override { Equations::push(hist_.u.data(), eq_.u_len, u); }
  std::unique_ptr<PredictorLanes> do_lanes() const override { return std::make_unique<Lanes>(eq_); }
  // State [u(t−1 … t−L_u); y(t−1 … t−L_y); ŷ_1(t−1 … t−L_p); …; ŷ_d(…)]
  // (for d = 0: ŷ_0); inputs y, u; outputs ŷ(t|t) = y(t) (d > 0), then
  // ŷ_h(t) by the difference equation above. Its poles: 0 (the histories) and the roots of
  // A_s (1 − λq⁻¹)^k, once per horizon, all inside the unit circle.
  Linearity do_linearity() const override {
    const Equations& q = eq_;
    const int d = q.d, S = q.u_len + q.y_len + q.horizons * q.p_len;
    LinearRealization r;
    r.A = Eigen::MatrixXd::Zero(S, S);
    r.B = Eigen::MatrixXd::Zero(S, 2);
    r.C = Eigen::MatrixXd::Zero(d + 1, S);
    r.D = Eigen::MatrixXd::Zero(d + 1, 2);
    if (q.first == 1) r.D(0, 0) = 1.0;
    const int y0 = q.u_len, p0 = q.u_len + q.y_len;
    auto shift = [&](int first, int len) {
      for (int j = 1; j < len; ++j) r.A(first + j, first + j - 1) = 1.0;
    };
    shift(0, q.u_len);
    if (q.u_len > 0) r.B(0, 1) = 1.0;
    shift(y0, q.y_len);
    if (q.y_len > 0) r.B(y0, 0) = 1.0;
    for (int h = q.first; h <= d; ++h) {
      const int ph = p0 + (h - q.first) * q.p_len;
      for (int j = 1; j <= q.u_len; ++j) r.C(h, j - 1) = q.u_coef[q.u_at(h, j)];
      for (int j = 1; j <= q.y_len; ++j) r.C(h, y0 + j - 1) = q.y_coef[q.y_at(h, j)];
      for (int j = 1; j <= q.p_len; ++j) r.C(h, ph + j - 1) = -q.den[std::size_t(j)];
      r.D(h, 0) = q.y_coef[q.y_at(h, 0)];
      if (q.p_len > 0) {
        r.A.row(ph) = r.C.row(h);
        r.B(ph, 0) = r.D(h, 0);
        shift(ph, q.p_len);
      }
    }
    return Linearity::of(std::move(r));
  }
  bool do_restart(const RandomStream&) override {
    hist_.resize(eq_);
    return true;
  }

 private:
  // The past the difference equations read, at zero (convention 1):
  // u(t−1 …), y(t−1 …) and each horizon's ŷ_h(t−1 …).
  template <class S>
  struct Histories {
    std::vector<S> u, y, p;
    template <class Eq>
    void resize(const Eq& q) {
      u.assign(std::size_t(q.u_len), S(0.0));
      y.assign(std::size_t(q.y_len), S(0.0));
      p.assign(std::size_t(q.horizons) * std::size_t(q.p_len), S(0.0));
    }
  };

  // The designed difference equations, one a horizon.
  struct Equations {
    int d = 0;
    int first = 1;     // the first designed horizon: 1, or 0 when d = 0
    int horizons = 0;  // designed horizons: first … d
    int u_len = 0, y_len = 0, p_len = 0;
    std::vector<double> den{1.0};
    std::vector<double> u_coef, y_coef;  // per horizon h = first … d: u_num[1 … L_u], y_num[0 … L_y]

    std::size_t u_at(int h, int j) const { return std::size_t(h - first) * std::size_t(u_len) + std::size_t(j - 1); }
    std::size_t y_at(int h, int j) const { return std::size_t(h - first) * std::size_t(y_len + 1) + std::size_t(j); }

    template <class S>
    static void push(S* hist, int len, S v) {
      if (len == 0) return;
      std::copy_backward(hist, hist + len - 1, hist + len);
      hist[0] = v;
    }
    // For each horizon h: den ŷ_h = u_num u + y_num y, from the histories
    // u(t−1 …), y(t−1 …) and ŷ_h(t−1 …); put(h, ŷ_h(t)), then y(t) into
    // its history. On a double for a run, on a LaneDouble for lanes: one
    // definition of the arithmetic.
    template <class S, class Put>
    void update(Histories<S>& hist, S y, Put put) const {
      for (int h = first; h <= d; ++h) {
        S v = y_coef[y_at(h, 0)] * y;
        for (int j = 1; j <= u_len; ++j) v += u_coef[u_at(h, j)] * hist.u[std::size_t(j - 1)];
        for (int j = 1; j <= y_len; ++j) v += y_coef[y_at(h, j)] * hist.y[std::size_t(j - 1)];
        S* past = hist.p.data() + std::size_t(h - first) * std::size_t(p_len);
        for (int j = 1; j <= p_len; ++j) v -= den[std::size_t(j)] * past[j - 1];
        if (p_len > 0) {
          std::copy_backward(past, past + p_len - 1, past + p_len);
          past[0] = v;
        }
        put(h, v);
      }
      push(hist.y.data(), y_len, y);
    }
  };

  // do_update and do_advance on every lane at once (<delaylab/lanes.hpp>)
  class Lanes final : public PredictorLanes {
   public:
    explicit Lanes(const Equations& eq) : eq_(eq) { hist_.resize(eq_); }
    void restart(std::span<const RandomStream, lane_width>) override { hist_.resize(eq_); }
    void update(const double* y_in, double* yhat, double*) override {
      const LaneDouble y = LaneDouble::load(y_in);
      y.store(yhat);
      eq_.update(hist_, y, [&](int h, LaneDouble v) { v.store(yhat + std::size_t(h) * lane_width); });
    }
    void advance(const double* u) override { Equations::push(hist_.u.data(), eq_.u_len, LaneDouble::load(u)); }

   private:
    Equations eq_;
    Histories<LaneDouble> hist_;
  };

  Equations eq_;
  Histories<double> hist_;
};
}  // namespace

DELAYLAB_PLUGIN(FilteredSmithPredictor)
