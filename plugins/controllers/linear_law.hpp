// What the minimum_variance, lqg and gpc controllers share: a law that is
// linear in the controller's memory x (past inputs, outputs, set points) and
// in its inputs s = [y*(t … t+d+1), ŷ(t|t) … ŷ(t+d|t), y(t)] (the order of
// <delaylab/linear.hpp>),
//
//   u_law(t) = law(x(t), s(t)),   u(t) = u_law(t) clamped to [u_min, u_max],
//   x(t+1)   = next(x(t), s(t), u(t)),
//
// with the applied u(t) kept in the memory: that is the anti-windup of a
// polynomial or state-feedback law (the law sees the input the plant got).
// Without limits the loop is linear, and its realization is read off the two
// functions themselves (their values on unit vectors), so that the run and
// the realization cannot disagree about the law.
#pragma once

#include <delaylab/plugin.hpp>
#include <delaylab/spectrum.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace delaylab::plugins {

inline std::vector<ParamDecl> output_limit_parameters() {
  constexpr double inf = std::numeric_limits<double>::infinity();
  return {ParamDecl::number("u_min", -inf).written("u_min").describe(
              "lower output limit; the law's memory keeps the applied u (anti-windup)"),
          ParamDecl::number("u_max", inf).written("u_max").describe("upper output limit")};
}

// Throws ParamError naming `param` unless 1 + c1 q⁻¹ + … + ck q⁻ᵏ has all its
// roots strictly inside the unit circle (a polynomial the law divides by).
inline void require_stable_monic(const std::vector<double>& tail, const char* param, const std::string& what) {
  if (tail.empty()) return;
  for (double c : tail)
    if (!std::isfinite(c)) throw ParamError(param, what + ": every coefficient must be finite");
  const auto k = static_cast<Eigen::Index>(tail.size());
  Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(k, k);
  for (Eigen::Index i = 0; i < k; ++i) companion(0, i) = -tail[static_cast<std::size_t>(i)];
  for (Eigen::Index i = 1; i < k; ++i) companion(i, i - 1) = 1.0;
  const double radius = spectral_radius(companion);
  if (!(radius < 1.0 - 1e-9)) {
    std::ostringstream o;
    o << what << " must have all its roots inside the unit circle (the law divides by it); its largest root has |z| = "
      << radius;
    throw ParamError(param, o.str());
  }
}

class LinearLawController : public Controller {
 protected:
  LinearLawController(const BuildContext& ctx, int memory_size)
      : delay_(ctx.model->delay),
        u_min_(ctx.params.number("u_min")),
        u_max_(ctx.params.number("u_max")),
        x_(Eigen::VectorXd::Zero(memory_size)),
        s_(Eigen::VectorXd::Zero(2 * ctx.model->delay + 4)) {
    if (!(u_min_ < u_max_)) throw ParamError("u_max", "u_max must be greater than u_min");
  }

  // u(t) before the limits. Reads only the entries of s it needs: entries of
  // ŷ below the predictor's first_horizon() are NaN.
  virtual double law(const Eigen::VectorXd& x, const Eigen::VectorXd& s) const = 0;
  // x(t+1) from x(t), s(t) and the applied u(t).
  virtual Eigen::VectorXd next(const Eigen::VectorXd& x, const Eigen::VectorXd& s, double u) const = 0;

  int delay() const noexcept { return delay_; }
  // Indices into s.
  static int setpoint_index(int i) noexcept { return i; }                // y*(t+i), i = 0 … d+1
  int prediction_index(int i) const noexcept { return delay_ + 2 + i; }  // ŷ(t+i|t), i = 0 … d
  int output_index() const noexcept { return 2 * delay_ + 3; }           // y(t)

  double do_compute(const ControlInput& in) override {
    return step(x_, s_, in.setpoint, [&](int i) { return in.prediction->at(i); }, in.y);
  }
  bool do_restart(const RandomStream&) override {
    x_.setZero();
    return true;
  }
  std::unique_ptr<ControllerLanes> do_lanes() const override { return std::make_unique<Lanes>(*this); }
  Linearity do_linearity() const override {
    if (std::isfinite(u_min_) || std::isfinite(u_max_))
      return Linearity::none("the output is limited to [u_min, u_max], the memory keeping the applied u (anti-windup)");
    const Eigen::Index S = x_.size(), m = s_.size();
    LinearRealization r;
    r.A = Eigen::MatrixXd::Zero(S, S);
    r.B = Eigen::MatrixXd::Zero(S, m);
    r.C = Eigen::MatrixXd::Zero(1, S);
    r.D = Eigen::MatrixXd::Zero(1, m);
    const Eigen::VectorXd no_x = Eigen::VectorXd::Zero(S), no_s = Eigen::VectorXd::Zero(m);
    for (Eigen::Index i = 0; i < S; ++i) {  // u = C x + D s, x⁺ = A x + B s
      const Eigen::VectorXd unit = Eigen::VectorXd::Unit(S, i);
      r.C(0, i) = law(unit, no_s);
      r.A.col(i) = next(unit, no_s, r.C(0, i));
    }
    for (Eigen::Index j = 0; j < m; ++j) {
      const Eigen::VectorXd unit = Eigen::VectorXd::Unit(m, j);
      r.D(0, j) = law(no_x, unit);
      r.B.col(j) = next(no_x, unit, r.D(0, j));
    }
    return Linearity::of(std::move(r));
  }

 private:
  // One sample on the memory x, s filled from the inputs (yhat(i) = ŷ(t+i|t)):
  // u(t), and x moved on to x(t+1).
  template <class PredictionAt>
  double step(Eigen::VectorXd& x, Eigen::VectorXd& s, std::span<const double> setpoint, PredictionAt yhat,
              double y) const {
    const int d = delay_;
    for (int i = 0; i <= d + 1; ++i) s(i) = setpoint[static_cast<std::size_t>(i)];
    for (int i = 0; i <= d; ++i) s(d + 2 + i) = yhat(i);
    s(2 * d + 3) = y;
    const double u = std::clamp(law(x, s), u_min_, u_max_);
    x = next(x, s, u);
    return u;
  }

  // Each lane's memory, stepped lane by lane (<delaylab/lanes.hpp>): the
  // laws are Eigen expressions of each plugin's on vectors of one run's
  // memory. The controller that made the lanes outlives them.
  class Lanes final : public ControllerLanes {
   public:
    explicit Lanes(const LinearLawController& c) : c_(c), s_(c.s_.size()) {
      for (auto& x : x_) x = Eigen::VectorXd::Zero(c.x_.size());
    }
    void restart(std::span<const RandomStream, lane_width>) override {
      for (auto& x : x_) x.setZero();
    }
    void compute(long, const double* y, std::span<const double> setpoint, const double* yhat, const double*,
                 double* u) override {
      for (std::size_t k = 0; k < lane_width; ++k)
        u[k] = c_.step(x_[k], s_, setpoint, [&](int i) { return yhat[static_cast<std::size_t>(i) * lane_width + k]; },
                       y[k]);
    }

   private:
    const LinearLawController& c_;
    std::array<Eigen::VectorXd, lane_width> x_;
    Eigen::VectorXd s_;
  };

  int delay_;
  double u_min_, u_max_;
  Eigen::VectorXd x_, s_;
};

// Polynomial helpers (coefficients of q⁰, q⁻¹, …).
inline std::vector<double> monic(const std::vector<double>& tail) {
  std::vector<double> p{1.0};
  p.insert(p.end(), tail.begin(), tail.end());
  return p;
}
inline std::vector<double> multiply(const std::vector<double>& p, const std::vector<double>& q) {
  std::vector<double> r(p.size() + q.size() - 1, 0.0);
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = 0; j < q.size(); ++j) r[i + j] += p[i] * q[j];
  return r;
}

}  // namespace delaylab::plugins
