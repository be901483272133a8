#include "exact.hpp"

#include "lyapunov.hpp"
#include "row_products.hpp"

#include <delaylab/spectrum.hpp>

#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <set>

namespace delaylab {

namespace {
using Out = ClosedLoop::Output;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// The states the noises reach: the loop, and the disturbances whose state
// receives a noise (an autonomous step or sine is deterministic).
std::vector<int> stochastic_states(const ClosedLoop& cl) {
  std::vector<int> keep;
  for (int i = 0; i < cl.loop_states; ++i) keep.push_back(i);
  for (const auto& b : cl.blocks)
    if (b.offset >= cl.loop_states && b.size > 0 && !cl.Bn.middleRows(b.offset, b.size).isZero(0.0))
      for (int i = 0; i < b.size; ++i) keep.push_back(b.offset + i);
  return keep;
}

Eigen::MatrixXd rows_cols(const Eigen::MatrixXd& m, const std::vector<int>& rows, const std::vector<int>& cols) {
  Eigen::MatrixXd out(rows.size(), cols.size());
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t j = 0; j < cols.size(); ++j) out(Eigen::Index(i), Eigen::Index(j)) = m(rows[i], cols[j]);
  return out;
}
Eigen::MatrixXd select_rows(const Eigen::MatrixXd& m, const std::vector<int>& rows) {
  Eigen::MatrixXd out(rows.size(), m.cols());
  for (std::size_t i = 0; i < rows.size(); ++i) out.row(Eigen::Index(i)) = m.row(rows[i]);
  return out;
}
Eigen::MatrixXd select_cols(const Eigen::MatrixXd& m, const std::vector<int>& cols) {
  Eigen::MatrixXd out(m.rows(), cols.size());
  for (std::size_t j = 0; j < cols.size(); ++j) out.col(Eigen::Index(j)) = m.col(cols[j]);
  return out;
}

// E|X| for X ~ N(m, s²)
double mean_abs_normal(double m, double var) {
  if (!(var > 0.0)) return std::fabs(m);
  const double s = std::sqrt(var);
  return s * std::sqrt(2.0 / std::numbers::pi) * std::exp(-m * m / (2.0 * var)) + m * std::erf(m / (s * std::sqrt(2.0)));
}

// The expected values of the Monte Carlo metrics over the experiment's window.
Metrics expected_metrics(const ClosedLoop& cl, const Experiment& e) {
  const MetricsWindow w = metrics_window(e);
  const long a = std::max<long>(0, w.start), b = std::min<long>(w.end, e.samples);
  Metrics m;
  if (b <= a) return m;
  const Eigen::MatrixXd mean = deterministic_response(cl, e);  // T × outputs

  // The noises' response: z(t) = Σ_{s<t} h_{t−1−s} n(s) + Dn n(t), h_k = C Aᵏ Bn.
  // h_k for k < b, row-major by k: h[(k·P + j)·M + i] for output j and noise i,
  // stopping once Aᵏ Bn is negligible (the rest stays zero).
  const int M = static_cast<int>(cl.Bn.cols()), P = ClosedLoop::output_count;
  std::vector<double> h;
  long K = 0;
  if (M > 0) {
    // row-major copies (row_products.hpp): N ≈ 15 and M ≈ 2
    const int N = cl.states();
    const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> A = cl.A, C = cl.C;
    std::vector<double> v(static_cast<std::size_t>(N) * M), next(v.size());  // Aᵏ Bn, row-major
    for (int r = 0; r < N; ++r)
      for (int i = 0; i < M; ++i) v[static_cast<std::size_t>(r) * M + i] = cl.Bn(r, i);
    // sizes relative to the largest entry of Bn: Σ x² itself overflows for a
    // noise of variance 1e308, and ∞ ≤ 1e-34·∞ ended the sum at its first term
    double total = 0.0, unit = 0.0;
    for (double x : v) unit = std::max(unit, std::fabs(x));
    h.reserve(static_cast<std::size_t>(std::min<long>(b, 4096)) * P * M);
    for (; K < b && unit > 0.0; ++K) {  // Bn = 0: no response to sum
      double size = 0.0;
      for (double x : v) size += (x / unit) * (x / unit);
      total += size;
      if (size <= 1e-34 * total) break;  // the rest is below rounding
      // h_k = C v and Aᵏ⁺¹ Bn = A v, column by column of v
      const std::size_t at = h.size();
      h.resize(at + static_cast<std::size_t>(P) * M, 0.0);
      std::fill(next.begin(), next.end(), 0.0);
      for (int i = 0; i < M; ++i) {
        accumulate_row_products(C.data(), P, N, v.data() + i, M, h.data() + at + i, M);
        accumulate_row_products(A.data(), N, N, v.data() + i, M, next.data() + i, M);
      }
      v.swap(next);
    }
  }
  auto hkj = [&](long k, int j) { return h.data() + (static_cast<std::size_t>(k) * P + j) * M; };

  // The random start's response z(t) = C Aᵗ X0 ζ (disturbances that start
  // stationary): g_t = C Aᵗ X0 for t < K0, row-major by t as h is, stopping
  // once Aᵗ X0 is negligible.
  const int M0 = static_cast<int>(cl.X0.cols());
  std::vector<double> g0;
  long K0 = 0;
  if (M0 > 0) {
    Eigen::MatrixXd v = cl.X0;
    double total = 0.0;
    for (; K0 < b; ++K0) {
      const double size = v.squaredNorm();
      total += size;
      if (size <= 1e-34 * total) break;
      const Eigen::MatrixXd g = cl.C * v;  // P × M0
      for (int o = 0; o < P; ++o)
        for (int i = 0; i < M0; ++i) g0.push_back(g(o, i));
      v = cl.A * v;
    }
  }
  // adds the random start to output j's per-sample variances, and returns
  // its part of var Σ_{t∈[lo, b)} z_t, |Σ_t g_t[j]|²
  auto add_random_start = [&](int j, long lo, std::vector<double>& var_t) {
    std::vector<double> window_sum(static_cast<std::size_t>(M0), 0.0);
    for (long t = 0; t < K0; ++t)
      for (int i = 0; i < M0; ++i) {
        const double g = g0[(static_cast<std::size_t>(t) * P + j) * M0 + i];
        var_t[static_cast<std::size_t>(t)] += g * g;
        if (t >= lo) window_sum[static_cast<std::size_t>(i)] += g;
      }
    double s = 0.0;
    for (double w : window_sum) s += w * w;
    return s;
  };

  // For each metric's output j over its window [lo, b): the expected
  // windowed variance, and the per-sample variances var z_t (t < b). The five
  // are computed side by side, each sum in its own order as before: a
  // compensated addition waits on the one before it, and five independent
  // chains of them run in the time of one.
  constexpr int Q = 5;
  const std::array<int, Q> output_of = {Out::e, Out::e_true, Out::u, Out::du, Out::pred};
  const std::array<long, Q> lo_of = {a, a, a, std::max<long>(a, 1), a + w.delay};
  struct Moments {
    double expected_variance = nan;
    std::vector<double> var_t;
  };
  std::array<Moments, Q> mo;
  std::array<double, Q> s2_start{}, dn{};
  long first = b;  // the earliest window start
  for (int q = 0; q < Q; ++q) {
    const int j = output_of[q];
    const long lo = lo_of[q];
    std::vector<double>& var_t = mo[q].var_t;
    var_t.assign(static_cast<std::size_t>(b), 0.0);
    if (lo >= b) continue;
    first = std::min(first, lo);
    const double dn2 = M > 0 ? cl.Dn.row(j).squaredNorm() : 0.0;
    double acc = 0.0;  // Σ_{k<t} |h_k[j]|²
    for (long t = 0; t < b; ++t) {
      var_t[static_cast<std::size_t>(t)] = acc + dn2;
      if (t < K)
        for (int i = 0; i < M; ++i) acc += hkj(t, j)[i] * hkj(t, j)[i];
    }
    s2_start[q] = M0 > 0 ? add_random_start(j, lo, var_t) : 0.0;
    dn[q] = static_cast<double>(b - lo);
  }
  // Each sum compensated, the mean's part in two passes (m̄ first, then
  // Σ(m_t − m̄)²): a persistent mean (a set point, a load) cancelled the
  // one-pass Σm²/n − m̄² down to 4e-7 relative at 10^6 samples (issue 23
  // §4). The noises' parts are divided by n as they are summed, so that
  // only a variance past the largest double overflows.
  std::array<CompensatedSum, Q> s1, m1, deviation, m2, s2;  // Σ var z_t / n, Σ m_t, Σ (m_t − m̄), Σ (m_t − m̄)², var z̄
  for (long t = first; t < b; ++t)
#pragma GCC unroll 5  // the sums in registers, not in memory
    for (int q = 0; q < Q; ++q)
      if (t >= lo_of[q]) {
        s1[q].add(mo[q].var_t[static_cast<std::size_t>(t)] / dn[q]);
        m1[q].add(mean(t, output_of[q]));
      }
  std::array<double, Q> mbar{};
  for (int q = 0; q < Q; ++q) mbar[q] = m1[q].total() / dn[q];
  for (long t = first; t < b; ++t)
#pragma GCC unroll 5  // the sums in registers, not in memory
    for (int q = 0; q < Q; ++q)
      if (t >= lo_of[q]) {
        const double c = mean(t, output_of[q]) - mbar[q];
        deviation[q].add(c);
        m2[q].add(c * c);
      }
  // var z̄ = var(Σ_{t∈W} z_t) / n² = Σ_s |g_s / n|², g_s = H_{b−1−s} − H_{max(lo−1−s, 0)} + [s ≥ lo] Dn
  for (int q = 0; q < Q; ++q)
    s2[q].add(s2_start[q] / (dn[q] * dn[q]));  // the random start's part of var Σ z_t (its covariance, propagated)
  if (M > 0) {
    // one output at a time, so that one H is held: (b + 1) × M doubles, 16 MB at 10^6 samples
    std::vector<double> H;  // prefix sums H_m = Σ_{k<m} h_k of the output, (b + 1) × M
    for (int q = 0; q < Q; ++q) {
      const int j = output_of[q];
      const long lo = lo_of[q];
      if (lo >= b) continue;
      H.assign(static_cast<std::size_t>(b + 1) * M, 0.0);
      for (int i = 0; i < M; ++i) {  // the running sum in a register, not read back from H
        double running = 0.0;
        for (long k = 0; k < b; ++k) {
          running += k < K ? hkj(k, j)[i] : 0.0;
          H[static_cast<std::size_t>(k + 1) * M + i] = running;
        }
      }
      for (long s = 0; s < b; ++s) {
        const double* hi = &H[static_cast<std::size_t>(b - 1 - s) * M];
        const double* lo_h = &H[static_cast<std::size_t>(std::max<long>(lo - 1 - s, 0)) * M];
        for (int i = 0; i < M; ++i) {
          const double g = (hi[i] - lo_h[i] + (s >= lo ? cl.Dn(j, i) : 0.0)) / dn[q];
          s2[q].add(g * g);
        }
      }
    }
  }
  for (int q = 0; q < Q; ++q) {
    if (lo_of[q] >= b) continue;
    const double n = dn[q], dev = deviation[q].total();
    const double v = (m2[q].total() - dev * (dev / n)) / n + s1[q].total() - s2[q].total();
    // a sum that overflowed is a variance past the largest double: +∞, not
    // the 0 that max(0, ∞ − ∞) made (issue 24 §5)
    mo[q].expected_variance = std::isfinite(v) ? std::max(0.0, v) : std::numeric_limits<double>::infinity();
  }
  m["var_e"] = mo[0].expected_variance;
  m["var_e_true"] = mo[1].expected_variance;
  m["var_u"] = mo[2].expected_variance;
  m["var_du"] = mo[3].expected_variance;
  m["var_pred"] = mo[4].expected_variance;
  CompensatedSum iae, ise;
  for (long t = a; t < b; ++t) {
    const double mt = mean(t, Out::e), vt = mo[0].var_t[static_cast<std::size_t>(t)];
    iae.add(mean_abs_normal(mt, vt));
    ise.add(mt * mt + vt);
  }
  m["iae"] = iae.total();  // +∞ when it overflows: its terms are not negative
  m["ise"] = ise.total();
  const long n_off = std::min<long>(w.offset_samples, b - a);
  CompensatedSum off;
  for (long t = b - n_off; t < b; ++t) off.add(mean(t, Out::e) / static_cast<double>(n_off));
  m["offset"] = off.total();
  if (a + w.delay < b) {
    CompensatedSum mp_sum;
    const double count = static_cast<double>(b - a - w.delay);
    for (long t = a + w.delay; t < b; ++t) mp_sum.add(mean(t, Out::pred) / count);
    m["mean_pred"] = mp_sum.total();
  }
  return m;
}
}  // namespace

namespace {
// The real invariant subspace of `a` for its eigenvalue λ (a basis, not
// orthonormalized): the null space of a − λI, from the right singular
// vectors of its real form ([[a − Re λ, Im λ], [−Im λ, a − Re λ]] for a
// complex λ, whose null vectors [x; y] give the real pair x, y). At least
// one vector (two for a complex λ), and every other one whose singular
// value is at rounding (a mode of geometric multiplicity > 1).
Eigen::MatrixXd invariant_subspace(const Eigen::MatrixXd& a, std::complex<double> lambda) {
  const Eigen::Index n = a.rows();
  const bool real = lambda.imag() == 0.0;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(shifted_real_form(a, lambda), Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();
  const double rounding = 64.0 * static_cast<double>(n) * std::numeric_limits<double>::epsilon() * std::max(1.0, a.norm());
  Eigen::Index k = real ? 1 : 2;
  while (k < sv.size() && sv(sv.size() - 1 - k) <= rounding) ++k;
  const Eigen::MatrixXd null = svd.matrixV().rightCols(k);
  if (real) return null;
  Eigen::MatrixXd pairs(n, 2 * k);
  pairs << null.topRows(n), null.bottomRows(n);
  return pairs;
}

// Where a noise-driven load is not stationary (a random walk), output by
// output, with per-mode PBH tests: each mode λ of (As, Bs) on or outside the
// unit circle has an invariant subspace Q (As Q = Q Λ); output i sees it when
// ‖Cᵢ Q‖ > 1e-8 ‖Cᵢ‖ ‖Q‖, and has no stationary variance then. An output
// that sees none of them has the variance of the system deflated of them:
// with W an orthonormal complement of their span, Wᵀ As Q = 0, so
// b = Wᵀ x runs on its own, b(t+1) = Wᵀ As W b + Wᵀ Bs n, and zᵢ = Cᵢ W b.
// A loop with integral action keeps e, Δu and the prediction error
// stationary under a random walk (the walk's eigenvector gives e(∞) = 0),
// while u follows the walk.
void stationary_outputs(ExactAnalysis& out, const Eigen::MatrixXd& As, const Eigen::MatrixXd& Bs,
                        const Eigen::MatrixXd& Cs, const Eigen::MatrixXd& Dn) {
  // the origin of a mode: the exogenous block with that pole, or the loop
  auto origin = [&](std::complex<double> l) -> std::string {
    for (const auto& x : out.exogenous)
      for (const auto& p : x.poles)
        if (std::abs(p - l) <= 1e-6 * std::max(1.0, std::abs(l))) return x.origin;
    return "the loop";
  };
  auto written = [](std::complex<double> l) {
    char b[64];
    if (l.imag() == 0.0) std::snprintf(b, sizeof b, "%.6g", l.real());
    else std::snprintf(b, sizeof b, "%.6g%+.6gj", l.real(), l.imag());
    return std::string(b);
  };
  // the modes on or outside the circle, one of each conjugate pair, with
  // their invariant subspaces (a marginal mode taken on the circle, where it is)
  struct Mode {
    std::complex<double> lambda;
    Eigen::MatrixXd subspace;
  };
  std::vector<Mode> modes;
  for (const auto& l : eigenvalues(As)) {
    const ModeSide side = mode_side(As, l);
    if (side == ModeSide::inside || l.imag() < 0.0) continue;
    const std::complex<double> at = side == ModeSide::marginal ? l / std::abs(l) : l;
    bool known = false;
    for (const auto& m : modes) known = known || std::abs(m.lambda - at) <= 1e-9;
    if (!known) modes.push_back({at, invariant_subspace(As, std::complex<double>(at.real(), std::fabs(at.imag()) < 1e-14 ? 0.0 : at.imag()))});
  }
  Eigen::MatrixXd unseen_span(As.rows(), 0);
  for (const auto& m : modes) {
    Eigen::MatrixXd wider(As.rows(), unseen_span.cols() + m.subspace.cols());
    wider << unseen_span, m.subspace;
    unseen_span = std::move(wider);
  }
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(unseen_span);
  const Eigen::Index k = unseen_span.cols(), N = As.rows();
  const Eigen::MatrixXd full = qr.householderQ();
  const Eigen::MatrixXd Q = full.leftCols(k), W = full.rightCols(N - k);
  // the deflation is exact to rounding only where the span is invariant
  const bool invariant = k < N && (As * Q - Q * (Q.transpose() * As * Q)).norm() <= 1e-8 * std::max(1.0, As.norm());
  const Eigen::MatrixXd Aw = W.transpose() * As * W, Bw = W.transpose() * Bs;
  std::optional<Eigen::MatrixXd> Pw;
  std::string no_lyapunov;
  const std::vector<std::string>& names = ClosedLoop::output_names();
  std::string why;
  for (int i = 0; i < ClosedLoop::output_count; ++i) {
    if (i == Out::y_sp) continue;
    const Eigen::RowVectorXd ci = Cs.row(i);
    std::string reason;
    for (const auto& m : modes)
      if ((ci * m.subspace).norm() > 1e-8 * std::max(1e-300, ci.norm() * m.subspace.norm())) {
        reason = names[static_cast<std::size_t>(i)] + " sees the mode " + written(m.lambda) + " of " + origin(m.lambda) +
                 " (" + (std::abs(m.lambda) > 1.0 ? "outside" : "on") + " the unit circle)";
        break;
      }
    if (reason.empty() && !invariant)
      reason = names[static_cast<std::size_t>(i)] + ": the modes on the unit circle could not be separated from the rest to rounding";
    if (reason.empty() && !Pw && no_lyapunov.empty()) try {
        Pw = solve_discrete_lyapunov(Aw, Bw * Bw.transpose());
      } catch (const Error&) {
        no_lyapunov = "the sum that is its variance does not converge in double precision";
      }
    if (reason.empty() && !Pw) reason = names[static_cast<std::size_t>(i)] + ": " + no_lyapunov;
    double& variance = out.variance[static_cast<std::size_t>(i)];
    if (reason.empty()) {
      const Eigen::RowVectorXd cw = ci * W;
      variance = cw.dot(*Pw * cw.transpose()) + Dn.row(i).squaredNorm();
    } else {
      variance = nan;
      if (i == Out::e || i == Out::e_true || i == Out::u || i == Out::du || i == Out::pred)
        why += (why.empty() ? "" : "; ") + reason;
    }
  }
  out.variance[Out::y_sp] = 0.0;
  out.not_stationary = why;
}

// The stationary variances, offsets, margins and expected metrics of a loop
// whose outputs are stable (`cl`: the whole loop, or the part its outputs see).
void analyze_stable(ExactAnalysis& out, const ClosedLoop& cl, const Composition& comp, const Experiment& e,
                    ExactDepth depth) {
  const int Nl = cl.loop_states;
  const Eigen::MatrixXd Al = cl.loop_matrix();
  // stationary variances of the noises' response
  const std::vector<int> keep = stochastic_states(cl);
  const Eigen::MatrixXd As = rows_cols(cl.A, keep, keep);
  const Eigen::MatrixXd Bs = select_rows(cl.Bn, keep);
  const Eigen::MatrixXd Cs = select_cols(cl.C, keep);
  // the noise-driven disturbances' own modes (the loop's are known stable)
  bool loads_stationary = true;
  if (static_cast<int>(keep.size()) > Nl) {
    const Eigen::MatrixXd Ad = rows_cols(cl.A, std::vector<int>(keep.begin() + Nl, keep.end()),
                                         std::vector<int>(keep.begin() + Nl, keep.end()));
    loads_stationary = asymptotically_stable(Ad, eigenvalues(Ad));
  }
  if (!loads_stationary) {
    stationary_outputs(out, As, Bs, Cs, cl.Dn);
  } else {
    try {
      const Eigen::MatrixXd P = solve_discrete_lyapunov(As, Bs * Bs.transpose());
      const Eigen::MatrixXd cov = Cs * P * Cs.transpose() + cl.Dn * cl.Dn.transpose();
      for (int i = 0; i < ClosedLoop::output_count; ++i) out.variance[static_cast<std::size_t>(i)] = cov(i, i);
      out.variance[Out::y_sp] = 0.0;
    } catch (const Error&) {
      // the poles put the loop inside the unit circle by no more than rounding
      // (a filter constant of 1e-320, say): the sum that is the variance does
      // not converge in double precision, and no variance is a number
      out.not_stationary = "the loop is stable only to rounding (spectral radius " +
                           std::to_string(out.spectral_radius) +
                           " within rounding of 1): its stationary variances do not converge";
    }
  }

  // offsets: the loop's steady state under a unit step of y* and of ξ
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(Eigen::MatrixXd::Identity(Nl, Nl) - Al);
  const Eigen::VectorXd r1 = Eigen::VectorXd::Ones(cl.delay + 2);
  const Eigen::VectorXd xs = lu.solve(cl.Br.topRows(Nl) * r1);
  out.offset_setpoint = cl.C.row(Out::e).head(Nl).dot(xs) + cl.Dr.row(Out::e).dot(r1);
  const Eigen::VectorXd xl = lu.solve(cl.Bxi.head(Nl));
  out.offset_load = cl.C.row(Out::e).head(Nl).dot(xl) + cl.Dxi(Out::e);

  // ISE of the same responses from rest: e(t) − e(∞) = −c Alᵗ x_s, so
  // Σ_{t≥0} (e(t) − e(∞))² = x_sᵀ W x_s with W = Alᵀ W Al + cᵀ c; with an
  // offset (|e(∞)| beyond rounding) the sum is infinite
  try {
    const Eigen::RowVectorXd ce = cl.C.row(Out::e).head(Nl);
    const Eigen::MatrixXd gramian = solve_discrete_lyapunov(Al.transpose(), ce.transpose() * ce);
    auto ise = [&](const Eigen::VectorXd& xs, double offset) {
      const double scale = std::max(1.0, xs.cwiseAbs().maxCoeff());
      if (!(std::fabs(offset) <= 1e-9 * scale)) return std::numeric_limits<double>::infinity();
      return std::max(0.0, xs.dot(gramian * xs));
    };
    out.ise_setpoint = ise(xs, out.offset_setpoint);
    out.ise_load = ise(xl, out.offset_load);
  } catch (const Error&) {
    // stable only to rounding: the sum does not converge in double precision; no value
  }

  if (out.stable) try {
      out.margins = loop_margins(*comp.open);
    } catch (const Error& ex) {
      out.margins_note = ex.what();
    }
  if (depth == ExactDepth::expected) out.expected = expected_metrics(cl, e);
}
}  // namespace

ExactAnalysis analyze_exactly(const Experiment& e, ExactDepth depth) {
  ExactAnalysis out;
  Composition comp = compose_closed_loop(e);
  out.not_linear = comp.not_linear;
  out.sample_time_s = e.sample_time_s;
  if (!comp.loop) return out;
  const ClosedLoop& cl = out.loop.emplace(std::move(*comp.loop));
  out.noise_driven = !cl.Bn.isZero(0.0);

  // poles and stability of the loop
  const Eigen::MatrixXd Al = cl.loop_matrix();
  out.poles = eigenvalues(Al);
  out.spectral_radius = spectral_radius(out.poles);
  out.stable = asymptotically_stable(Al, out.poles);
  if (!out.stable && (out.observed = observed_part(cl))) {
    const Eigen::MatrixXd Ao = out.observed->loop_matrix();
    const std::vector<std::complex<double>> seen = eigenvalues(Ao);
    out.observed_spectral_radius = spectral_radius(seen);
    out.outputs_bounded = asymptotically_stable(Ao, seen);
  }
  // the disturbances' own modes, block by block
  for (const auto& b : cl.blocks) {
    if (b.offset < cl.loop_states || b.size == 0) continue;
    const Eigen::MatrixXd Ab = cl.A.block(b.offset, b.offset, b.size, b.size);
    ExactAnalysis::ExogenousModes x{b.name, eigenvalues(Ab), ModeSide::inside};
    for (const auto& l : x.poles) x.side = std::max(x.side, mode_side(Ab, l));
    out.exogenous.push_back(std::move(x));
  }
  if (depth == ExactDepth::stability) return out;
  if (!out.stable) {
    out.margins_note = "margins are given for a stable loop";
    if (!out.outputs_bounded) {
      out.not_stationary = "the loop is unstable (spectral radius " + std::to_string(out.spectral_radius) +
                           ": a pole its outputs see is on or outside the unit circle)";
      return out;
    }
  }
  // from here on, the loop as its outputs see it
  const ClosedLoop& seen = out.outputs_bounded ? *out.observed : cl;
  analyze_stable(out, seen, comp, e, depth);
  return out;
}

const std::vector<std::string>& metrics_with_expected_value() {
  static const std::vector<std::string> names = {"var_e",  "var_e_true", "iae",      "ise",      "offset",
                                                 "var_u",  "var_du",     "var_pred", "mean_pred"};
  return names;
}

const std::vector<std::string>& exact_metric_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n = {"exact_stable",          "exact_spectral_radius", "exact_var_e",
                                  "exact_var_e_true",      "exact_var_u",           "exact_var_du",
                                  "exact_var_pred",        "exact_offset_setpoint", "exact_offset_load",
                                  "exact_gain_margin",     "exact_phase_margin",    "exact_delay_margin",
                                  "exact_delay_margin_samples", "exact_delay_margin_s",
                                  "exact_gain_margin_lower", "exact_ms",              "exact_ms_omega",
                                  "exact_mt",              "exact_mt_omega",        "exact_ise_setpoint",
                                  "exact_ise_load"};
    for (const auto& m : metrics_with_expected_value()) n.push_back("expected_" + m);
    return n;
  }();
  return names;
}

std::vector<double> exact_metric_values(const ExactAnalysis& a) {
  std::vector<double> v;
  if (!a.linear()) return std::vector<double>(exact_metric_names().size(), nan);
  const bool m = a.stable && a.margins_note.empty();
  v = {a.stable ? 1.0 : 0.0,
       a.spectral_radius,
       a.variance[Out::e],
       a.variance[Out::e_true],
       a.variance[Out::u],
       a.variance[Out::du],
       a.variance[Out::pred],
       a.offset_setpoint,
       a.offset_load,
       m ? a.margins.gain_margin : nan,
       m ? a.margins.phase_margin_deg : nan,
       m ? a.margins.delay_margin : nan,
       m ? a.margins.delay_margin_samples : nan,
       m && a.sample_time_s > 0.0 ? a.margins.delay_margin * a.sample_time_s : nan,
       m ? a.margins.gain_margin_lower : nan,
       m ? a.margins.ms : nan,
       m ? a.margins.ms_omega : nan,
       m ? a.margins.mt : nan,
       m ? a.margins.mt_omega : nan,
       a.ise_setpoint,
       a.ise_load};
  for (const auto& m : metrics_with_expected_value()) v.push_back(a.expected ? a.expected->at(m) : nan);
  return v;
}

}  // namespace delaylab
