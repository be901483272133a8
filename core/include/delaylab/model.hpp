// The process model and the paper's augmented state space.
//
// ARX/ARMAX model with delay (Eqs. 1-5, docs/conventions.md, convention 2):
//   A(q⁻¹) y(t) = q⁻⁽¹⁺ᵈ⁾ B'(q⁻¹) u(t) + c ξ(t)
//   A(q⁻¹)  = 1 + a1 q⁻¹ + … + an q⁻ⁿ                         (Eq. 2)
//   B'(q⁻¹) = b1 + b2 q⁻¹ + … + bn q⁻⁽ⁿ⁻¹⁾                    (Eq. 5)
//   G_p = q⁻¹ B'/A (no delay), G_m = q⁻⁽¹⁺ᵈ⁾ B'/A.
//
// Augmented state space (Eqs. 6-7, convention 3), x = [x1 … xn, x_{n+1} … x_{n+d}]:
//   x(t+1) = Φ x(t) + Λ u(t) + Γ w(t),   y(t) = Θ x(t) + v(t)
//   Φ = [Φ1 0; Φx Φ2], Λ = [Λ1; 0], Γ = [Γ1; 0], Θ = [0 Θ2]
//   Φ1: ones on the subdiagonal, last column [−an … −a1]ᵀ;  Λ1 = [bn … b1]ᵀ
//   Φx: a single 1 in row 1, column n (x_{n+1}(t+1) = x_n(t));  Φ2: the shift
// so x_n(t) is the noise-free y(t+d) and x_{n+d−i}(t) the noise-free y(t+i).
//
// Disturbance-augmented form (Eqs. 28-29), x = [x_p, x1 … x_{n+d}]:
//   x_p(t+1) = x_p(t) + w(t);  the process states receive Γ1 x_p(t).
#pragma once

#include <delaylab/lanes.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <span>
#include <vector>

namespace delaylab {

struct ArxModel {
  std::vector<double> a;          // a1 … an (n ≥ 1)
  std::vector<double> b;          // b1 … bn; shorter lists are padded with zeros
  int delay = 0;                  // d ≥ 0, excluding the hold's one sample
  double disturbance_gain = 1.0;  // c: ξ enters the output as c/A(q⁻¹) ξ(t)
  double ts = 0.0;                // sample time in seconds, when known (a sampled continuous model); 0: samples only

  int order() const noexcept { return static_cast<int>(a.size()); }
  // b padded to n coefficients.
  std::vector<double> b_padded() const;
  // Steady-state gain of G_p: B'(1)/A(1). Infinite when A(1) = 0.
  double static_gain() const;
  // The same model with B' scaled by `factor` (Figs. 16-17: 0.8).
  ArxModel with_gain_factor(double factor) const;
  // Throws ParamError naming `a`, `b` or `delay` when the model is unusable.
  void validate() const;
};

struct StateSpace {
  Eigen::MatrixXd phi;       // Φ
  Eigen::VectorXd lambda;    // Λ
  Eigen::VectorXd gamma;     // Γ
  Eigen::RowVectorXd theta;  // Θ
  int n = 0;                 // process order
  int d = 0;                 // delay states
  int offset = 0;            // index of x1: 0, or 1 for the form of Eq. 28 (x_p first)

  int size() const noexcept { return static_cast<int>(phi.rows()); }
  // Index in x of x_k, k = 1 … n+d (the paper's 1-based numbering).
  int index(int k) const noexcept { return offset + k - 1; }
  // Index in x of the state that estimates y(t+i), i = 0 … d (convention 4).
  int prediction_index(int i) const noexcept { return offset + n + d - i - 1; }
};

// Eqs. 6-7. `gamma1` (length n) defaults to ones.
StateSpace augmented_state_space(const ArxModel& model, std::span<const double> gamma1 = {});

// Eqs. 28-29: x_p first, the process noise entering only through x_p.
StateSpace disturbance_augmented_state_space(const ArxModel& model, std::span<const double> gamma1 = {});

// Runs x(t+1) = Φ x(t) + Λ u(t) + Γ w(t) for a state space from the builders
// above, in O(n) operations per step whatever d is. The process states (x_p
// first for Eq. 28) are a vector; the delay chain is kept as what it is, the
// history of x_n (x_{n+k}(t) = x_n(t−k)), contiguous in a buffer that moves
// back to its start once every d + 64 steps. Predictors run their model with
// it, never a dense product. (The plants run their process as one difference
// equation instead, plugins/plants/arx_process.hpp: Eqs. 6-7 beside the
// output disturbance's filter would carry each root of A twice.)
class StateSimulation {
 public:
  explicit StateSimulation(const StateSpace& ss);
  // A copy has its own history buffer and window into it; a move takes the
  // buffer, and the window with it.
  StateSimulation(const StateSimulation& other);
  StateSimulation& operator=(const StateSimulation& other);
  StateSimulation(StateSimulation&&) noexcept = default;
  StateSimulation& operator=(StateSimulation&&) noexcept = default;

  // x ← Φ x + Λ u + Γ w
  void step(double u, double w) { step<true>(u, w); }
  // x ← Φ x + Λ u: the model run open loop, without noise
  void step(double u) { step<false>(u, 0.0); }
  // x = 0 (convention 1)
  void reset();
  // outputs()[i] = x_{n+d−i}(t), i = 0 … d: [0] = Θx, the noise-free y(t);
  // [i] the noise-free y(t+i) the model predicts from u alone; [d] = x_n(t).
  const double* outputs() const noexcept { return window_; }
  // The full state vector x of Eqs. 6-7 (or 28), and setting it.
  Eigen::VectorXd state() const;
  void set_state(const Eigen::VectorXd& x);

 private:
  friend class StateSimulationLanes;
  struct Row {  // of x_p, x1 … xn in Φ, Λ, Γ
    double companion = 0.0;  // the column of x_n: [−an … −a1]
    double lambda = 0.0, gamma = 0.0;
    double xp_gain = 0.0;  // Eq. 28: Γ1, the column of x_p
  };
  template <bool Noise>
  void step(double u, double w);
  template <bool Noise, class S>
  static S advance_states(const Row* row, S* v, int off, int n, bool first_order, S u, S w);
  void compact() noexcept;           // moves the window back to the buffer's start
  std::vector<Row> rows_;
  std::vector<double> x_;            // x_p, x1 … xn
  std::vector<double> history_;      // …, x_n(t−d), …, x_n(t)
  // The window x_n(t−d) … x_n(t) in history_, and where it must move back:
  // pointers, not indices, so that a step and outputs() read one member each.
  double* window_ = nullptr;
  const double* last_window_ = nullptr;
  int n_ = 0, d_ = 0, offset_ = 0;
  bool first_order_ = false;  // n = 1 without x_p
};

// x_p, x1 … xn one step on, the delay chain aside; returns x_n(t+1). On a
// double for StateSimulation, on a LaneDouble for StateSimulationLanes: one
// definition of the arithmetic, so the lanes are the scalar runs bit for bit.
template <bool Noise, class S>
inline S StateSimulation::advance_states(const Row* row, S* v, int off, int n, bool first_order, S u, S w) {
  const int rows = off + n;
  // x_k(t+1) = x_{k−1}(t) + companion_k x_n(t) + γ_k w + λ_k u, upwards from x1,
  // carrying the old x_{k−1} (a plain scalar loop: n is small). u is added
  // last: in a closed loop it arrives last, so nothing waits on it but one
  // product and one sum. The new x_n goes to the delay chain from a register,
  // not read back from v: in a closed loop that round trip through memory
  // would lengthen the path from u(t) to u(t+1).
  S xn_next;
  if (first_order) {  // Eq. 7 with n = 1: the common case needs no loop
    xn_next = v[0] = (Noise ? row[0].companion * v[0] + row[0].gamma * w : row[0].companion * v[0]) + row[0].lambda * u;
  } else {
    const S xn = v[rows - 1];
    S below(0.0);
    xn_next = S(0.0);
    for (int k = off; k < rows; ++k) {
      const S old = v[k];
      xn_next = v[k] = (Noise ? below + row[k].companion * xn + row[k].gamma * w : below + row[k].companion * xn) + row[k].lambda * u;
      below = old;
    }
  }
  if (!first_order && off == 1) {  // Eq. 28: x_p(t+1) = x_p(t) + w(t); the process states receive Γ1 x_p(t)
    const S xp = v[0];
    for (int k = 1; k < rows; ++k) v[k] += row[k].xp_gain * xp;
    v[0] = Noise ? xp + row[0].gamma * w : xp;
    xn_next = v[rows - 1];
  }
  return xn_next;
}

template <bool Noise>
inline void StateSimulation::step(double u, double w) {
  const double xn_next = advance_states<Noise>(rows_.data(), x_.data(), offset_, n_, first_order_, u, w);
  // the delay chain: x_{n+1}(t+1) = x_n(t), …, so the window moves by one
  if (window_ == last_window_) compact();
  window_[d_ + 1] = xn_next;
  ++window_;
}

// lane_width copies of a StateSimulation in lockstep (<delaylab/lanes.hpp>),
// each lane the scalar simulation's arithmetic; for a predictor's lanes.
class StateSimulationLanes {
 public:
  // As `sim` stands after reset().
  explicit StateSimulationLanes(const StateSimulation& sim)
      : rows_(sim.rows_), x_(sim.x_.size()), history_(sim.history_.size()), n_(sim.n_), d_(sim.d_),
        offset_(sim.offset_), first_order_(sim.first_order_) {
    reset();
  }
  StateSimulationLanes(const StateSimulationLanes&) = delete;
  StateSimulationLanes& operator=(const StateSimulationLanes&) = delete;

  // x ← Φ x + Λ u, as StateSimulation::step(u)
  void step(LaneDouble u) {
    const LaneDouble xn_next =
        StateSimulation::advance_states<false>(rows_.data(), x_.data(), offset_, n_, first_order_, u, LaneDouble(0.0));
    if (window_ == history_.data() + history_.size() - static_cast<std::size_t>(d_) - 1) {  // StateSimulation::compact
      std::copy(window_, window_ + d_ + 1, history_.data());
      window_ = history_.data();
    }
    window_[d_ + 1] = xn_next;
    ++window_;
  }
  void reset() {
    std::fill(x_.begin(), x_.end(), LaneDouble(0.0));
    std::fill(history_.begin(), history_.end(), LaneDouble(0.0));
    window_ = history_.data();
  }
  // as StateSimulation::outputs, lane by lane
  const LaneDouble* outputs() const noexcept { return window_; }

 private:
  std::vector<StateSimulation::Row> rows_;
  std::vector<LaneDouble> x_, history_;
  LaneDouble* window_ = nullptr;
  int n_, d_, offset_;
  bool first_order_;
};

}  // namespace delaylab
