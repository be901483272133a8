// Coloured noise from white noise through a rational filter, shared by the
// ar1 and arma disturbances:
//
//   A(q⁻¹) ξ(t) = C(q⁻¹) σ e(t),   A = 1 + a1 q⁻¹ + … + an q⁻ⁿ,  C = 1 + c1 q⁻¹ + … + cm q⁻ᵐ
//
// e white, normal, unit variance, drawn from the disturbance's stream. In
// observable canonical form, N = max(n, m) states (a, c padded with zeros):
//
//   x(t+1) = F x(t) + g e(t),   ξ(t) = x1(t) + σ e(t)
//   F: first column −[a1 … aN]ᵀ, ones above the diagonal;  g = σ [c1 − a1, …, cN − aN]ᵀ
//
// Stationary start (the default): x(0) is drawn from the stationary
// distribution N(0, P), P = F P Fᵀ + g gᵀ (<delaylab/lyapunov.hpp>), so that
// ξ(t) is stationary from t = 0, with N draws before the first sample; A
// must then be stable. Start at rest: x(0) = 0 (convention 1).
//
// The linear realization is (F, g, e1ᵀ, σ), with the initial covariance P
// for the stationary start, so that the exact analysis's expected windowed
// metrics (method = "both") start where the runs do.
#pragma once

#include <delaylab/errors.hpp>
#include <delaylab/linear.hpp>
#include <delaylab/lyapunov.hpp>
#include <delaylab/params.hpp>
#include <delaylab/plugin.hpp>
#include <delaylab/random_lanes.hpp>
#include <delaylab/rng.hpp>
#include <delaylab/spectrum.hpp>

#include <algorithm>
#include <cmath>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace delaylab::disturbances {

class ArmaProcess {
 public:
  // `a`, `c`: the coefficients after the leading 1; `deviation` σ. `a_name`
  // is the parameter a stability problem is reported against.
  ArmaProcess(std::vector<double> a, std::vector<double> c, double deviation, bool stationary_start,
              const std::string& a_name)
      : N_(std::max(a.size(), c.size())), sd_(deviation), stationary_(stationary_start) {
    a.resize(N_, 0.0);
    c.resize(N_, 0.0);
    F_ = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(N_), static_cast<Eigen::Index>(N_));
    g_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(N_));
    for (std::size_t k = 0; k < N_; ++k) {
      const auto i = static_cast<Eigen::Index>(k);
      F_(i, 0) = -a[k];
      if (i + 1 < F_.cols()) F_(i, i + 1) = 1.0;
      g_(i) = sd_ * (c[k] - a[k]);
    }
    neg_a_ = a;
    for (double& v : neg_a_) v = -v;
    x_.assign(N_, 0.0);
    if (stationary_ && N_ > 0) {
      const double radius = spectral_radius(F_);
      if (!(radius < 1.0))
        throw ParamError(a_name, "A(q⁻¹) has a root of modulus " + std::to_string(radius) +
                                     " ≥ 1: a process that is not stationary has no stationary start "
                                     "(start = \"rest\" starts it from rest)");
      const Eigen::MatrixXd P = solve_discrete_lyapunov(F_, g_ * g_.transpose());
      start_factor_ = covariance_factor(P);
    }
  }

  // Back to the start, drawing the stationary initial state from `rng`.
  void restart(RandomStream& rng) { start(rng, x_.data()); }

  void values(std::span<double> out, RandomStream& rng) {
    for (double& v : out) v = next(x_.data(), rng.normal());
  }

  LinearRealization realization() const {
    LinearRealization r;
    const auto N = static_cast<Eigen::Index>(N_);
    r.noises = {"e"};
    r.A = F_;
    r.B = g_;
    r.C = Eigen::MatrixXd::Zero(1, N);
    if (N > 0) r.C(0, 0) = 1.0;
    r.D = Eigen::MatrixXd::Constant(1, 1, sd_);
    if (stationary_ && N > 0) r.initial_covariance = start_factor_ * start_factor_.transpose();
    return r;
  }

 private:
  friend class ArmaProcessLanes;

  // x(0) into x: 0, or drawn from `rng` for the stationary start.
  void start(RandomStream& rng, double* x) const {
    std::fill(x, x + N_, 0.0);
    if (!stationary_ || N_ == 0) return;
    Eigen::VectorXd z(static_cast<Eigen::Index>(N_));
    for (Eigen::Index i = 0; i < z.size(); ++i) z(i) = rng.normal();
    const Eigen::VectorXd x0 = start_factor_ * z;
    for (std::size_t k = 0; k < N_; ++k) x[k] = x0(static_cast<Eigen::Index>(k));
  }
  // ξ(t) from x(t) and e(t), x moved on to x(t+1). On a double for a run,
  // on a LaneDouble for lanes: one definition of the arithmetic.
  template <class S>
  S next(S* x, S e) const {
    if (N_ == 0) return sd_ * e;
    const S x1 = x[0];
    const S v = x1 + sd_ * e;
    // x_k(t+1) = −a_k x1(t) + x_{k+1}(t) + g_k e(t)
    for (std::size_t k = 0; k + 1 < N_; ++k) x[k] = neg_a_[k] * x1 + x[k + 1] + g_(static_cast<Eigen::Index>(k)) * e;
    x[N_ - 1] = neg_a_[N_ - 1] * x1 + g_(static_cast<Eigen::Index>(N_ - 1)) * e;
    return v;
  }

  std::size_t N_;
  double sd_;
  bool stationary_;
  Eigen::MatrixXd F_;
  Eigen::VectorXd g_;
  Eigen::MatrixXd start_factor_;  // x(0) = start_factor_ z, z ~ N(0, I): its covariance is P
  std::vector<double> neg_a_;     // −a1 … −aN
  std::vector<double> x_;
};

inline ParamDecl start_decl() {
  return ParamDecl::string("start", "stationary", {"stationary", "rest"})
      .written("start")
      .describe("stationary: ξ is stationary from the first sample (the state drawn from its stationary "
                "distribution); rest: the filter starts at rest");
}

// An ArmaProcess in every lane at once (<delaylab/lanes.hpp>): lane k
// starts as the process restarted with its stream would, then draws a
// block's normals in one loop and filters them.
class ArmaProcessLanes final : public DisturbanceLanes {
 public:
  explicit ArmaProcessLanes(const ArmaProcess& process)
      : process_(process), x_(process.N_), starts_(lane_width * process.N_) {}
  void restart(std::span<const RandomStream, lane_width> streams) override {
    const std::size_t N = process_.N_;
    streams_.assign(streams.begin(), streams.end());  // each lane's, drawn from for its x(0)
    double* const x = starts_.data();                 // lane k's x(0) at k·N
    for (std::size_t k = 0; k < lane_width; ++k) process_.start(streams_[k], x + k * N);
    for (std::size_t j = 0; j < N; ++j) x_[j] = LaneDouble::of(x[j], x[N + j], x[2 * N + j], x[3 * N + j]);
    rng_ = RandomLanes<lane_width>(std::span<const RandomStream, lane_width>(streams_.data(), lane_width));
  }
  void values(long, std::span<double> out) override {
    rng_.fill_normals(out.data(), out.size() / lane_width);  // the block's draws, then the filter over them
    for (std::size_t i = 0; i < out.size(); i += lane_width)
      process_.next(x_.data(), LaneDouble::load(out.data() + i)).store(out.data() + i);
  }

 private:
  ArmaProcess process_;
  std::vector<LaneDouble> x_;
  std::vector<RandomStream> streams_;  // kept from restart to restart, as starts_: no allocation a run
  std::vector<double> starts_;
  RandomLanes<lane_width> rng_;
};

// A disturbance that is an ArmaProcess (ar1, arma): the values, restarts and
// realization of its process, once; a plugin builds the process from its parameters.
class ArmaDisturbanceBase : public Disturbance {
 public:
  ArmaDisturbanceBase(const BuildContext& ctx, ArmaProcess process) : rng_(ctx.rng), process_(std::move(process)) {
    process_.restart(rng_);
  }

 protected:
  void do_values(long, std::span<double> out) override { process_.values(out, rng_); }
  bool do_restart(const RandomStream& rng) override {
    rng_ = rng;
    process_.restart(rng_);
    return true;
  }
  Linearity do_linearity() const override { return Linearity::of(process_.realization()); }
  std::unique_ptr<DisturbanceLanes> do_lanes() const override { return std::make_unique<ArmaProcessLanes>(process_); }

 private:
  RandomStream rng_;
  ArmaProcess process_;
};

}  // namespace delaylab::disturbances
