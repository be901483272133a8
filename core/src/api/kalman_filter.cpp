// Time-varying and steady-state Kalman filters (Eqs. 8-12), dense and
// structured, and the operation counts of one step.
//
// Every step is a template on the scalar type: double for the filters, a
// counting scalar for count_multiplications(), so the counts come from the
// very code that runs.
#include <delaylab/kalman.hpp>
#include <delaylab/spectrum.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

namespace delaylab::kalman_detail {

// A double that counts its arithmetic (per thread).
struct OpCounts {
  long mul = 0, div = 0, add = 0;
};
inline OpCounts& op_counts() {
  thread_local OpCounts counts;
  return counts;
}

struct Counted {
  double v = 0.0;
  Counted() = default;
  Counted(double x) : v(x) {}  // NOLINT: implicit, as Eigen builds Scalar(0), Scalar(1)
  friend Counted operator*(Counted a, Counted b) { ++op_counts().mul; return a.v * b.v; }
  friend Counted operator/(Counted a, Counted b) { ++op_counts().div; return a.v / b.v; }
  friend Counted operator+(Counted a, Counted b) { ++op_counts().add; return a.v + b.v; }
  friend Counted operator-(Counted a, Counted b) { ++op_counts().add; return a.v - b.v; }
  Counted operator-() const { return -v; }
  Counted& operator+=(Counted b) { return *this = *this + b; }
  Counted& operator-=(Counted b) { return *this = *this - b; }
  Counted& operator*=(Counted b) { return *this = *this * b; }
  Counted& operator/=(Counted b) { return *this = *this / b; }
  friend bool operator==(Counted a, Counted b) { return a.v == b.v; }
  friend bool operator!=(Counted a, Counted b) { return a.v != b.v; }
  friend bool operator<(Counted a, Counted b) { return a.v < b.v; }
};

}  // namespace delaylab::kalman_detail

namespace Eigen {
// Eigen's traits of a double-like scalar the filter steps run on: the
// counting scalar, and the lanes' four doubles.
template <class S>
struct DoubleLikeTraits : GenericNumTraits<S> {
  using Real = S;
  using NonInteger = S;
  using Nested = S;
  using Literal = S;
  enum { IsComplex = 0, IsInteger = 0, IsSigned = 1, RequireInitialization = 1, ReadCost = 1, AddCost = 1, MulCost = 1 };
  static S epsilon() { return NumTraits<double>::epsilon(); }
  static S dummy_precision() { return NumTraits<double>::dummy_precision(); }
  static int digits10() { return NumTraits<double>::digits10(); }
};
template <>
struct NumTraits<delaylab::kalman_detail::Counted> : DoubleLikeTraits<delaylab::kalman_detail::Counted> {};
template <>
struct NumTraits<delaylab::LaneDouble> : DoubleLikeTraits<delaylab::LaneDouble> {};
}  // namespace Eigen

namespace delaylab {
namespace {

using kalman_detail::Counted;
using kalman_detail::op_counts;

template <class S> using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <class S> using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;
template <class S> using RowVec = Eigen::Matrix<S, 1, Eigen::Dynamic>;

// Eigen's blocked GEMM scales by alpha (extra products) on a custom scalar;
// the coefficient-based product does exactly one product per term.
template <class A, class B>
auto product(const A& a, const B& b) {
  if constexpr (std::is_same_v<typename A::Scalar, double>)
    return (a * b).eval();
  else
    return a.lazyProduct(b).eval();
}

template <class S>
void mirror_lower(Mat<S>& m) {
  for (Eigen::Index k = 1; k < m.cols(); ++k)
    for (Eigen::Index i = 0; i < k; ++i) m(i, k) = m(k, i);
}

template <class S>
struct FilterState {
  Vec<S> x_bar, x_hat, L;
  Mat<S> M, P, W;  // W: workspace of the structured time update
  // Structured: 1 / (Θ M Θᵀ + Rv) for the coming measurement update, formed
  // early because this division is the slowest link of the Riccati
  // recursion (see structured_measurement).
  S inv_s = S(0.0), inv_next = S(0.0);
  bool inv_ready = false, next_ready = false;
};

template <class S>
void init_state(FilterState<S>& st, const Eigen::MatrixXd& m0, Eigen::Index n) {
  st.x_bar = Vec<S>::Zero(n);
  st.x_hat = Vec<S>::Zero(n);
  st.L = Vec<S>::Zero(n);
  st.M = m0.template cast<S>();
  st.P = st.M;
  st.inv_ready = st.next_ready = false;
  st.W = Mat<S>::Zero(n, n);
}

// ---- dense: Eqs. 8-12 with general matrix products ------------------------

template <class S>
struct DenseSystem {
  Mat<S> phi, r1;
  Vec<S> lambda;
  RowVec<S> theta;
  S rv;
};

template <class S>
DenseSystem<S> dense_system(const StateSpace& ss, const KalmanNoise& noise) {
  const Eigen::MatrixXd r1 = noise.rw * ss.gamma * ss.gamma.transpose();  // R1 = Γ Rw Γᵀ, once
  return {ss.phi.cast<S>(), r1.cast<S>(), ss.lambda.cast<S>(), ss.theta.cast<S>(), S(noise.rv)};
}

template <class S>
void dense_measurement(const DenseSystem<S>& sys, FilterState<S>& st, S y) {
  const Vec<S> h = product(st.M, sys.theta.transpose());  // M Θᵀ
  const S s = product(sys.theta, h)(0, 0) + sys.rv;        // Θ M Θᵀ + Rv
  st.L = h / s;                                            // Eq. 8
  const S innovation = y - product(sys.theta, st.x_bar)(0, 0);
  st.x_hat = st.x_bar + st.L * innovation;  // Eq. 9
  const RowVec<S> theta_m = product(sys.theta, st.M);
  st.P = st.M - product(st.L, theta_m);  // Eq. 10
  mirror_lower(st.P);
}

template <class S>
void dense_time(const DenseSystem<S>& sys, FilterState<S>& st, S u) {
  st.x_bar = product(sys.phi, st.x_hat) + sys.lambda * u;                       // Eq. 11
  st.M = product(product(sys.phi, st.P), sys.phi.transpose()) + sys.r1;  // Eq. 12
  mirror_lower(st.M);
}

template <class S>
void dense_ss_measurement(const DenseSystem<S>& sys, FilterState<S>& st, S y) {
  const S innovation = y - product(sys.theta, st.x_bar)(0, 0);
  st.x_hat = st.x_bar + st.L * innovation;
}

template <class S>
void dense_ss_time(const DenseSystem<S>& sys, FilterState<S>& st, S u) {
  st.x_bar = product(sys.phi, st.x_hat) + sys.lambda * u;
}

// ---- structured: Φ = S + C, Θ = e_mᵀ ("Implementation of the KFP") --------
//
// S holds the ones of the subdiagonal (row i of S x is x_{i−1}); C the other
// nonzeros of Φ, which live in a few rows: the n companion rows (and, for
// Eq. 28, x_p's row and the Γ1 column). Matrices are column-major, indexed
// through raw pointers to keep the small-N overhead low.

struct Entry {  // C(row, col) = value, or Λ(row) = value (col unused)
  int row, col;
  double value;
};
struct Structure {
  int n = 0;                         // state size N
  std::vector<unsigned char> shift;  // row i of S: x_i ← x_{i−1}
  bool all_shift = false;            // every row but the first shifts
  std::vector<Entry> c;              // nonzeros of C, sorted by row
  std::vector<int> c_rows;           // distinct rows of C
  std::vector<int> slot;             // slot[k]: index of row k in c_rows, or −1
  std::vector<int> c_begin;          // entries of row c_rows[s]: c[c_begin[s] … c_begin[s+1])
  std::vector<Entry> lambda;         // nonzeros of Λ
  std::vector<Entry> r1;             // lower triangle of Γ Rw Γᵀ
  int measured = 0;                  // Θ = e_mᵀ
  double rv = 1.0;
  // M(m, m) after the time update is P(m−1, m−1) (+ R1(m, m)) when row m is a
  // pure shift (true for Eqs. 7 and 29 with d ≥ 1).
  bool early_division = false;
  // Φ = S + c e_jᵀ with every row but the first shifting and c nonzero in
  // rows 0 … |c| − 1 (Eq. 7 when all aᵢ ≠ 0): the time update needs no
  // lookups (structured_state_time, structured_companion_time).
  bool companion = false;
  bool r1_mm_present = false;
  double r1_mm = 0.0;
};

Structure structure_of(const StateSpace& ss, const KalmanNoise& noise) {
  Structure s;
  const int n = ss.size();
  s.n = n;
  s.rv = noise.rv;
  s.shift.assign(static_cast<std::size_t>(n), 0);
  s.slot.assign(static_cast<std::size_t>(n), -1);
  for (int i = 1; i < n; ++i) s.shift[static_cast<std::size_t>(i)] = ss.phi(i, i - 1) == 1.0;
  s.all_shift = std::all_of(s.shift.begin() + 1, s.shift.end(), [](unsigned char x) { return x != 0; });
  for (int i = 0; i < n; ++i) {
    bool any = false;
    for (int j = 0; j < n; ++j) {
      const double v = ss.phi(i, j) - ((j == i - 1 && s.shift[static_cast<std::size_t>(i)]) ? 1.0 : 0.0);
      if (v == 0.0) continue;
      s.c.push_back({i, j, v});
      any = true;
    }
    if (any) {
      s.slot[static_cast<std::size_t>(i)] = static_cast<int>(s.c_rows.size());
      s.c_rows.push_back(i);
    }
  }
  for (std::size_t e = 0, r = 0; r < s.c_rows.size(); ++r) {
    s.c_begin.push_back(static_cast<int>(e));
    while (e < s.c.size() && s.c[e].row == s.c_rows[r]) ++e;
  }
  s.c_begin.push_back(static_cast<int>(s.c.size()));
  for (int i = 0; i < n; ++i)
    if (ss.lambda(i) != 0.0) s.lambda.push_back({i, 0, ss.lambda(i)});
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) {
      const double v = noise.rw * ss.gamma(i) * ss.gamma(j);
      if (v != 0.0) s.r1.push_back({i, j, v});
    }
  int selected = 0;
  for (int i = 0; i < n; ++i) {
    if (ss.theta(i) == 0.0) continue;
    ++selected;
    s.measured = i;
    if (ss.theta(i) != 1.0) selected = 2;
  }
  if (selected != 1)
    throw Error("structured Kalman filter: Θ must select one state (a single entry equal to 1, as in Eqs. 7 and 29); "
                "use Implementation::dense for this model");
  s.companion = s.all_shift && !s.c.empty();
  for (std::size_t e = 0; e < s.c.size(); ++e)
    s.companion = s.companion && s.c[e].col == s.c[0].col && s.c[e].row == static_cast<int>(e);
  const auto m = static_cast<std::size_t>(s.measured);
  s.early_division = s.measured >= 1 && s.shift[m] && s.slot[m] < 0;
  for (const Entry& q : s.r1)
    if (q.row == s.measured && q.col == s.measured) {
      s.r1_mm_present = true;
      s.r1_mm = q.value;
    }
  return s;
}

// No auto-vectorization in the structured kernels: at small N, 16-byte loads
// of values just written by 8-byte stores miss store forwarding and cost more
// than they save (measured: bench_kalman); large N loses nothing.
#pragma GCC push_options
#pragma GCC optimize("no-tree-vectorize")
template <class S, int NC = 0>
void structured_measurement(const Structure& sys, FilterState<S>& st, S y) {
  const int n = NC > 0 ? NC : sys.n;
  const S* M = st.M.data();
  const S* h = M + sys.measured * n;  // M Θᵀ is column m of M, Θ M Θᵀ = M(m, m)
  S* L = st.L.data();
  S* P = st.P.data();
  const int m = sys.measured;
  const S inv = st.inv_ready ? st.inv_s : S(1.0) / (h[m] + S(sys.rv));
  st.inv_ready = false;
  for (int i = 0; i < n; ++i) L[i] = h[i] * inv;  // Eq. 8
  const S innovation = y - st.x_bar(sys.measured);
  const S* xb = st.x_bar.data();
  S* xh = st.x_hat.data();
  for (int i = 0; i < n; ++i) xh[i] = xb[i] + L[i] * innovation;  // Eq. 9
  // Eq. 10, P = M − L (M e_m)ᵀ. The conventional form with its lower triangle
  // mirrored rather than the Joseph form (3× the work): for a scalar
  // measurement with Rv > 0 the symmetrized form does not amplify rounding
  // errors while the filter is stable (Verhaegen & Van Dooren 1986); the
  // 10⁶-step PSD test checks it.
  const auto column = [&](int k) {
    const S hk = h[k];
    const S* mk = M + k * n;
    S* pk = P + k * n;
#pragma GCC unroll 8
    for (int i = k; i < n; ++i) {
      pk[i] = mk[i] - L[i] * hk;
      P[k + i * n] = pk[i];
    }
  };
  // The next step's division needs M(m, m) = P(m−1, m−1) (+ R1(m, m)): form
  // column m−1 first and start the division before the rest, rather than
  // after a round trip through M; the loop-carried chain
  // M(m,m) → 1/s → L → P → M(m,m) sets the speed at small N. Same operations
  // in the same order as the time update, so the same bits.
  const auto divide_early = [&](int first) {
    column(first);
    S next = P[first * (n + 1)];
    if (sys.r1_mm_present) next += S(sys.r1_mm);
    st.inv_next = S(1.0) / (next + S(sys.rv));
    st.next_ready = true;
  };
  const int first = sys.early_division ? m - 1 : -1;
  if (NC > 0 && first == NC - 2) {  // the last state measured (Eqs. 7, 29): a constant column, unrolled
    divide_early(NC - 2);
#pragma GCC unroll 8
    for (int k = 0; k < n; ++k)
      if (k != NC - 2) column(k);
    return;
  }
  if (sys.early_division) divide_early(first);
#pragma GCC unroll 8
  for (int k = 0; k < n; ++k)
    if (k != first) column(k);
}

template <class S, int NC = 0>
[[gnu::always_inline]] inline void structured_state_time(const Structure& sys, FilterState<S>& st, S u) {
  const int n = NC > 0 ? NC : sys.n;
  const S* xh = st.x_hat.data();
  S* xb = st.x_bar.data();
  // Eq. 11: S x̂ is a shift, C x̂ one product per entry of C, Λ u one per b_i.
  if (sys.companion) {  // C is one column in rows 0 … |c| − 1: the same operations without lookups
    const int rows = static_cast<int>(sys.c.size());
    xb[0] = S(0.0);
    for (int i = 1; i < n; ++i) xb[i] = xh[i - 1];
    const S xj = xh[sys.c[0].col];
    // to the static N with a test on `rows`, not to `rows`: at small N it unrolls
#pragma GCC unroll 8
    for (int r = 0; r < n; ++r) {
      if (r >= rows) break;
      xb[r] += S(sys.c[static_cast<std::size_t>(r)].value) * xj;
    }
  } else {
    for (int i = 0; i < n; ++i) xb[i] = sys.shift[static_cast<std::size_t>(i)] ? xh[i - 1] : S(0.0);
    for (const Entry& e : sys.c) xb[e.row] += S(e.value) * xh[e.col];
  }
  for (const Entry& e : sys.lambda) xb[e.row] += S(e.value) * u;
}

// M = S P Sᵀ when every row but the first shifts: M(i, k) = P(i−1, k−1), a
// copy, exactly symmetric as P is; row and column 0 are zero.
template <class S>
[[gnu::always_inline]] inline void shift_all(const S* P, S* M, int n) {
  for (int i = 0; i < n; ++i) M[i] = S(0.0);
  for (int k = 1; k < n; ++k) {
    S* mk = M + k * n;
    const S* pk = P + (k - 1) * n;
    mk[0] = S(0.0);
    for (int i = 1; i < n; ++i) mk[i] = pk[i - 1];
  }
}

// The end of Eq. 12, + R1, and 1 / (Θ M Θᵀ + Rv) for the coming measurement
// update unless it was formed early (structured_measurement).
template <class S>
[[gnu::always_inline]] inline void finish_time_update(const Structure& sys, FilterState<S>& st, S* M, int n) {
  for (const Entry& q : sys.r1) {
    M[q.row + q.col * n] += S(q.value);
    if (q.row != q.col) M[q.col + q.row * n] += S(q.value);
  }
  st.inv_s = st.next_ready ? st.inv_next : S(1.0) / (M[sys.measured * (n + 1)] + S(sys.rv));
  st.next_ready = false;
  st.inv_ready = true;
}

template <class S, int NC = 0>
void structured_time(const Structure& sys, FilterState<S>& st, S u) {
  structured_state_time<S, NC>(sys, st, u);
  const int n = NC > 0 ? NC : sys.n;
  const S* P = st.P.data();
  S* M = st.M.data();
  S* G = st.W.data();
  const auto shift = [&](int i) { return sys.shift[static_cast<std::size_t>(i)] != 0; };
  // Eq. 12 with Φ = S + C, C nonzero only in the rows R of C:
  //   Φ P Φᵀ = S P Sᵀ + (terms in the rows and columns R only).
  // First S P Sᵀ, M(i, k) = P(i−1, k−1): a copy, exactly symmetric as P is.
  if (sys.all_shift) {  // Eqs. 7 and 29: every row but the first shifts; no test per entry
    shift_all(P, M, n);
  } else {
    for (int k = 0; k < n; ++k) {
      S* mk = M + k * n;
      if (!shift(k)) {
        for (int i = 0; i < n; ++i) mk[i] = S(0.0);
        continue;
      }
      const S* pk = P + (k - 1) * n;
      mk[0] = S(0.0);  // row 0 never receives a shift
      for (int i = 1; i < n; ++i) mk[i] = shift(i) ? pk[i - 1] : S(0.0);
    }
  }
  // Then the rows r ∈ R exactly: g_r = Φ_r P (a shifted column of P plus one
  // scaled column of P per entry of C in row r; P is symmetric) and
  // M(r, k) = M(k, r) = g_r Φ_kᵀ, a shift of g_r unless k ∈ R too.
  for (std::size_t s = 0; s < sys.c_rows.size(); ++s) {
    const int r = sys.c_rows[s];
    S* g = G + static_cast<int>(s) * n;
    if (shift(r)) {
      const S* pr = P + (r - 1) * n;
      for (int l = 0; l < n; ++l) g[l] = pr[l];
    } else {
      for (int l = 0; l < n; ++l) g[l] = S(0.0);
    }
  }
  for (const Entry& e : sys.c) {
    S* g = G + sys.slot[static_cast<std::size_t>(e.row)] * n;
    const S* pj = P + e.col * n;
    const S v(e.value);
    for (int l = 0; l < n; ++l) g[l] += v * pj[l];
  }
  for (std::size_t s = 0; s < sys.c_rows.size(); ++s) {
    const int r = sys.c_rows[s];
    const S* g = G + static_cast<int>(s) * n;
    for (int k = 0; k < n; ++k) {
      const int sk = sys.slot[static_cast<std::size_t>(k)];
      if (sk >= 0 && k > r) continue;  // M(r, k) = M(k, r) comes from row k
      S val = shift(k) ? g[k - 1] : S(0.0);
      if (sk >= 0)
        for (int e = sys.c_begin[static_cast<std::size_t>(sk)]; e < sys.c_begin[static_cast<std::size_t>(sk) + 1]; ++e)
          val += S(sys.c[static_cast<std::size_t>(e)].value) * g[sys.c[static_cast<std::size_t>(e)].col];
      M[r + k * n] = val;
      M[k + r * n] = val;
    }
  }
  finish_time_update(sys, st, M, n);
}

// structured_time for Φ = S + c e_jᵀ, c in rows 0 … R−1 (Structure::companion):
// the same operations in the same order, without the general case's lookups,
// which at N = 4 cost more than the arithmetic.
template <class S, int NC = 0>
void structured_companion_time(const Structure& sys, FilterState<S>& st, S u) {
  structured_state_time<S, NC>(sys, st, u);
  const int n = NC > 0 ? NC : sys.n;
  const int rows = static_cast<int>(sys.c.size()), j = sys.c[0].col;
  // Loops to the static N with tests on `rows` rather than to `rows`: at
  // small N they unroll completely.
  const S* P = st.P.data();
  S* M = st.M.data();
  S* g = st.W.data();
  shift_all(P, M, n);
  const S* pj = P + j * n;
#pragma GCC unroll 8
  for (int r = 0; r < n; ++r) {
    if (r >= rows) break;
    // g = Φ_r P = P(r−1, ·) + c_r P(j, ·); M(r, k) = g Φ_kᵀ = g(k−1) + c_k g(j)
    const S cr(sys.c[static_cast<std::size_t>(r)].value);
    if (r > 0) {
      const S* pr = P + (r - 1) * n;
      for (int l = 0; l < n; ++l) g[l] = pr[l] + cr * pj[l];
    } else {
      for (int l = 0; l < n; ++l) g[l] = S(0.0) + cr * pj[l];
    }
    const S gj = g[j];
#pragma GCC unroll 8
    for (int k = 0; k < n; ++k) {
      if (k <= r) {  // M(r, k), both in the companion rows
        S val = k > 0 ? g[k - 1] : S(0.0);
        val += S(sys.c[static_cast<std::size_t>(k)].value) * gj;
        M[r + k * n] = val;
        M[k + r * n] = val;
      } else if (k >= rows) {  // a shifting row below
        M[r + k * n] = g[k - 1];
        M[k + r * n] = g[k - 1];
      }
    }
  }
  finish_time_update(sys, st, M, n);
}

template <class S, int NC = 0>
void structured_ss_measurement(const Structure& sys, FilterState<S>& st, S y) {
  const int n = NC > 0 ? NC : sys.n;
  const S innovation = y - st.x_bar(sys.measured);
  const S* xb = st.x_bar.data();
  const S* L = st.L.data();
  S* xh = st.x_hat.data();
  for (int i = 0; i < n; ++i) xh[i] = xb[i] + L[i] * innovation;
}

#pragma GCC pop_options

// Small state sizes get a compile-time N, so the short loops unroll: at
// N = 4 the loop overhead, not the arithmetic, dominates a step.
template <class F>
void with_static_size(int n, F&& f) {
  switch (n) {
    case 2: f(std::integral_constant<int, 2>{}); break;
    case 3: f(std::integral_constant<int, 3>{}); break;
    case 4: f(std::integral_constant<int, 4>{}); break;
    case 5: f(std::integral_constant<int, 5>{}); break;
    case 6: f(std::integral_constant<int, 6>{}); break;
    case 7: f(std::integral_constant<int, 7>{}); break;
    case 8: f(std::integral_constant<int, 8>{}); break;
    default: f(std::integral_constant<int, 0>{}); break;
  }
}

// ---- checks -----------------------------------------------------------------

void check_model(const StateSpace& ss) {
  const Eigen::Index n = ss.phi.rows();
  if (n == 0 || ss.phi.cols() != n || ss.lambda.size() != n || ss.gamma.size() != n || ss.theta.size() != n)
    throw Error("Kalman filter: the state space needs a square Φ and Λ, Γ, Θ of the same size N = " +
                std::to_string(n));
}

void check_noise(const KalmanNoise& noise) {
  if (!std::isfinite(noise.rw) || noise.rw < 0.0)
    throw ParamError("rw", "the process noise covariance Rw must be finite and ≥ 0, got " + std::to_string(noise.rw));
  if (!std::isfinite(noise.rv) || noise.rv <= 0.0)
    throw ParamError("rv", "the measurement noise covariance Rv must be finite and > 0, got " +
                               std::to_string(noise.rv));
}

Eigen::MatrixXd initial_covariance(Eigen::MatrixXd m0, Eigen::Index n) {
  if (m0.size() == 0) return Eigen::MatrixXd::Identity(n, n);  // convention 9
  if (m0.rows() != n || m0.cols() != n)
    throw ParamError("m0", "the initial covariance M(0) must be " + std::to_string(n) + "×" + std::to_string(n));
  if (!m0.allFinite() || (m0 - m0.transpose()).norm() > 1e-12 * m0.norm())
    throw ParamError("m0", "the initial covariance M(0) must be finite and symmetric");
  m0 = 0.5 * (m0 + m0.transpose()).eval();
  const double min_eig = symmetric_eigenvalues(m0)(0);
  if (min_eig < -1e-12 * std::max(1.0, m0.norm()))
    throw ParamError("m0", "the initial covariance M(0) must be positive semidefinite");
  return m0;
}

}  // namespace

// ---- KalmanFilter -----------------------------------------------------------

struct KalmanFilter::Impl {
  StateSpace ss;
  KalmanNoise noise;
  Implementation impl;
  Eigen::MatrixXd m0;
  DenseSystem<double> dense;
  Structure structure;
  FilterState<double> st;
};

KalmanFilter::KalmanFilter(StateSpace ss, KalmanNoise noise, Eigen::MatrixXd m0, Implementation impl) {
  check_model(ss);
  check_noise(noise);
  auto p = std::make_unique<Impl>();
  p->m0 = initial_covariance(std::move(m0), ss.phi.rows());
  p->noise = noise;
  p->impl = impl;
  if (impl == Implementation::structured)
    p->structure = structure_of(ss, noise);
  else
    p->dense = dense_system<double>(ss, noise);
  p->ss = std::move(ss);
  impl_ = std::move(p);
  reset();
}

KalmanFilter::KalmanFilter(StateSpace ss, KalmanNoise noise, Implementation impl)
    : KalmanFilter(std::move(ss), noise, Eigen::MatrixXd{}, impl) {}

KalmanFilter::~KalmanFilter() = default;
KalmanFilter::KalmanFilter(const KalmanFilter& o) : impl_(std::make_unique<Impl>(*o.impl_)) {}
KalmanFilter& KalmanFilter::operator=(const KalmanFilter& o) {
  if (this != &o) impl_ = std::make_unique<Impl>(*o.impl_);
  return *this;
}
KalmanFilter::KalmanFilter(KalmanFilter&&) noexcept = default;
KalmanFilter& KalmanFilter::operator=(KalmanFilter&&) noexcept = default;

void KalmanFilter::measurement_update(double y) {
  Impl& p = *impl_;
  if (p.impl == Implementation::structured)
    with_static_size(p.structure.n, [&](auto nc) { structured_measurement<double, decltype(nc)::value>(p.structure, p.st, y); });
  else
    dense_measurement(p.dense, p.st, y);
}

void KalmanFilter::time_update(double u) {
  Impl& p = *impl_;
  if (p.impl == Implementation::structured)
    with_static_size(p.structure.n, [&](auto nc) {
      constexpr int N = decltype(nc)::value;
      if (N > 0 && p.structure.companion)  // measured: no gain for larger N
        structured_companion_time<double, N>(p.structure, p.st, u);
      else
        structured_time<double, N>(p.structure, p.st, u);
    });
  else
    dense_time(p.dense, p.st, u);
}

void KalmanFilter::reset() { init_state(impl_->st, impl_->m0, impl_->m0.rows()); }

const Eigen::VectorXd& KalmanFilter::x_hat() const noexcept { return impl_->st.x_hat; }
const Eigen::VectorXd& KalmanFilter::x_bar() const noexcept { return impl_->st.x_bar; }
const Eigen::VectorXd& KalmanFilter::gain() const noexcept { return impl_->st.L; }
const Eigen::MatrixXd& KalmanFilter::P() const noexcept { return impl_->st.P; }
const Eigen::MatrixXd& KalmanFilter::M() const noexcept { return impl_->st.M; }
const StateSpace& KalmanFilter::model() const noexcept { return impl_->ss; }
Implementation KalmanFilter::implementation() const noexcept { return impl_->impl; }

// ---- SteadyStateKalmanFilter ------------------------------------------------

struct SteadyStateKalmanFilter::Impl {
  StateSpace ss;
  Implementation impl;
  Eigen::VectorXd gain;
  DenseSystem<double> dense;
  Structure structure;
  FilterState<double> st;  // only x_bar, x_hat, L are used
};

SteadyStateKalmanFilter::SteadyStateKalmanFilter(StateSpace ss, KalmanNoise noise, Implementation impl)
    : SteadyStateKalmanFilter(from_gain(ss, solve_filter_riccati(ss, noise).L, impl)) {}

SteadyStateKalmanFilter::SteadyStateKalmanFilter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) { reset(); }

LinearRealization SteadyStateKalmanFilter::realization(const std::vector<int>& outputs) const {
  const StateSpace& ss = impl_->ss;
  const Eigen::VectorXd& L = impl_->gain;
  const int N = ss.size(), P = static_cast<int>(outputs.size());
  const Eigen::MatrixXd update = Eigen::MatrixXd::Identity(N, N) - L * ss.theta;  // x̂ = update·x̄ + L y
  LinearRealization r;
  r.A = ss.phi * update;
  r.B.resize(N, 2);
  r.B.col(0) = ss.phi * L;
  r.B.col(1) = ss.lambda;
  r.C.resize(P, N);
  r.D = Eigen::MatrixXd::Zero(P, 2);
  for (int i = 0; i < P; ++i) {
    r.C.row(i) = update.row(outputs[static_cast<std::size_t>(i)]);
    r.D(i, 0) = L(outputs[static_cast<std::size_t>(i)]);
  }
  return r;
}

SteadyStateKalmanFilter SteadyStateKalmanFilter::from_gain(StateSpace ss, Eigen::VectorXd gain, Implementation impl) {
  check_model(ss);
  if (gain.size() != ss.phi.rows() || !gain.allFinite())
    throw ParamError("gain", "the steady-state gain L must be finite with N = " + std::to_string(ss.phi.rows()) +
                                 " entries");
  auto p = std::make_unique<Impl>();
  const KalmanNoise unit{0.0, 1.0};  // no covariance is propagated
  if (impl == Implementation::structured)
    p->structure = structure_of(ss, unit);
  else
    p->dense = dense_system<double>(ss, unit);
  p->impl = impl;
  p->gain = std::move(gain);
  p->ss = std::move(ss);
  return SteadyStateKalmanFilter(std::move(p));
}

SteadyStateKalmanFilter::~SteadyStateKalmanFilter() = default;
SteadyStateKalmanFilter::SteadyStateKalmanFilter(const SteadyStateKalmanFilter& o)
    : impl_(std::make_unique<Impl>(*o.impl_)) {}
SteadyStateKalmanFilter& SteadyStateKalmanFilter::operator=(const SteadyStateKalmanFilter& o) {
  if (this != &o) impl_ = std::make_unique<Impl>(*o.impl_);
  return *this;
}
SteadyStateKalmanFilter::SteadyStateKalmanFilter(SteadyStateKalmanFilter&&) noexcept = default;
SteadyStateKalmanFilter& SteadyStateKalmanFilter::operator=(SteadyStateKalmanFilter&&) noexcept = default;

void SteadyStateKalmanFilter::measurement_update(double y) {
  Impl& p = *impl_;
  if (p.impl == Implementation::structured)
    with_static_size(p.structure.n, [&](auto nc) { structured_ss_measurement<double, decltype(nc)::value>(p.structure, p.st, y); });
  else
    dense_ss_measurement(p.dense, p.st, y);
}

void SteadyStateKalmanFilter::time_update(double u) {
  Impl& p = *impl_;
  if (p.impl == Implementation::structured)
    with_static_size(p.structure.n, [&](auto nc) { structured_state_time<double, decltype(nc)::value>(p.structure, p.st, u); });
  else
    dense_ss_time(p.dense, p.st, u);
}

void SteadyStateKalmanFilter::reset() {
  const Eigen::Index n = impl_->gain.size();
  impl_->st.x_bar = Eigen::VectorXd::Zero(n);
  impl_->st.x_hat = Eigen::VectorXd::Zero(n);
  impl_->st.L = impl_->gain;
}

const Eigen::VectorXd& SteadyStateKalmanFilter::x_hat() const noexcept { return impl_->st.x_hat; }
const Eigen::VectorXd& SteadyStateKalmanFilter::x_bar() const noexcept { return impl_->st.x_bar; }
const Eigen::VectorXd& SteadyStateKalmanFilter::gain() const noexcept { return impl_->gain; }
const StateSpace& SteadyStateKalmanFilter::model() const noexcept { return impl_->ss; }
Implementation SteadyStateKalmanFilter::implementation() const noexcept { return impl_->impl; }

// ---- KalmanFilterLanes ------------------------------------------------------

// The time-varying filter's gains L(0), L(1), … depend on the model and
// M(0) alone, not on the measurements (Eqs. 8, 10, 12): every lane, and
// every restart, steps through the same sequence. So the Riccati recursion
// runs once, on doubles, the first time a step is reached: the same
// operations a lane of a LaneDouble performs on the same values, so the same
// bits. Each lane's step is then Eqs. 9 and 11 alone, as in the steady state.
struct KalmanFilterLanes::Impl {
  Structure structure;
  bool time_varying = true;
  Eigen::VectorXd gain;   // steady state: L
  FilterState<LaneDouble> st;
  std::size_t step = 0;   // measurement updates since the last reset

  // time-varying: L(k) at gains[k·n …], for the `known` steps k < known;
  // `riccati` stands at step `known`. Once a step leaves (M, 1/s) as it
  // found them, every later step repeats it: `settled`, and L(known − 1)
  // is every later gain. Past `max_known` steps (a long run whose gains
  // never settle) each run steps its own copy, `beyond`.
  std::size_t max_known = 0;
  std::vector<double> gains;
  std::size_t known = 0;
  bool settled = false;
  FilterState<double> riccati, beyond;
  Eigen::MatrixXd last_m;  // M after the last step of `riccati`: kept, not copied before each step (no allocation a step)

  // One step of the recursion on `f` (its state stays at zero: y = u = 0).
  template <int N>
  void riccati_step(FilterState<double>& f) {
    structured_measurement<double, N>(structure, f, 0.0);
    if (N > 0 && structure.companion)
      structured_companion_time<double, N>(structure, f, 0.0);
    else
      structured_time<double, N>(structure, f, 0.0);
  }

  // L(step) into st.L, each value broadcast to every lane.
  template <int N>
  void lane_gain() {
    const int n = structure.n;
    const double* l = nullptr;
    if (step < known) {
      l = gains.data() + step * static_cast<std::size_t>(n);
    } else if (settled) {
      l = gains.data() + (known - 1) * static_cast<std::size_t>(n);
    } else if (known < max_known) {  // step == known: the first run to get here
      const double inv = riccati.inv_s;
      riccati_step<N>(riccati);
      gains.insert(gains.end(), riccati.L.data(), riccati.L.data() + n);
      // bit for bit: the step maps (M, 1/s) to itself
      settled = known > 0 && std::bit_cast<std::uint64_t>(inv) == std::bit_cast<std::uint64_t>(riccati.inv_s) &&
                std::memcmp(last_m.data(), riccati.M.data(), sizeof(double) * static_cast<std::size_t>(n * n)) == 0;
      last_m = riccati.M;
      ++known;
      l = gains.data() + step * static_cast<std::size_t>(n);
    } else {  // past what is kept: this run's own recursion, from where the kept steps end
      if (step == known) beyond = riccati;
      riccati_step<N>(beyond);
      l = beyond.L.data();
    }
    LaneDouble* L = st.L.data();
    for (int i = 0; i < n; ++i) L[i] = LaneDouble(l[i]);
  }
};

KalmanFilterLanes::KalmanFilterLanes(const KalmanFilter& filter) : KalmanFilterLanes(filter, SIZE_MAX) {}

KalmanFilterLanes::KalmanFilterLanes(const KalmanFilter& filter, std::size_t kept_steps)
    : impl_(std::make_unique<Impl>()) {
  const KalmanFilter::Impl& f = *filter.impl_;
  if (f.impl != Implementation::structured) throw Error("KalmanFilterLanes: only the structured filter runs in lanes");
  impl_->structure = f.structure;
  const auto step_bytes = sizeof(double) * static_cast<std::size_t>(std::max(f.structure.n, 1));
  impl_->max_known = std::min(kept_steps, kept_bytes / step_bytes);
  init_state(impl_->riccati, f.m0, f.structure.n);
  impl_->last_m = impl_->riccati.M;
  reset();
}

KalmanFilterLanes::KalmanFilterLanes(const SteadyStateKalmanFilter& filter) : impl_(std::make_unique<Impl>()) {
  const SteadyStateKalmanFilter::Impl& f = *filter.impl_;
  if (f.impl != Implementation::structured) throw Error("KalmanFilterLanes: only the structured filter runs in lanes");
  impl_->structure = f.structure;
  impl_->time_varying = false;
  impl_->gain = f.gain;
  reset();
}

KalmanFilterLanes::~KalmanFilterLanes() = default;
KalmanFilterLanes::KalmanFilterLanes(KalmanFilterLanes&&) noexcept = default;
KalmanFilterLanes& KalmanFilterLanes::operator=(KalmanFilterLanes&&) noexcept = default;

void KalmanFilterLanes::measurement_update(LaneDouble y) {  // KalmanFilter's and SteadyStateKalmanFilter's
  Impl& p = *impl_;
  with_static_size(p.structure.n, [&](auto nc) {
    constexpr int N = decltype(nc)::value;
    if (p.time_varying) p.lane_gain<N>();
    structured_ss_measurement<LaneDouble, N>(p.structure, p.st, y);  // Eq. 9, as structured_measurement forms it
  });
  ++p.step;
}

void KalmanFilterLanes::time_update(LaneDouble u) {
  Impl& p = *impl_;
  with_static_size(p.structure.n, [&](auto nc) {
    structured_state_time<LaneDouble, decltype(nc)::value>(p.structure, p.st, u);  // Eq. 11; Eq. 12 in lane_gain
  });
}

void KalmanFilterLanes::reset() {
  Impl& p = *impl_;
  const Eigen::Index n = p.structure.n;
  p.st.x_bar = Vec<LaneDouble>::Zero(n);
  p.st.x_hat = Vec<LaneDouble>::Zero(n);
  p.st.L = p.time_varying ? Vec<LaneDouble>::Zero(n) : Vec<LaneDouble>(p.gain.cast<LaneDouble>());
  p.step = 0;
}

const LaneDouble* KalmanFilterLanes::x_hat() const noexcept { return impl_->st.x_hat.data(); }
std::size_t KalmanFilterLanes::gains_kept() const noexcept { return impl_->known; }
bool KalmanFilterLanes::gains_settled() const noexcept { return impl_->settled; }

// ---- operation counts -------------------------------------------------------

MultiplicationCount count_multiplications(const StateSpace& ss, Implementation impl, KalmanMode mode) {
  check_model(ss);
  const KalmanNoise noise{1.0, 1.0};  // the counts do not depend on the values
  const Eigen::Index n = ss.phi.rows();
  FilterState<Counted> st;
  init_state(st, Eigen::MatrixXd::Identity(n, n), n);
  st.L = Vec<Counted>::Constant(n, Counted(0.5));
  const Counted y(1.0), u(1.0);
  // Set-up (R1, casts, structure) is not part of a step: build it first.
  Structure structure;
  DenseSystem<Counted> dense;
  if (impl == Implementation::structured)
    structure = structure_of(ss, noise);
  else
    dense = dense_system<Counted>(ss, noise);

  if (impl == Implementation::structured) {  // mid-run: the previous step made this step's 1/s
    st.inv_s = Counted(1.0) / (st.M(structure.measured, structure.measured) + Counted(structure.rv));
    st.inv_ready = true;
  }
  op_counts() = {};
  if (impl == Implementation::structured) {
    if (mode == KalmanMode::time_varying) {
      structured_measurement(structure, st, y);
      if (structure.companion)
        structured_companion_time(structure, st, u);
      else
        structured_time(structure, st, u);
    } else {
      structured_ss_measurement(structure, st, y);
      structured_state_time(structure, st, u);
    }
  } else {
    if (mode == KalmanMode::time_varying) {
      dense_measurement(dense, st, y);
      dense_time(dense, st, u);
    } else {
      dense_ss_measurement(dense, st, y);
      dense_ss_time(dense, st, u);
    }
  }
  const auto counts = op_counts();
  return {counts.mul, counts.div, counts.add, static_cast<int>(n)};
}

}  // namespace delaylab
