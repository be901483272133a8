// Kalman filtering on the paper's augmented state space (model.hpp).
//
// Time-varying filter, Eqs. 8-12 (R1 = Γ Rw Γᵀ, R2 = Rv):
//   L(t)   = M(t) Θᵀ [Θ M(t) Θᵀ + Rv]⁻¹                 (8)  gain
//   x̂(t)   = x̄(t) + L(t) [y(t) − Θ x̄(t)]               (9)  measurement update
//   P(t)   = M(t) − L(t) Θ M(t)                          (10)
//   x̄(t+1) = Φ x̂(t) + Λ u(t)                             (11) time update
//   M(t+1) = Φ P(t) Φᵀ + R1                              (12)
// The engine calls measurement_update(y(t)), reads x̂ (ŷ(t+i|t) is
// x̂[ss.prediction_index(i)], docs/conventions.md, convention 4), then time_update(u(t)).
// M(0) = I unless given (convention 9); x̄(0) = 0 (convention 1).
//
// Steady state: M solves the filter-form discrete algebraic Riccati equation
//   M = Φ M Φᵀ − Φ M Θᵀ (Θ M Θᵀ + Rv)⁻¹ Θ M Φᵀ + Γ Rw Γᵀ
// with L, P as in Eqs. 8, 10 and the filter transition matrix
// Φ̄ = Φ − L Θ Φ (x̂(t+1) = Φ̄ x̂(t) + …), whose eigenvalues are the filter
// poles. Φ is always singular here (the delay chain), so the solver is the
// structure-preserving doubling algorithm (Chu, Fan & Lin 2005), which needs
// no inverse of Φ; the paper cites Pappas, Laub & Sandell (1980) instead.
// Only Rw/Rv matters for L (convention 9); M and P scale with Rv.
//
// Implementation (paper, "Implementation of the KFP"): `dense` evaluates
// Eqs. 8-12 with general matrix products. `structured` writes Φ = S + C, S the
// shift (ones on the subdiagonal), C the few nonzeros left (companion column,
// and x_p, Γ1 for Eq. 28), and requires Θ to select one state; the covariance
// step is then O(N²) instead of O(N³) and the steady-state step O(N) instead
// of O(N²). Both give the same numbers up to rounding (and work for Eq. 28).
//
// Multiplications per step (measurement + time update, Λu included),
// measured by count_multiplications() on a counting scalar, for Eq. 7 with
// all aᵢ, bᵢ ≠ 0 and N = n + d:
//   dense, time-varying      2N³ + 4N² + 4N (+N divisions)   n=1, d=3: 208 (+4)
//   dense, steady state      N² + 3N                          28
//   structured, time-varying N(N+1)/2 + 2N + nN + 2n + n(n+1)/2 (+1 division): 25 (+1)
//   structured, steady state N + 2n                           6
// The paper's 208 is exactly our dense time-varying count (MΘᵀ 16, ΘMΘᵀ 4,
// Θx̄ 4, L·innovation 4, ΘM 16, L(ΘM) 16, Φx̂ 16, Λu 4, ΦPΦᵀ 128). Its 12
// for the simplified form matches neither of our structured counts; one
// reading that gives 12 is a time-varying filter on the n process states
// only, fed with the delayed measurement, plus d open-loop prediction steps:
// for n = 1, 1 division + 5 products (x̂, P, M⁺ = a1²P + Rw, x̄⁺ = −a1x̂ + b1u)
// + 2d = 6 for the predictions. That form is exact only for an M(0) without
// correlation between the delay chain and the process states; ours keeps the
// full N-state filter of Eqs. 8-12 for any M(0).
#pragma once

#include <delaylab/errors.hpp>
#include <delaylab/lanes.hpp>
#include <delaylab/linear.hpp>
#include <delaylab/model.hpp>

#include <Eigen/Core>
#include <cstddef>
#include <memory>

namespace delaylab {

// Covariances of w(t) and v(t) (Eqs. 6-7). rw ≥ 0, rv > 0.
struct KalmanNoise {
  double rw = 1.0;
  double rv = 1.0;
};

enum class Implementation { dense, structured };
enum class KalmanMode { time_varying, steady_state };

// No stabilizing solution of the Riccati equation (the model is not
// detectable, or a mode on the unit circle receives no process noise).
class RiccatiError : public Error {
 public:
  using Error::Error;
};

// Steady-state filter from the Riccati equation above.
struct SteadyStateSolution {
  Eigen::MatrixXd M;        // a-priori covariance, the Riccati solution
  Eigen::MatrixXd P;        // a-posteriori covariance, M − L Θ M
  Eigen::VectorXd L;        // measurement-update gain
  Eigen::MatrixXd phi_bar;  // Φ̄ = Φ − L Θ Φ
  double spectral_radius = 0.0;  // of Φ̄, < 1
  double residual = 0.0;         // ‖M − Ric(M)‖_F / max(‖M‖_F, ‖ΓRwΓᵀ‖_F, Rv)
  int iterations = 0;            // doubling steps
};

// Throws ParamError for rw < 0, rv ≤ 0 or non-finite values, RiccatiError
// when no stabilizing solution exists. Rw = 0 is fine for a stable model
// (M = 0, L = 0, Remark 2's limit).
SteadyStateSolution solve_filter_riccati(const StateSpace& ss, const KalmanNoise& noise);

// The time-varying filter, Eqs. 8-12.
class KalmanFilter {
 public:
  // `m0` empty means M(0) = I. `structured` throws Error when Θ does not
  // select a single state (it does for every model built by model.hpp).
  KalmanFilter(StateSpace ss, KalmanNoise noise, Eigen::MatrixXd m0 = {},
               Implementation impl = Implementation::structured);
  KalmanFilter(StateSpace ss, KalmanNoise noise, Implementation impl);
  ~KalmanFilter();
  KalmanFilter(const KalmanFilter&);
  KalmanFilter& operator=(const KalmanFilter&);
  KalmanFilter(KalmanFilter&&) noexcept;
  KalmanFilter& operator=(KalmanFilter&&) noexcept;

  void measurement_update(double y);  // Eqs. 8-10
  void time_update(double u);         // Eqs. 11-12
  void reset();                       // x̄ = x̂ = 0, M = M(0), L = 0

  const Eigen::VectorXd& x_hat() const noexcept;  // x̂(t)
  const Eigen::VectorXd& x_bar() const noexcept;  // x̄(t) (after time_update: x̄(t+1))
  const Eigen::VectorXd& gain() const noexcept;   // L(t)
  const Eigen::MatrixXd& P() const noexcept;      // P(t)
  const Eigen::MatrixXd& M() const noexcept;      // M(t) (after time_update: M(t+1))
  const StateSpace& model() const noexcept;
  Implementation implementation() const noexcept;

 private:
  friend class KalmanFilterLanes;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The steady-state filter: fixed L, x̂ = x̄ + L (y − Θ x̄), x̄⁺ = Φ x̂ + Λ u.
class SteadyStateKalmanFilter {
 public:
  SteadyStateKalmanFilter(StateSpace ss, KalmanNoise noise,
                          Implementation impl = Implementation::structured);
  // With a given gain (e.g. from solve_filter_riccati or a test). A named
  // factory, since {rw, rv} would also convert to a 2-vector.
  static SteadyStateKalmanFilter from_gain(StateSpace ss, Eigen::VectorXd gain,
                                           Implementation impl = Implementation::structured);
  ~SteadyStateKalmanFilter();
  SteadyStateKalmanFilter(const SteadyStateKalmanFilter&);
  SteadyStateKalmanFilter& operator=(const SteadyStateKalmanFilter&);
  SteadyStateKalmanFilter(SteadyStateKalmanFilter&&) noexcept;
  SteadyStateKalmanFilter& operator=(SteadyStateKalmanFilter&&) noexcept;

  void measurement_update(double y);
  void time_update(double u);
  void reset();  // x̄ = x̂ = 0

  const Eigen::VectorXd& x_hat() const noexcept;
  const Eigen::VectorXd& x_bar() const noexcept;
  const Eigen::VectorXd& gain() const noexcept;
  const StateSpace& model() const noexcept;
  Implementation implementation() const noexcept;

  // The filter as a predictor's linear realization (<delaylab/linear.hpp>):
  // state x̄, inputs y(t), u(t), outputs x̂(t)[k] for each k of `outputs`:
  //   x̂ = (I − LΘ) x̄ + L y,   x̄⁺ = Φ x̂ + Λ u = Φ(I − LΘ) x̄ + ΦL y + Λ u   (Eqs. 9, 11)
  LinearRealization realization(const std::vector<int>& outputs) const;

 private:
  friend class KalmanFilterLanes;
  struct Impl;
  explicit SteadyStateKalmanFilter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// lane_width copies of a structured filter in lockstep (<delaylab/lanes.hpp>):
// the structured steps above run on LaneDouble, so lane k computes exactly
// what the filter it was made from computes on lane k's y and u. Made as
// that filter stands after reset(), and reset() puts it back there.
//
// A time-varying filter's gains L(t) do not depend on the data, so every
// lane and every run after a reset() steps through the same sequence: it
// is computed once, on doubles (the same operations, so the same bits), and
// kept for the next runs, up to the step where the recursion reaches a
// fixed point bit for bit, `kept_steps` steps, or kept_bytes of gains (8·N
// bytes a step), whichever comes first. A run past the kept steps computes
// its own gains from there.
class KalmanFilterLanes {
 public:
  static constexpr std::size_t kept_bytes = std::size_t{4} << 20;
  // Throws Error for a dense filter (its products are Eigen's, in an order of their own).
  explicit KalmanFilterLanes(const KalmanFilter& filter);
  KalmanFilterLanes(const KalmanFilter& filter, std::size_t kept_steps);
  explicit KalmanFilterLanes(const SteadyStateKalmanFilter& filter);
  ~KalmanFilterLanes();
  KalmanFilterLanes(KalmanFilterLanes&&) noexcept;
  KalmanFilterLanes& operator=(KalmanFilterLanes&&) noexcept;

  void measurement_update(LaneDouble y);
  void time_update(LaneDouble u);
  void reset();
  // x̂(t): x_hat()[i] is state i of every lane
  const LaneDouble* x_hat() const noexcept;
  // Time-varying: how many steps' gains are kept so far, and whether the
  // last of them is every later step's (the recursion's fixed point).
  std::size_t gains_kept() const noexcept;
  bool gains_settled() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Arithmetic of one predictor step (measurement update + time update),
// counted by running the filter code on a scalar type that counts its
// operations; the constant matrices (R1, Θ, Φ) are set up beforehand.
struct MultiplicationCount {
  long multiplications = 0;  // scalar products, including Λ u(t)
  long divisions = 0;        // the gain's division by ΘMΘᵀ + Rv
  long additions = 0;        // additions and subtractions
  int state_size = 0;        // N
};
MultiplicationCount count_multiplications(const StateSpace& ss, Implementation impl, KalmanMode mode);

}  // namespace delaylab
