#include <delaylab/model.hpp>

#include <delaylab/errors.hpp>

#include <algorithm>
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
Eigen::VectorXd gamma_or_ones(std::span<const double> gamma1, int n) {
  if (gamma1.empty()) return Eigen::VectorXd::Ones(n);
  if (gamma1.size() != static_cast<std::size_t>(n))
    throw ParamError("gamma1", "Γ1 has " + std::to_string(gamma1.size()) + " elements; the model order is n = " +
                                   std::to_string(n));
  return Eigen::Map<const Eigen::VectorXd>(gamma1.data(), n);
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

StateSpace augmented_state_space(const ArxModel& model, std::span<const double> gamma1) {
  model.validate();
  const int n = model.order(), d = model.delay, N = n + d;
  const Eigen::VectorXd g1 = gamma_or_ones(gamma1, n);
  StateSpace ss{Eigen::MatrixXd::Zero(N, N), Eigen::VectorXd::Zero(N), Eigen::VectorXd::Zero(N),
                Eigen::RowVectorXd::Zero(N), n, d, 0};
  fill_augmented(model, 0, ss);
  ss.gamma.head(n) = g1;  // Γ = [Γ1; 0]
  return ss;
}

StateSpace disturbance_augmented_state_space(const ArxModel& model, std::span<const double> gamma1) {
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

StateSimulation::StateSimulation(const StateSpace& ss) : n_(ss.n), d_(ss.d), offset_(ss.offset) {
  const int rows = ss.offset + ss.n;  // x_p (Eq. 28) and the process states
  const Eigen::Index xn = ss.index(ss.n);
  rows_.resize(static_cast<std::size_t>(rows));
  for (int r = 0; r < rows; ++r) {
    Row& row = rows_[static_cast<std::size_t>(r)];
    row.companion = r >= ss.offset ? ss.phi(r, xn) : 0.0;
    row.lambda = ss.lambda(r);
    row.gamma = ss.gamma(r);
    row.xp_gain = ss.offset == 1 && r >= 1 ? ss.phi(r, 0) : 0.0;
  }
  x_.assign(rows_.size(), 0.0);
  // the window (d + 1 values), then room for d + 64 steps before it moves back
  history_.assign(static_cast<std::size_t>(2 * d_ + 65), 0.0);
  window_ = history_.data();
  last_window_ = history_.data() + history_.size() - static_cast<std::size_t>(d_) - 1;
  first_order_ = rows == 1;
}

StateSimulation::StateSimulation(const StateSimulation& other)
    : rows_(other.rows_),
      x_(other.x_),
      history_(other.history_),
      window_(history_.data() + (other.window_ - other.history_.data())),
      last_window_(history_.data() + (other.last_window_ - other.history_.data())),
      n_(other.n_),
      d_(other.d_),
      offset_(other.offset_),
      first_order_(other.first_order_) {}

StateSimulation& StateSimulation::operator=(const StateSimulation& other) {
  if (this != &other) *this = StateSimulation(other);
  return *this;
}

void StateSimulation::reset() {
  std::fill(x_.begin(), x_.end(), 0.0);
  std::fill(history_.begin(), history_.end(), 0.0);
  window_ = history_.data();
}

void StateSimulation::compact() noexcept {
  std::copy(window_, window_ + d_ + 1, history_.data());
  window_ = history_.data();
}

Eigen::VectorXd StateSimulation::state() const {
  Eigen::VectorXd x(offset_ + n_ + d_);
  for (std::size_t r = 0; r < x_.size(); ++r) x(static_cast<Eigen::Index>(r)) = x_[r];
  // x_{n+k} = x_n(t−k) = outputs()[d − k]
  for (int k = 1; k <= d_; ++k) x(offset_ + n_ - 1 + k) = outputs()[d_ - k];
  return x;
}

void StateSimulation::set_state(const Eigen::VectorXd& x) {
  if (x.size() != offset_ + n_ + d_)
    throw Error("StateSimulation::set_state: x has " + std::to_string(x.size()) + " elements, the model " +
                std::to_string(offset_ + n_ + d_));
  reset();
  for (std::size_t r = 0; r < x_.size(); ++r) x_[r] = x(static_cast<Eigen::Index>(r));
  double* window = history_.data();
  window[d_] = x_[x_.size() - 1];
  for (int k = 1; k <= d_; ++k) window[d_ - k] = x(offset_ + n_ - 1 + k);
}

}  // namespace delaylab
