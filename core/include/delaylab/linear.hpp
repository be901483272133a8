// Linear realizations: how a plugin that is linear and time-invariant says
// so exactly, so that the host can compose the closed loop and analyse it
// without simulating it (stability, exact variances, offsets, margins; see
// `delaylab analyze` and `[experiment] method`).
//
// A realization is a discrete state space in the engine's own sample order
// (the loop in the engine's header, docs/architecture.md):
//
//   x(t+1) = A x(t) + B [s(t); n(t)]
//   z(t)   = C x(t) + D [s(t); n(t)]
//
// s are the signal inputs and z the outputs that the plugin's kind fixes, in
// this order (linear_inputs() and linear_outputs() give their names):
//
//   kind         s                                          z
//   plant        u(t), ξ(t)                                 y(t), y_true(t)
//   predictor    y(t), u(t)                                 ŷ(t+i|t) for i = 0 … d, then the extra signals
//   controller   y*(t), …, y*(t+d+1), ŷ(t|t), …, ŷ(t+d|t), y(t)    u(t)
//   disturbance  (none)                                     ξ_k(t)
//
// n are the plugin's own noises, each white, Gaussian, of unit variance and
// independent of every other noise (the plant's w and v: scale them into B
// and D). A plant is measured and a predictor updated before u(t) exists, so
// their D columns of u must be zero (the host checks). Entries of ŷ below a
// predictor's first_horizon() may be any value; no controller reads them.
//
// The state starts at rest, x(0) = 0 (convention 1), unless the realization
// declares an initial covariance (x(0) ~ N(0, P0), drawn when the run
// restarts), and except for jumps: at
// sample `at`, before z(at) is read, x(at) += dx. That is how an exogenous
// signal with an onset is an autonomous system: a step of size h at sample
// k is A = 1, C = 1, one jump {k, [h]}; a ramp held after a duration is a
// second jump that cancels its slope.
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

namespace delaylab {

enum class PluginKind : std::uint32_t;

struct LinearRealization {
  Eigen::MatrixXd A, B, C, D;
  std::vector<std::string> noises;  // names of the noise inputs: the last noises.size() columns of B and D
  struct Jump {
    long at = 0;         // sample
    Eigen::VectorXd dx;  // added to x(at)
  };
  std::vector<Jump> jumps;
  // The covariance of x(0) for a state that starts random, with mean 0 (a
  // disturbance that starts stationary: ar1, arma); empty: x(0) = 0. The
  // exact analysis's expected windowed metrics start from it.
  Eigen::MatrixXd initial_covariance;

  int states() const noexcept { return static_cast<int>(A.rows()); }
};

// A plugin's answer to "are you linear?": a realization, or why not.
class Linearity {
 public:
  // Linear and time-invariant, with this realization.
  static Linearity of(LinearRealization realization);
  // Not linear, or not time-invariant: `reason` says why, in words a user
  // reads in the analysis ("the output is limited to [u_min, u_max]").
  static Linearity none(std::string reason);

  bool is_linear() const noexcept { return realization_.has_value(); }
  // Throws Error when not linear.
  const LinearRealization& realization() const;
  const std::string& reason() const noexcept { return reason_; }

 private:
  std::optional<LinearRealization> realization_;
  std::string reason_;
};

// The names of the signal inputs and outputs of a kind's realization, for a
// design model with delay d and a predictor with the given extra signals.
std::vector<std::string> linear_inputs(PluginKind kind, int delay);
std::vector<std::string> linear_outputs(PluginKind kind, int delay, const std::vector<std::string>& extra_signals = {});

// Empty when `r` fits the kind (sizes of A, B, C, D and the jumps, finite
// entries, no feed-through from u where the engine needs none), else what
// does not, in words.
std::string check_realization(const LinearRealization& r, PluginKind kind, int delay,
                              const std::vector<std::string>& extra_signals = {});

}  // namespace delaylab
