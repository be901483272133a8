// The W1 workload of issue 29, hand-fused: the Fig. 4 grid
// (experiments/walgama1989/fig04-variance-pi.toml: 13 cells of the
// time-varying KFP, 13 of the steady-state KFP over Rw/Rv, 7 of the Smith
// predictor over α, each under the same PI on the paper's first-order plant)
// at 50 replicates of 2000 samples, written as one loop per predictor with
// nothing general left, and the metrics summed on the fly: the yardstick of
// the engine's grid (bench_w1) and of a whole `delaylab run` (w1_fused).
//
// It draws the plant's two normals per sample from the same substream as the
// arx plugin (measurement noise, then process noise), so its runs are the
// engine's up to rounding (running sums here where its metrics take two passes).
// It records nothing: each run adds its var_e, var_e_true, var_u, var_du and
// var_pred (one pass of running sums over the window t ≥ 100, as one writes
// them by hand) to its cell's totals.
#pragma once

#include <delaylab/kalman.hpp>
#include <delaylab/model.hpp>
#include <delaylab/rng.hpp>

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace delaylab::w1 {

inline constexpr int d = 3, N = 4;  // n = 1, d = 3: four states
inline constexpr long samples = 2000, window_start = 100, replicates = 50;
inline constexpr std::uint64_t seed = 4;
inline constexpr double a1 = -0.9321, b1 = -0.1717, process_var = 0.001, measurement_var = 0.1;
inline constexpr double kp = -1.36, ti = 14.2;

inline ArxModel model() { return ArxModel{{a1}, {b1}, d, 0.9329, 0.0}; }

enum class Kind { kfp_time_varying, kfp_steady_state, smith };
struct Cell {
  Kind kind;
  double knob;  // Rw/Rv, or α
};

// The cells in the experiment file's order.
inline std::vector<Cell> cells() {
  const std::vector<double> ratios = {1e-4, 3.1622776601683795e-4, 1e-3, 3.1622776601683795e-3, 1e-2,
                                      3.1622776601683795e-2, 1e-1, 3.1622776601683795e-1, 1.0,
                                      3.1622776601683795, 10.0, 31.622776601683793, 100.0};
  std::vector<Cell> out;
  for (double r : ratios) out.push_back({Kind::kfp_time_varying, r});
  for (double r : ratios) out.push_back({Kind::kfp_steady_state, r});
  for (double alpha : {1.0, 0.8, 0.6, 0.4, 0.2, 0.1, 0.05}) out.push_back({Kind::smith, alpha});
  return out;
}

// Running sums of one series over the window: Σx and Σx².
struct Sums {
  double sum = 0, squares = 0;
  void add(double x) noexcept { sum += x, squares += x * x; }
  double variance(long n) const noexcept {
    const double mean = sum / double(n);
    return squares / double(n) - mean * mean;
  }
};

struct RunMetrics {
  double var_e, var_e_true, var_u, var_du, var_pred;
};

// The plant (arx: y_true(t) = s1(t), s shifted one place a sample, s1 −= a1 y_true,
// s_N += b1 u + γ w) and the PI on ŷ(t+d|t); `predict(y, yhat)` and `advance(u)` are the predictor.
template <class Predictor>
RunMetrics run(std::uint64_t key, Predictor& predictor, const double* setpoint, double gamma) {
  RandomStream rng = RandomStream(key).substream(0);
  const double sw = std::sqrt(process_var), sv = std::sqrt(measurement_var), inv_ti = 1.0 / ti;
  double s[N] = {};
  double integral = 0, u_prev = 0;
  double yhat_ring[d + 1] = {};  // ŷ(t+d|t) of the last d + 1 samples, for var_pred
  Sums e, et, uu, du, pred;
  for (long t = 0; t < samples; ++t) {
    const double y_true = s[0];
    const double y = y_true + sv * rng.normal();
    if (!std::isfinite(y)) break;
    const double yhat = predictor.predict(y);
    const double err = setpoint[t] - yhat;
    const double next = integral + err;
    const double u = kp * (err + next * inv_ti);  // a product, not the plugin's division: the loop waits on u
    integral = next;
    predictor.advance(u);
    const double w = sw * rng.normal();
    for (int k = 0; k + 1 < N; ++k) s[k] = s[k + 1];
    s[N - 1] = 0.0;
    s[0] -= a1 * y_true;
    s[N - 1] += b1 * u + gamma * w;
    if (t >= window_start) {
      e.add(y - setpoint[t]);
      et.add(y_true - setpoint[t]);
      uu.add(u);
      du.add(u - u_prev);
      if (t - d >= window_start) pred.add(y - yhat_ring[(t - d) % (d + 1)]);
    }
    yhat_ring[t % (d + 1)] = yhat;
    u_prev = u;
  }
  const long n = samples - window_start;
  return {e.variance(n), et.variance(n), uu.variance(n), du.variance(n), pred.variance(n - d)};
}

// The Smith predictor with its exponential filter on the model error: the
// model's undelayed output x_p(t+1) = −a1 x_p(t) + b1 u(t) and its last d
// values, ŷ(t+d|t) = x_p(t) + y_f(t), y_e(t) = y(t) − x_p(t − d).
struct Smith {
  double alpha, y_f = 0, x_p = 0;
  double past[d] = {};  // x_p(t−1 … t−d), a ring
  int head = 0;         // where x_p(t − d) is
  double predict(double y) noexcept {
    const double y_e = y - past[head];
    y_f = alpha == 1.0 ? y_e : alpha * y_e + (1.0 - alpha) * y_f;
    return x_p + y_f;
  }
  void advance(double u) noexcept {
    past[head] = x_p;
    head = head + 1 < d ? head + 1 : 0;
    x_p = -a1 * x_p + b1 * u;
  }
};

// The Kalman filter predictor on the paper's augmented state (Eq. 7, n = 1):
// x0 the process state, x1 … x3 its delay chain, Θ = e3, Γ = e0, Λ = b1 e0,
// so Φ = [−a1 e0ᵀ; shift]. Eqs. 8-12 written out for that Φ (what the engine's
// structured filter does in general): L = M e3 / (M33 + Rv),
// x̂ = x̄ + L (y − x̄3), P = M − L (M e3)ᵀ, x̄⁺ = Φx̂ + Λu, M⁺ = Φ P Φᵀ + Rw e0e0ᵀ.
// The steady-state filter keeps the gain of the Riccati equation (kalman.hpp).
struct Kalman {
  double m[N][N] = {}, gain[N] = {}, x_bar[N] = {}, x_hat[N] = {};
  double rv = 1.0, rw;
  bool time_varying;
  Kalman(bool tv, double ratio) : rw(ratio * rv), time_varying(tv) {
    const StateSpace ss = augmented_state_space(model());
    if (ss.prediction_index(0) != N - 1 || ss.prediction_index(d) != 0)
      throw Error("w1_fused: the augmented state is not the layout this loop is written for");
    for (int k = 0; k < N; ++k) m[k][k] = 1.0;  // M(0) = I
    if (!tv) {
      const Eigen::VectorXd l = solve_filter_riccati(ss, KalmanNoise{rw, rv}).L;
      for (int k = 0; k < N; ++k) gain[k] = l(k);
    }
  }
  double predict(double y) noexcept {
    if (time_varying) {
      const double inv = 1.0 / (m[N - 1][N - 1] + rv);
      double col[N];
      for (int k = 0; k < N; ++k) col[k] = m[k][N - 1], gain[k] = col[k] * inv;  // (8)
      double p[N][N];
      for (int i = 0; i < N; ++i)
        for (int j = 0; j <= i; ++j) p[i][j] = m[i][j] - gain[i] * col[j];  // (10), lower half
      const double a = -a1;
      m[0][0] = a * a * p[0][0] + rw;  // (12)
      for (int i = 1; i < N; ++i) {
        m[i][0] = m[0][i] = a * p[i - 1][0];
        for (int j = 1; j <= i; ++j) m[i][j] = m[j][i] = p[i - 1][j - 1];
      }
    }
    const double innovation = y - x_bar[N - 1];
    for (int k = 0; k < N; ++k) x_hat[k] = x_bar[k] + gain[k] * innovation;  // (9)
    return x_hat[0];  // ŷ(t+d|t): the process state
  }
  void advance(double u) noexcept {  // (11)
    for (int k = N - 1; k > 0; --k) x_bar[k] = x_hat[k - 1];
    x_bar[0] = -a1 * x_hat[0] + b1 * u;
  }
};

// The plant's noise gain on x_N (Γ of the plant, with Γ1 = ones).
inline double plant_noise_gain() { return augmented_state_space(model()).gamma(0); }

// Every cell and replicate; per cell, the mean of each metric over its runs.
inline std::vector<RunMetrics> run_all() {
  const std::vector<Cell> grid = cells();
  std::vector<double> setpoint(samples);
  for (long t = 0; t < samples; ++t) setpoint[std::size_t(t)] = t >= 10 ? 1.0 : 0.0;
  const double gamma = plant_noise_gain();
  std::vector<RunMetrics> means(grid.size(), RunMetrics{0, 0, 0, 0, 0});
  for (std::size_t c = 0; c < grid.size(); ++c) {
    for (long rep = 0; rep < replicates; ++rep) {
      const std::uint64_t key = RandomStream::derive_key(seed, {std::uint64_t(rep)});  // common random numbers
      RunMetrics r;
      if (grid[c].kind == Kind::smith) {
        Smith p{grid[c].knob};
        r = run(key, p, setpoint.data(), gamma);
      } else {
        Kalman p(grid[c].kind == Kind::kfp_time_varying, grid[c].knob);
        r = run(key, p, setpoint.data(), gamma);
      }
      RunMetrics& m = means[c];
      m.var_e += r.var_e / replicates, m.var_e_true += r.var_e_true / replicates, m.var_u += r.var_u / replicates;
      m.var_du += r.var_du / replicates, m.var_pred += r.var_pred / replicates;
    }
  }
  return means;
}

}  // namespace delaylab::w1
