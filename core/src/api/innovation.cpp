// Innovation-model transfer function G_F of the steady-state KFP (Eqs. 14-15).
#include <delaylab/innovation.hpp>
#include <delaylab/predictor_filters.hpp>  // polynomial_roots
#include <delaylab/spectrum.hpp>

#include <algorithm>
#include <cmath>
#include <string>

namespace delaylab {
namespace {

bool is_upper_hessenberg(const Eigen::MatrixXd& a) {
  for (Eigen::Index j = 0; j < a.cols(); ++j)
    for (Eigen::Index i = j + 2; i < a.rows(); ++i)
      if (a(i, j) != 0.0) return false;
  return true;
}

void trim(std::vector<double>& p) {
  double scale = 0.0;
  for (double c : p) scale = std::max(scale, std::abs(c));
  while (p.size() > 1 && std::abs(p.back()) <= 1e-12 * scale) p.pop_back();
}

std::complex<double> horner(const std::vector<double>& p, std::complex<double> x) {
  std::complex<double> acc = 0.0;
  for (auto it = p.rbegin(); it != p.rend(); ++it) acc = acc * x + *it;
  return acc;
}

}  // namespace

std::vector<double> characteristic_polynomial(const Eigen::MatrixXd& a) {
  const Eigen::Index n = a.rows();
  // The KFP's Φ̄ is already upper Hessenberg (unit subdiagonal); the MKFP's
  // is not, and an orthogonal reduction keeps the eigenvalues.
  const Eigen::MatrixXd h = is_upper_hessenberg(a) ? a : hessenberg_form(a);
  // p[k]: monic characteristic polynomial of the leading k×k block,
  // descending powers. La Budde:
  //   p_k = (λ − h_mm) p_{k−1} − Σ_{i<m} h_im (Π_{j=i+1..m} h_{j,j−1}) p_i,  m = k−1.
  std::vector<std::vector<double>> p(static_cast<std::size_t>(n + 1));
  p[0] = {1.0};
  for (Eigen::Index k = 1; k <= n; ++k) {
    const Eigen::Index m = k - 1;
    const auto& prev = p[static_cast<std::size_t>(k - 1)];
    std::vector<double> r(static_cast<std::size_t>(k + 1), 0.0);
    for (Eigen::Index j = 0; j < k; ++j) {
      r[static_cast<std::size_t>(j)] += prev[static_cast<std::size_t>(j)];
      r[static_cast<std::size_t>(j + 1)] -= h(m, m) * prev[static_cast<std::size_t>(j)];
    }
    double sub = 1.0;
    for (Eigen::Index i = m - 1; i >= 0; --i) {
      sub *= h(i + 1, i);
      const double c = h(i, m) * sub;
      if (c == 0.0) continue;
      const auto& pi = p[static_cast<std::size_t>(i)];
      for (Eigen::Index j = 0; j <= i; ++j) r[static_cast<std::size_t>(k - i + j)] -= c * pi[static_cast<std::size_t>(j)];
    }
    p[static_cast<std::size_t>(k)] = std::move(r);
  }
  return p[static_cast<std::size_t>(n)];
}

FilterTransferFunction innovation_filter(const StateSpace& ss, const Eigen::VectorXd& gain) {
  const Eigen::Index n = ss.phi.rows();
  if (n == 0 || ss.phi.cols() != n || ss.theta.size() != n || gain.size() != n)
    throw Error("innovation model: Φ must be square and Θ, L of the same size N = " + std::to_string(n));
  const Eigen::MatrixXd phi_bar = ss.phi - gain * (ss.theta * ss.phi);  // (I − LΘ)Φ
  FilterTransferFunction tf;
  tf.den = characteristic_polynomial(phi_bar);
  // Impulse response e_kᵀ Φ̄ʲ L, j = 0 … N−1, and num = den · impulse (mod q⁻ᴺ).
  const int k = ss.prediction_index(ss.d);
  std::vector<double> impulse(static_cast<std::size_t>(n));
  Eigen::VectorXd v = gain;
  for (Eigen::Index j = 0; j < n; ++j) {
    impulse[static_cast<std::size_t>(j)] = v(k);
    v = (phi_bar * v).eval();
  }
  tf.num.assign(static_cast<std::size_t>(n), 0.0);
  for (std::size_t j = 0; j < tf.num.size(); ++j)
    for (std::size_t i = 0; i <= j; ++i) tf.num[j] += tf.den[i] * impulse[j - i];
  trim(tf.num);
  trim(tf.den);
  tf.poles = polynomial_roots(tf.den);
  return tf;
}

FilterTransferFunction transfer_function(const Eigen::MatrixXd& a, const Eigen::VectorXd& b,
                                         const Eigen::RowVectorXd& c, double d) {
  FilterTransferFunction tf = transfer_function_coefficients(a, b, c, d);
  tf.poles = polynomial_roots(tf.den);
  return tf;
}

FilterTransferFunction transfer_function_coefficients(const Eigen::MatrixXd& a, const Eigen::VectorXd& b,
                                                      const Eigen::RowVectorXd& c, double d) {
  const Eigen::Index n = a.rows();
  if (a.cols() != n || b.size() != n || c.size() != n)
    throw Error("transfer function: A must be square and b, c of its size N = " + std::to_string(n));
  FilterTransferFunction tf;
  tf.den = n > 0 ? characteristic_polynomial(a) : std::vector<double>{1.0};
  std::vector<double> impulse(static_cast<std::size_t>(n + 1));
  impulse[0] = d;
  Eigen::VectorXd v = b;
  for (Eigen::Index j = 1; j <= n; ++j) {
    impulse[static_cast<std::size_t>(j)] = c.dot(v);
    v = (a * v).eval();
  }
  tf.num.assign(static_cast<std::size_t>(n + 1), 0.0);
  for (std::size_t j = 0; j < tf.num.size(); ++j)
    for (std::size_t i = 0; i <= j && i < tf.den.size(); ++i) tf.num[j] += tf.den[i] * impulse[j - i];
  trim(tf.num);
  trim(tf.den);
  return tf;
}

FilterTransferFunction innovation_filter(const StateSpace& ss, const KalmanNoise& noise) {
  return innovation_filter(ss, solve_filter_riccati(ss, noise).L);
}

FilterTransferFunction exponential_filter(double alpha) {
  if (!(alpha > 0.0 && alpha <= 1.0))
    throw ParamError("alpha", "the exponential filter constant α must be in (0, 1], got " + std::to_string(alpha));
  FilterTransferFunction tf;
  tf.num = {alpha};
  tf.den = {1.0, -(1.0 - alpha)};  // convention 8: y_f(t) = α y_e(t) + (1 − α) y_f(t−1)
  trim(tf.den);
  tf.poles = polynomial_roots(tf.den);
  return tf;
}

std::complex<double> FilterTransferFunction::evaluate(std::complex<double> q_inv) const {
  return horner(num, q_inv) / horner(den, q_inv);
}

std::complex<double> FilterTransferFunction::frequency_response(double omega) const {
  return evaluate(std::polar(1.0, -omega));
}

double FilterTransferFunction::dc_gain() const { return evaluate(1.0).real(); }

bool FilterTransferFunction::stable() const {
  return std::all_of(poles.begin(), poles.end(), [](std::complex<double> p) { return std::abs(p) < 1.0; });
}

std::vector<double> FilterTransferFunction::impulse_response(int count) const {
  std::vector<double> h(static_cast<std::size_t>(std::max(count, 0)), 0.0);
  for (std::size_t j = 0; j < h.size(); ++j) {
    double acc = j < num.size() ? num[j] : 0.0;
    for (std::size_t i = 1; i < den.size() && i <= j; ++i) acc -= den[i] * h[j - i];
    h[j] = acc / den[0];
  }
  return h;
}

}  // namespace delaylab
