// The closed loop of one experiment, composed once from its plugins' linear
// realizations (<delaylab/linear.hpp>) exactly as the engine runs a sample
// (engine.hpp), the feed-through inside the sample included:
//
//   ξ(t) = Σ_k ξ_k(t)  →  y(t), y_true(t) = plant(ξ(t))  →  ŷ(t+i|t) = predictor(y(t))
//        →  u(t) = controller(y*(t … t+d+1), ŷ, y(t))  →  every state advances with u(t)
//
// The result is one system driven by the exogenous set point and the noises:
//
//   X(t+1) = A X(t) + Br r(t) + Bn n(t)
//   z(t)   = C X(t) + Dr r(t) + Dn n(t)
//
// r(t) = [y*(t), …, y*(t+d+1)]: the set point the controller reads;
// n(t): every plugin's unit-variance white noises, independent;
// X = [plant | predictor | controller | u(t−1) | ŷ(t−1+d|t−1) … ŷ(t|t−d) | disturbances];
// the first `loop_states` are the loop, the disturbances' states after them
// are exogenous (they receive nothing from the loop). X(0) = 0 but for the
// disturbances that start random (X0), then the disturbances' jumps
// (X(at) += dx before z(at) is read).
//
// Outputs z (Output): y, y_true, u, Δu(t) = u(t) − u(t−1), ŷ(t+d|t), ξ, y*,
// e = y* − y, e_true = y* − y_true, and the d-step prediction error
// pred(t) = y(t) − ŷ(t|t−d) (the metrics' y(t+d) − ŷ(t+d|t), recorded d
// samples later).
#pragma once

#include "config.hpp"

#include <delaylab/linear.hpp>

#include <Eigen/Core>

#include <complex>
#include <optional>
#include <string>
#include <vector>

namespace delaylab {

struct ClosedLoop {
  enum Output : int { y, y_true, u, du, yhat, xi, y_sp, e, e_true, pred, output_count };
  static const std::vector<std::string>& output_names();

  Eigen::MatrixXd A, Br, Bn, C, Dr, Dn;
  // ξ(t) as if it were an input of its own (added to the disturbances'
  // sum): the loop's response to a load, for the offsets after a load step
  Eigen::VectorXd Bxi, Dxi;
  std::vector<std::string> noises;             // "plant w", "disturbance[0] 'white' e", …
  std::vector<LinearRealization::Jump> jumps;  // in X, in time order
  // X(0) = X0 ζ, ζ ~ N(0, I): the disturbances that start stationary
  // (LinearRealization::initial_covariance), one column a direction; no
  // columns when every state starts at rest
  Eigen::MatrixXd X0;
  int loop_states = 0;
  int delay = 0;  // d of the design model

  struct Block {
    std::string name;  // "plant 'arx'", "u(t−1)", …
    int offset = 0, size = 0;
  };
  std::vector<Block> blocks;

  int states() const noexcept { return static_cast<int>(A.rows()); }
  // The loop alone (A restricted to the loop states): its eigenvalues are
  // the closed-loop poles; the disturbances' own modes are not the loop's.
  Eigen::MatrixXd loop_matrix() const { return A.topLeftCorner(loop_states, loop_states); }
};

// The loop broken at the plant input: the plant is driven by v(t) instead of
// the controller's u(t), everything else as in the closed loop (the predictor
// still sees u(t)). x(t+1) = A x + B v,  u(t) = C x + D v, so that the loop
// gain is L = −(C (zI − A)⁻¹ B + D) and the closed loop is 1 + L = 0.
struct OpenLoop {
  Eigen::MatrixXd A;
  Eigen::VectorXd B;
  Eigen::RowVectorXd C;
  double D = 0.0;
};

struct Composition {
  std::optional<ClosedLoop> loop;      // when every plugin is linear
  std::optional<OpenLoop> open;        // the same, broken at the plant input
  std::vector<std::string> not_linear; // otherwise one line a plugin: "controller 'pid': the output is limited …"
};

// Composes the realizations the plugins gave when the experiment was
// resolved (PluginSpec::linearity: the instances built to check the
// parameters, at rest). A realization that does not fit its kind is an
// Error naming the plugin. `extra_delay` adds that many samples of delay between the
// controller and the plant (the delay margin's question).
Composition compose_closed_loop(const Experiment& e, int extra_delay = 0);

// Where a mode λ of a state matrix `a` lies against the unit circle. It is
// `marginal` when it is on the circle to rounding: λ/|λ| is an eigenvalue of
// a matrix within rounding of `a`, σ_min(a − (λ/|λ|) I) ≤ 64 N ε ‖a‖_F (a
// backward-error test: an integrator at exactly 1 that the eigensolver
// moved to 1 ± 1e-16 is marginal, whichever side rounding put it on).
// A − λI as a real matrix with the same singular values (each twice for a
// complex λ): A − λI itself for a real λ, else
// [[A − Re λ, Im λ], [−Im λ, A − Re λ]], whose null vectors [x; y] give the
// real pair x, y of a complex one.
Eigen::MatrixXd shifted_real_form(const Eigen::MatrixXd& a, std::complex<double> lambda);

enum class ModeSide { inside, marginal, outside };
ModeSide mode_side(const Eigen::MatrixXd& a, std::complex<double> lambda);
// Every eigenvalue (of `a`, already computed) strictly inside and none marginal.
bool asymptotically_stable(const Eigen::MatrixXd& a, const std::vector<std::complex<double>>& eigenvalues);

// An orthonormal basis of the observable subspace of (a, c), span{cᵀ, aᵀcᵀ,
// (aᵀ)²cᵀ, …}, grown one power at a time (each new block orthogonalized
// against the basis, its rank from an SVD) until it stops growing. Its
// complement, the unobservable subspace, is a-invariant and c maps it to 0.
Eigen::MatrixXd observable_basis(const Eigen::MatrixXd& a, const Eigen::MatrixXd& c);

// The loop as its outputs see it. The states no output observes (z = C x
// for every output of ClosedLoop::Output) form an A-invariant subspace, so
// the loop restricted to its orthogonal complement gives every output
// exactly, from any input. A mode on or outside the unit circle that lives
// there makes the loop internally unstable while every output stays bounded:
// the Smith predictor on an integrating plant, whose model integrates u with
// no feedback, is the classical case. nullopt when the outputs observe every
// loop state, or when a disturbance's state depends on the loop's.
std::optional<ClosedLoop> observed_part(const ClosedLoop& loop);

// The noise-free response from rest to the experiment's set point and
// disturbances over [0, samples): z(t) for each t, one row per sample.
Eigen::MatrixXd deterministic_response(const ClosedLoop& loop, const Experiment& e);

}  // namespace delaylab
