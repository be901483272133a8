// The process every plant of ours simulates: an ARX model with delay
// (docs/conventions.md, conventions 2, 5, 6), its noises, and one of two
// entries for the disturbance ξ:
//
//   A(q⁻¹) y_true(t) = q⁻⁽¹⁺ᵈ⁾ B'(q⁻¹) (u(t) + l(t)) + q⁻ᵈ G(q⁻¹) w(t) + c_out ξ(t)
//   y(t) = y_true(t) + v(t)      w, v white, variances process_noise_variance
//                                 and measurement_noise_variance
//
//   at the output (Entry::output, the paper's form, convention 6): c_out = c, l = 0,
//     ξ enters without delay, through 1/A only;
//   at the process input (Entry::input, a load): l(t) = c ξ(t), c_out = 0,
//     ξ goes through the process and its delay, as u does.
//
// G(q⁻¹) w is the noise of Eqs. 6-7: w added to each of the n process states
// through Γ1 = [γ1 … γn], G = Σ_k γ_{n+1−k} q⁻ᵏ. With the output entry this is the paper's
// difference equation, e.g. y(t) − 0.9321 y(t−1) = −0.1717 u(t−4) + 0.9329 ξ(t).
//
// It is run as that one difference equation, in observer canonical form with
// N = n + d states s (y_true(t) = s1(t) + c_out ξ(t)):
//
//   s_k(t+1) = s_{k+1}(t) − a_k y_true(t) + β_k (u(t) + l(t)) + g_k w(t),   s_{N+1} = 0
//   β_{d+k} = b_k, g_{d+k} = σ_w γ_{n+1−k} (k = 1 … n), zero elsewhere
//
// so that each root of A is one mode of the process, whatever enters it. The
// split form y_true = Θx + D, with A D = c ξ beside the x of Eqs. 6-7, has
// each root twice: for an unstable A the two copies grow apart as the loop
// holds their sum, and a stable loop diverges in floating point (issue 23).
// All states start at rest (convention 1). The plant plugins (arx, fopdt,
// sopdt, ipdt, tf) hold one and their stream: per sample measure_*(ξ(t)),
// then advance*(u(t)). A sample costs O(n), whatever d is (a ring buffer
// shifts s).
#pragma once

#include <delaylab/lanes.hpp>
#include <delaylab/linear.hpp>
#include <delaylab/model.hpp>
#include <delaylab/random_lanes.hpp>
#include <delaylab/rng.hpp>
#include <delaylab/signals.hpp>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace delaylab::plants {

class ArxProcessLanes;

class ArxProcess {
 public:
  enum class Entry { output, input };

  ArxProcess(ArxModel model, std::vector<double> gamma1, double process_noise_variance,
             double measurement_noise_variance, Entry entry)
      : model_(std::move(model)),
        sw_(std::sqrt(process_noise_variance)),
        sv_(std::sqrt(measurement_noise_variance)),
        entry_(entry),
        input_gain_(entry == Entry::input ? model_.disturbance_gain : 0.0),
        output_gain_(entry == Entry::output ? model_.disturbance_gain : 0.0) {
    // validates the model and Γ1 as the predictors' Eqs. 6-7 do, and gives Γ1 (ones by default)
    const StateSpace ss = augmented_state_space(model_, gamma1);
    const int n = model_.order();
    b_ = model_.b_padded();
    noise_gain_.resize(static_cast<std::size_t>(n));
    for (int k = 1; k <= n; ++k) noise_gain_[static_cast<std::size_t>(k - 1)] = ss.gamma(n - k);
    s_.assign(static_cast<std::size_t>(n + model_.delay), 0.0);
  }

  const ArxModel& model() const noexcept { return model_; }
  Entry entry() const noexcept { return entry_; }

  // ξ at the output only (arx)
  Measurement measure_output(double xi, RandomStream& rng) { return measured(model_.disturbance_gain * xi, rng); }
  void advance(double u, RandomStream& rng) { step(u, sw_ > 0.0 ? sw_ * rng.normal() : 0.0); }

  // ξ at the entry the process was built with (the continuous plants, whose
  // entry is a parameter): both paths run, the one not taken with gain 0, so
  // that a sample costs what arx's does plus a product, and no branch.
  Measurement measure(double xi, RandomStream& rng) {
    load_ = input_gain_ * xi;
    return measured(output_gain_ * xi, rng);
  }
  void advance_loaded(double u, RandomStream& rng) { advance(u + load_, rng); }

  // at rest (convention 1)
  void restart() {
    std::fill(s_.begin(), s_.end(), 0.0);
    head_ = 0;
    y_true_ = load_ = 0.0;
  }

  // The difference equation above: state s (N = n + d), inputs u, ξ, then
  // the unit-variance noises w (scaled by the process noise's deviation) and
  // v (scaled by the measurement noise's).
  LinearRealization realization() const {
    const int n = model_.order(), d = model_.delay, N = n + d;
    LinearRealization r;
    r.noises = {"w", "v"};
    r.A = Eigen::MatrixXd::Zero(N, N);
    r.B = Eigen::MatrixXd::Zero(N, 4);
    r.C = Eigen::MatrixXd::Zero(2, N);
    r.D = Eigen::MatrixXd::Zero(2, 4);
    for (int k = 1; k < N; ++k) r.A(k - 1, k) = 1.0;  // s_k(t+1) = s_{k+1}(t) + …
    for (int k = 1; k <= n; ++k) {
      const double a = model_.a[static_cast<std::size_t>(k - 1)];
      // − a_k y_true(t) = − a_k (s1(t) + c_out ξ(t))
      r.A(k - 1, 0) = -a;
      r.B(k - 1, 1) -= a * output_gain_;
      const int delayed = d + k - 1;  // s_{d+k}
      r.B(delayed, 0) = b_[static_cast<std::size_t>(k - 1)];                // u
      r.B(delayed, 1) += b_[static_cast<std::size_t>(k - 1)] * input_gain_;  // ξ as a load, with u
      r.B(delayed, 2) = sw_ * noise_gain_[static_cast<std::size_t>(k - 1)];  // w
    }
    for (int row = 0; row < 2; ++row) {
      r.C(row, 0) = 1.0;
      r.D(row, 1) = output_gain_;
    }
    r.D(0, 3) = sv_;
    return r;
  }

 private:
  friend class ArxProcessLanes;
  // s_k, k = 1 … N, lives at s_[head_ + k − 1] (wrapped)
  std::size_t at(std::size_t k) const noexcept {
    const std::size_t i = head_ + k - 1;
    return i < s_.size() ? i : i - s_.size();
  }
  Measurement measured(double c_xi, RandomStream& rng) {
    y_true_ = (s_.empty() ? 0.0 : s_[head_]) + c_xi;  // s1(t) + c_out ξ(t)
    return {sv_ > 0.0 ? y_true_ + sv_ * rng.normal() : y_true_, y_true_};
  }
  // s(t+1) from s(t), y_true(t), the plant's input and w(t)
  void step(double u, double w) {
    const std::size_t N = s_.size(), n = b_.size(), d = N - n;
    s_[head_] = 0.0;  // s1(t) leaves; its slot is the new s_N, which receives nothing from s
    head_ = head_ + 1 < N ? head_ + 1 : 0;
    const double* a = model_.a.data();
    if (n == 1) {  // first order, the paper's plant: the loops below without their index arithmetic
      s_[head_] -= a[0] * y_true_;
      s_[at(d + 1)] += b_[0] * u + noise_gain_[0] * w;
      return;
    }
    for (std::size_t k = 1; k <= n; ++k) s_[at(k)] -= a[k - 1] * y_true_;
    for (std::size_t k = 1; k <= n; ++k) s_[at(d + k)] += b_[k - 1] * u + noise_gain_[k - 1] * w;
  }

  ArxModel model_;
  std::vector<double> b_;           // b1 … bn (B' padded to n)
  std::vector<double> noise_gain_;  // γ_{n+1−k}, k = 1 … n: w's coefficients in G(q⁻¹)
  std::vector<double> s_;           // the ring of s1 … sN
  std::size_t head_ = 0;            // where s1 is
  double y_true_ = 0.0;             // y_true(t), from the last measurement
  double sw_, sv_;
  double load_ = 0.0;  // c ξ(t), with the input entry
  Entry entry_;
  double input_gain_, output_gain_;  // c at the entry, 0 at the other
};

// lane_width copies of an ArxProcess in lockstep, for a plant plugin's lanes
// (<delaylab/lanes.hpp>): the states lane by lane with one ring head for all
// (every lane advances at once), the normals drawn from the lanes' streams in
// the order the scalar process draws them, and each lane's arithmetic that of
// ArxProcess's measured() and step(), operation for operation.
class ArxProcessLanes final : public PlantLanes {
 public:
  // `output_only`: ξ at the output, as ArxProcess::measure_output (arx);
  // else at the process's entry, as measure and advance_loaded (the continuous plants).
  ArxProcessLanes(const ArxProcess& process, bool output_only)
      : p_(process),
        output_only_(output_only),
        s_(process.s_.size()),
        a1_(p_.model_.a.front()),  // the model has n ≥ 1 (ArxModel's check, in ArxProcess's constructor)
        b1_(p_.b_.front()),
        g1_(p_.noise_gain_.front()) {}

  void restart(std::span<const RandomStream, lane_width> streams) override {
    normals_.restart(streams);
    std::fill(s_.begin(), s_.end(), LaneDouble(0.0));
    head_ = 0;
    y_true_ = load_ = LaneDouble(0.0);
  }
  void measure(const double* xi_in, double* y, double* y_true) override {
    const LaneDouble xi = LaneDouble::load(xi_in);
    LaneDouble c_xi;
    if (output_only_) {
      c_xi = p_.model_.disturbance_gain * xi;
    } else {
      load_ = p_.input_gain_ * xi;
      c_xi = p_.output_gain_ * xi;
    }
    y_true_ = (s_.empty() ? LaneDouble(0.0) : s_[head_]) + c_xi;
    y_true_.store(y_true);
    if (p_.sv_ > 0.0) {
      (y_true_ + p_.sv_ * normals_.next()).store(y);
    } else {
      y_true_.store(y);
    }
  }
  void advance(const double* u_in) override {
    LaneDouble u = LaneDouble::load(u_in);
    if (!output_only_) u = u + load_;
    LaneDouble w(0.0);
    if (p_.sw_ > 0.0) w = p_.sw_ * normals_.next();
    step(u, w);
  }

 private:
  std::size_t at(std::size_t k) const noexcept {
    const std::size_t i = head_ + k - 1;
    return i < s_.size() ? i : i - s_.size();
  }
  void step(LaneDouble u, LaneDouble w) {  // ArxProcess::step
    const std::size_t N = s_.size(), n = p_.b_.size(), d = N - n;
    s_[head_] = LaneDouble(0.0);
    head_ = head_ + 1 < N ? head_ + 1 : 0;
    if (n == 1) {  // the coefficients held here: a sample reads no vector of p_
      s_[head_] -= a1_ * y_true_;
      s_[at(d + 1)] += b1_ * u + g1_ * w;
      return;
    }
    const double* a = p_.model_.a.data();
    for (std::size_t k = 1; k <= n; ++k) s_[at(k)] -= a[k - 1] * y_true_;
    for (std::size_t k = 1; k <= n; ++k) s_[at(d + k)] += p_.b_[k - 1] * u + p_.noise_gain_[k - 1] * w;
  }

  const ArxProcess p_;  // the coefficients; its own state is not used
  bool output_only_;
  LaneNormals normals_;  // both noises' draws, in the scalar process's order
  std::vector<LaneDouble> s_;
  double a1_, b1_, g1_;  // a₁, b₁ and γ_n: all a first-order process needs
  std::size_t head_ = 0;
  LaneDouble y_true_, load_;
};

}  // namespace delaylab::plants
