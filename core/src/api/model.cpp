#include <delaylab/errors.hpp>
#include <delaylab/model.hpp>

#include <cmath>
#include <limits>
#include <numeric>
#include <string>

namespace delaylab {

std::vector<double> ArxModel::b_padded() const {
  std::vector<double> out(a.size(), 0.0);
  for (std::size_t i = 0; i < b.size() && i < out.size(); ++i) out[i] = b[i];
  return out;
}

double ArxModel::static_gain() const {
  const double a1 = 1.0 + std::accumulate(a.begin(), a.end(), 0.0);
  const double b1 = std::accumulate(b.begin(), b.end(), 0.0);
  if (a1 == 0.0) return std::numeric_limits<double>::infinity();
  return b1 / a1;
}

ArxModel ArxModel::with_gain_factor(double factor) const {
  ArxModel m = *this;
  for (double& bi : m.b) bi *= factor;
  return m;
}

void ArxModel::validate() const {
  if (a.empty()) throw ParamError("a", "A(q⁻¹) needs at least one coefficient a1 (order n ≥ 1)");
  if (b.empty()) throw ParamError("b", "B'(q⁻¹) needs at least one coefficient b1");
  if (b.size() > a.size())
    throw ParamError("b", "B'(q⁻¹) has " + std::to_string(b.size()) + " coefficients but the order n = " +
                              std::to_string(a.size()) + " (from a) allows at most n");
  if (delay < 0) throw ParamError("delay", "the delay d must be ≥ 0 samples");
  for (double v : a)
    if (!std::isfinite(v)) throw ParamError("a", "coefficients must be finite");
  for (double v : b)
    if (!std::isfinite(v)) throw ParamError("b", "coefficients must be finite");
}

namespace {
Eigen::VectorXd gamma_or_ones(const Eigen::VectorXd& gamma1, int n) {
  if (gamma1.size() == 0) return Eigen::VectorXd::Ones(n);
  if (gamma1.size() != n)
    throw ParamError("gamma1", "Γ1 has " + std::to_string(gamma1.size()) + " elements; the model order is n = " +
                                   std::to_string(n));
  return gamma1;
}

// Fills Φ, Λ, Γ, Θ of Eqs. 6-7 into the block starting at `off`.
void fill_augmented(const ArxModel& m, int off, StateSpace& ss) {
  const int n = m.order(), d = m.delay;
  const std::vector<double> b = m.b_padded();
  for (int r = 1; r < n; ++r) ss.phi(off + r, off + r - 1) = 1.0;        // Φ1 subdiagonal
  for (int r = 0; r < n; ++r) ss.phi(off + r, off + n - 1) = -m.a[n - 1 - r];  // [−an … −a1]ᵀ
  for (int r = 0; r < n; ++r) ss.lambda(off + r) = b[n - 1 - r];         // Λ1 = [bn … b1]ᵀ
  if (d > 0) ss.phi(off + n, off + n - 1) = 1.0;                          // Φx: x_{n+1}(t+1) = x_n(t)
  for (int r = 1; r < d; ++r) ss.phi(off + n + r, off + n + r - 1) = 1.0;  // Φ2 shift
  ss.theta(off + n + d - 1) = 1.0;                                        // Θ picks x_{n+d}
}
}  // namespace

StateSpace augmented_state_space(const ArxModel& model, const Eigen::VectorXd& gamma1) {
  model.validate();
  const int n = model.order(), d = model.delay, N = n + d;
  const Eigen::VectorXd g1 = gamma_or_ones(gamma1, n);
  StateSpace ss{Eigen::MatrixXd::Zero(N, N), Eigen::VectorXd::Zero(N), Eigen::VectorXd::Zero(N),
                Eigen::RowVectorXd::Zero(N), n, d, 0};
  fill_augmented(model, 0, ss);
  ss.gamma.head(n) = g1;  // Γ = [Γ1; 0]
  return ss;
}

StateSpace disturbance_augmented_state_space(const ArxModel& model, const Eigen::VectorXd& gamma1) {
  model.validate();
  const int n = model.order(), d = model.delay, N = 1 + n + d;
  const Eigen::VectorXd g1 = gamma_or_ones(gamma1, n);
  StateSpace ss{Eigen::MatrixXd::Zero(N, N), Eigen::VectorXd::Zero(N), Eigen::VectorXd::Zero(N),
                Eigen::RowVectorXd::Zero(N), n, d, 1};
  ss.phi(0, 0) = 1.0;              // x_p(t+1) = x_p(t) + w(t)   (Eq. 27)
  ss.phi.block(1, 0, n, 1) = g1;   // process states receive Γ1 x_p(t)  (Eq. 28)
  fill_augmented(model, 1, ss);
  ss.gamma(0) = 1.0;
  return ss;
}

}  // namespace delaylab
