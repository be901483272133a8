// The process every plant of ours simulates: an ARX model with delay in the
// augmented state space of Eqs. 6-7 (DESIGN.md conventions 2, 3, 5, 6), its
// noises, and one of two entries for the disturbance ξ.
//
//   x(t+1) = Φ x(t) + Λ (u(t) + l(t)) + Γ w(t)   w white, variance process_noise_variance,
//                                                 added to each of the n process states via Γ1
//   y_true(t) = Θ x(t) + D(t),   y(t) = y_true(t) + v(t)   v white, measurement_noise_variance
//
//   at the output (Entry::output, the paper's form, convention 6):
//     A(q⁻¹) D(t) = c ξ(t),  l = 0: ξ enters without delay, through 1/A only
//   at the process input (Entry::input, a load):
//     l(t) = c ξ(t),  D = 0: ξ goes through the process and its delay, as u does
//
// With the output entry, A y_true(t) = q⁻⁽¹⁺ᵈ⁾ B' u(t) + c ξ(t) + (noise): the
// paper's difference equations, e.g. y(t) − 0.9321 y(t−1) = −0.1717 u(t−4) +
// 0.9329 ξ(t). For an unstable or integrating A that filter is a mode no
// controller reaches (the exact analysis calls such a loop unstable); a load
// at the input is one the loop can act against. All states start at rest
// (convention 1). The plant plugins (arx, fopdt, sopdt, ipdt, tf) hold one and
// their stream: per sample measure_*(ξ(t)), then advance*(u(t)).
#pragma once

#include <delaylab/linear.hpp>
#include <delaylab/model.hpp>
#include <delaylab/rng.hpp>
#include <delaylab/signals.hpp>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace delaylab::plants {

class ArxProcess {
 public:
  enum class Entry { output, input };

  ArxProcess(ArxModel model, std::vector<double> gamma1, double process_noise_variance,
             double measurement_noise_variance, Entry entry)
      : model_(std::move(model)),
        gamma1_(std::move(gamma1)),
        sim_(augmented_state_space(model_, gamma1_)),
        dist_(model_.a.size(), 0.0),
        sw_(std::sqrt(process_noise_variance)),
        sv_(std::sqrt(measurement_noise_variance)),
        entry_(entry),
        input_gain_(entry == Entry::input ? model_.disturbance_gain : 0.0),
        output_gain_(entry == Entry::output ? model_.disturbance_gain : 0.0) {}

  const ArxModel& model() const noexcept { return model_; }
  Entry entry() const noexcept { return entry_; }

  // ξ at the output only (arx): D(t) = c ξ(t) − a1 D(t−1) − … − an D(t−n)
  Measurement measure_output(double xi, RandomStream& rng) {
    return measured(output_disturbance(model_.disturbance_gain * xi), rng);
  }
  void advance(double u, RandomStream& rng) { sim_.step(u, sw_ > 0.0 ? sw_ * rng.normal() : 0.0); }

  // ξ at the entry the process was built with (the continuous plants, whose
  // entry is a parameter): both paths run, the one not taken with gain 0, so
  // that a sample costs what arx's does plus a product, and no branch.
  Measurement measure(double xi, RandomStream& rng) {
    load_ = input_gain_ * xi;
    return measured(output_disturbance(output_gain_ * xi), rng);
  }
  void advance_loaded(double u, RandomStream& rng) { advance(u + load_, rng); }

  // at rest (convention 1)
  void restart() {
    sim_.reset();
    std::fill(dist_.begin(), dist_.end(), 0.0);
    load_ = 0.0;
  }

  // State [x (Eqs. 6-7, n + d); D(t−1) … D(t−n) for the output entry];
  // inputs u, ξ, then the unit-variance noises w (scaled by the process
  // noise's deviation, through Γ) and v (scaled by the measurement noise's).
  LinearRealization realization() const {
    const StateSpace ss = augmented_state_space(model_, gamma1_);
    const int N = ss.size(), n = model_.order(), S = entry_ == Entry::output ? N + n : N;
    const double c = model_.disturbance_gain;
    LinearRealization r;
    r.noises = {"w", "v"};
    r.A = Eigen::MatrixXd::Zero(S, S);
    r.B = Eigen::MatrixXd::Zero(S, 4);
    r.C = Eigen::MatrixXd::Zero(2, S);
    r.D = Eigen::MatrixXd::Zero(2, 4);
    r.A.topLeftCorner(N, N) = ss.phi;
    r.B.block(0, 0, N, 1) = ss.lambda;       // u
    r.B.block(0, 2, N, 1) = sw_ * ss.gamma;  // w
    for (int row = 0; row < 2; ++row) r.C.block(row, 0, 1, N) = ss.theta;
    if (entry_ == Entry::input) {
      r.B.block(0, 1, N, 1) = c * ss.lambda;  // ξ with u: x(t+1) = Φx + Λ(u + cξ) + Γw
    } else {
      // D(t) = c ξ(t) − a1 D(t−1) − … − an D(t−n), the new first entry of the history
      for (int k = 0; k < n; ++k) r.A(N, N + k) = -model_.a[static_cast<std::size_t>(k)];
      for (int k = 1; k < n; ++k) r.A(N + k, N + k - 1) = 1.0;
      r.B(N, 1) = c;
      // y_true = Θx + D(t), y = y_true + σ_v v
      for (int row = 0; row < 2; ++row) {
        r.C.block(row, N, 1, n) = r.A.block(N, N, 1, n);
        r.D(row, 1) = c;
      }
    }
    r.D(0, 3) = sv_;
    return r;
  }

 private:
  // D(t) from c ξ(t); dist_[k] holds D(t−1−k). One backward pass does the
  // products and the shift.
  double output_disturbance(double c_xi) {
    const double* a = model_.a.data();
    const std::size_t n = dist_.size();
    double dt = c_xi;
    for (std::size_t k = n - 1; k > 0; --k) {
      dt -= a[k] * dist_[k];
      dist_[k] = dist_[k - 1];
    }
    dt -= a[0] * dist_[0];
    dist_[0] = dt;
    return dt;
  }
  Measurement measured(double dt, RandomStream& rng) {
    const double y_true = sim_.outputs()[0] + dt;  // Θx(t) + D(t)
    return {sv_ > 0.0 ? y_true + sv_ * rng.normal() : y_true, y_true};
  }

  ArxModel model_;
  std::vector<double> gamma1_;
  StateSimulation sim_;
  std::vector<double> dist_;  // D(t−1) … D(t−n)
  double sw_, sv_;
  double load_ = 0.0;  // c ξ(t), with the input entry
  Entry entry_;
  double input_gain_, output_gain_;  // c at the entry, 0 at the other
};

}  // namespace delaylab::plants
