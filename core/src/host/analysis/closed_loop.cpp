#include "closed_loop.hpp"

#include "row_products.hpp"

#include <delaylab/limits.hpp>

#include <delaylab/plugin.hpp>
#include <delaylab/spectrum.hpp>

#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>

namespace delaylab {

const std::vector<std::string>& ClosedLoop::output_names() {
  static const std::vector<std::string> names = {"y",  "y_true", "u", "du",     "yhat",
                                                 "xi", "y_sp",   "e", "e_true", "pred"};
  return names;
}

namespace {

// the k-th disturbance, by its place in the file: "disturbance[0] 'step'"
std::string who(const PluginSpec& s, std::size_t k) {
  return std::string(to_string(s.entry->kind)) + "[" + std::to_string(k) + "] '" + s.entry->name + "'";
}

// A plugin's realization (asked when the experiment was resolved), checked
// against its kind; nullopt, with the reason appended to `not_linear`, when
// it has none.
std::optional<LinearRealization> realization_of(const PluginSpec& spec, int delay, std::vector<std::string>& not_linear) {
  if (!spec.linearity) throw Error(who(spec) + ": the experiment was not resolved (no linearity recorded)");
  const Linearity& lin = *spec.linearity;
  if (!lin.is_linear()) {
    not_linear.push_back(who(spec) + ": " + lin.reason());
    return std::nullopt;
  }
  const std::string bad = check_realization(lin.realization(), spec.entry->kind, delay, spec.extra_signals);
  if (!bad.empty())
    throw PluginError(who(spec) + ": its linear realization does not fit a " +
                      std::string(to_string(spec.entry->kind)) + ": " + bad);
  return lin.realization();
}

// Signals of one sample as rows over the basis [X; r; n; v; ξ]: X the state,
// r the set point window, n the noises, v the plant input of the broken
// loop and ξ a load of its own (columns that are zero in the closed loop).
struct Basis {
  int states = 0, setpoints = 0, noises = 0;
  int width() const noexcept { return states + setpoints + noises + 2; }
  int r(int i) const noexcept { return states + i; }
  int n(int i) const noexcept { return states + setpoints + i; }
  int v() const noexcept { return states + setpoints + noises; }
  int load() const noexcept { return states + setpoints + noises + 1; }
  Eigen::RowVectorXd unit(int column) const {
    Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(width());
    row(column) = 1.0;
    return row;
  }
};

// rows = Σ_j M.col(j) ⊗ signal_j, i.e. M applied to the signals' rows
Eigen::MatrixXd apply(const Eigen::MatrixXd& m, const Eigen::MatrixXd& signal_rows) { return m * signal_rows; }

}  // namespace

Composition compose_closed_loop(const Experiment& e, int extra_delay) {
  Composition out;
  const int d = e.design_model.delay;
  {  // bounded from the realizations' sizes, before any is copied or anything allocated for them
    std::int64_t states = 1 + std::int64_t(d) + extra_delay;
    std::string largest;
    std::int64_t most = -1;
    std::vector<const PluginSpec*> specs{&e.plant, &e.predictor, &e.controller};
    for (const auto& spec : e.disturbances) specs.push_back(&spec);
    for (const PluginSpec* spec : specs)
      if (spec->linearity && spec->linearity->is_linear()) {
        const std::int64_t n = spec->linearity->realization().A.rows();
        states += n;
        if (n > most) most = n, largest = who(*spec);
      }
    if (states > max_analysis_states) {
      out.not_linear.push_back("the closed loop would have " + std::to_string(states) + " states (" + largest + ": " +
                               std::to_string(most) + "), beyond the exact analysis's bound of " +
                               std::to_string(max_analysis_states) +
                               " states (max_analysis_states in core/include/delaylab/limits.hpp: raise it there "
                               "and rebuild to analyse it); it is simulated only");
      return out;
    }
  }
  auto plant = realization_of(e.plant, d, out.not_linear);
  auto pred = realization_of(e.predictor, d, out.not_linear);
  auto ctrl = realization_of(e.controller, d, out.not_linear);
  std::vector<LinearRealization> dist;
  for (const auto& spec : e.disturbances)
    if (auto r = realization_of(spec, d, out.not_linear)) dist.push_back(std::move(*r));
  if (!out.not_linear.empty()) return out;

  ClosedLoop cl;
  cl.delay = d;
  // state layout
  int offset = 0;
  auto block = [&](std::string name, int size) {
    cl.blocks.push_back({std::move(name), offset, size});
    offset += size;
    return cl.blocks.back().offset;
  };
  const int xp = block(who(e.plant), plant->states());
  const int xf = block(who(e.predictor), pred->states());
  const int xc = block(who(e.controller), ctrl->states());
  const int xu = block("u(t−1)", 1);
  const int xq = block("ŷ(t−k+d|t−k), k = 1 … d", d);
  const int xw = block("extra plant delay", extra_delay);
  cl.loop_states = offset;
  std::vector<int> xd;
  for (std::size_t k = 0; k < dist.size(); ++k) xd.push_back(block(who(e.disturbances[k], k), dist[k].states()));
  const int Ns = offset;

  // noises, in order: the plant's, the predictor's, the controller's, each disturbance's
  std::vector<int> np;
  auto add_noises = [&](const LinearRealization& r, const std::string& owner) {
    np.push_back(static_cast<int>(cl.noises.size()));
    for (const auto& n : r.noises) cl.noises.push_back(owner + " " + n);
  };
  add_noises(*plant, who(e.plant));
  add_noises(*pred, who(e.predictor));
  add_noises(*ctrl, who(e.controller));
  for (std::size_t k = 0; k < dist.size(); ++k) add_noises(dist[k], who(e.disturbances[k], k));

  const Basis B{Ns, d + 2, static_cast<int>(cl.noises.size())};
  const int W = B.width();
  // a realization's state, and its noises, as rows over the basis
  auto state_rows = [&](int at, int size) {
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(size, W);
    m.block(0, at, size, size).setIdentity();
    return m;
  };
  auto noise_rows = [&](const LinearRealization& r, int first) {
    const int k = static_cast<int>(r.noises.size());
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(k, W);
    for (int i = 0; i < k; ++i) m(i, B.n(first + i)) = 1.0;
    return m;
  };
  // [C D] applied to (state rows; input rows)
  auto output = [&](const LinearRealization& r, int at, const Eigen::MatrixXd& inputs, int first_noise) {
    const int sig = static_cast<int>(inputs.rows()), k = static_cast<int>(r.noises.size());
    Eigen::MatrixXd all(sig + k, W);
    all << inputs, noise_rows(r, first_noise);
    return Eigen::MatrixXd(apply(r.C, state_rows(at, r.states())) + apply(r.D, all));
  };
  auto next = [&](const LinearRealization& r, int at, const Eigen::MatrixXd& inputs, int first_noise) {
    const int sig = static_cast<int>(inputs.rows()), k = static_cast<int>(r.noises.size());
    Eigen::MatrixXd all(sig + k, W);
    all << inputs, noise_rows(r, first_noise);
    return Eigen::MatrixXd(apply(r.A, state_rows(at, r.states())) + apply(r.B, all));
  };
  const Eigen::RowVectorXd none = Eigen::RowVectorXd::Zero(W);

  // 1. ξ(t)
  Eigen::RowVectorXd xi = B.unit(B.load());
  for (std::size_t k = 0; k < dist.size(); ++k)
    xi += output(dist[k], xd[k], Eigen::MatrixXd(0, W), np[3 + k]).row(0);
  // 2. y(t), y_true(t): the plant is measured before u(t) exists (its D's u column is zero)
  Eigen::MatrixXd plant_in(2, W);
  plant_in << none, xi;
  const Eigen::MatrixXd Y = output(*plant, xp, plant_in, np[0]);
  // 3. ŷ(t+i|t) and the extra signals, from y(t)
  Eigen::MatrixXd pred_in(2, W);
  pred_in << Y.row(0), none;
  const Eigen::MatrixXd P = output(*pred, xf, pred_in, np[1]);
  // 4. u(t) from y*(t … t+d+1), ŷ(t … t+d|t), y(t)
  Eigen::MatrixXd ctrl_in(2 * d + 4, W);
  for (int i = 0; i <= d + 1; ++i) ctrl_in.row(i) = B.unit(B.r(i));
  ctrl_in.middleRows(d + 2, d + 1) = P.topRows(d + 1);
  ctrl_in.row(2 * d + 3) = Y.row(0);
  const Eigen::RowVectorXd U = output(*ctrl, xc, ctrl_in, np[2]).row(0);

  // 5. every state advances with u(t); the plant's input is u(t), or u(t − k)
  // through the extra delay, or v in the broken loop
  auto step = [&](const Eigen::RowVectorXd& plant_u) {
    Eigen::MatrixXd X(Ns, W);
    Eigen::MatrixXd pin(2, W);
    pin << plant_u, xi;
    X.middleRows(xp, plant->states()) = next(*plant, xp, pin, np[0]);
    Eigen::MatrixXd fin(2, W);
    fin << Y.row(0), U;
    X.middleRows(xf, pred->states()) = next(*pred, xf, fin, np[1]);
    X.middleRows(xc, ctrl->states()) = next(*ctrl, xc, ctrl_in, np[2]);
    X.row(xu) = U;
    for (int k = 0; k < d; ++k) X.row(xq + k) = k == 0 ? Eigen::RowVectorXd(P.row(d)) : B.unit(xq + k - 1);
    for (int k = 0; k < extra_delay; ++k) X.row(xw + k) = k == 0 ? U : B.unit(xw + k - 1);
    for (std::size_t k = 0; k < dist.size(); ++k)
      X.middleRows(xd[k], dist[k].states()) = next(dist[k], xd[k], Eigen::MatrixXd(0, W), np[3 + k]);
    return X;
  };
  const Eigen::RowVectorXd plant_u = extra_delay > 0 ? B.unit(xw + extra_delay - 1) : U;
  const Eigen::MatrixXd X = step(plant_u);

  // 6. the outputs
  Eigen::MatrixXd Z(ClosedLoop::output_count, W);
  Z.row(ClosedLoop::y) = Y.row(0);
  Z.row(ClosedLoop::y_true) = Y.row(1);
  Z.row(ClosedLoop::u) = U;
  Z.row(ClosedLoop::du) = U - B.unit(xu);
  Z.row(ClosedLoop::yhat) = P.row(d);
  Z.row(ClosedLoop::xi) = xi;
  Z.row(ClosedLoop::y_sp) = B.unit(B.r(0));
  Z.row(ClosedLoop::e) = B.unit(B.r(0)) - Y.row(0);
  Z.row(ClosedLoop::e_true) = B.unit(B.r(0)) - Y.row(1);
  Z.row(ClosedLoop::pred) = Y.row(0) - (d > 0 ? B.unit(xq + d - 1) : Eigen::RowVectorXd(P.row(d)));

  cl.A = X.leftCols(Ns);
  cl.Br = X.middleCols(Ns, d + 2);
  cl.Bn = X.middleCols(Ns + d + 2, B.noises);
  cl.C = Z.leftCols(Ns);
  cl.Dr = Z.middleCols(Ns, d + 2);
  cl.Dn = Z.middleCols(Ns + d + 2, B.noises);
  cl.Bxi = X.col(B.load());
  cl.Dxi = Z.col(B.load());
  for (std::size_t k = 0; k < dist.size(); ++k)
    for (const auto& j : dist[k].jumps) {
      Eigen::VectorXd dx = Eigen::VectorXd::Zero(Ns);
      dx.segment(xd[k], dist[k].states()) = j.dx;
      cl.jumps.push_back({j.at, std::move(dx)});
    }
  std::stable_sort(cl.jumps.begin(), cl.jumps.end(), [](const auto& a, const auto& b) { return a.at < b.at; });
  // the disturbances' random starts, each block's factor in its rows
  std::vector<Eigen::MatrixXd> starts;
  Eigen::Index start_columns = 0;
  for (std::size_t k = 0; k < dist.size(); ++k) {
    starts.push_back(dist[k].initial_covariance.size() > 0 ? covariance_factor(dist[k].initial_covariance)
                                                           : Eigen::MatrixXd(dist[k].states(), 0));
    start_columns += starts.back().cols();
  }
  cl.X0 = Eigen::MatrixXd::Zero(Ns, start_columns);
  for (std::size_t k = 0, column = 0; k < dist.size(); column += static_cast<std::size_t>(starts[k].cols()), ++k)
    if (starts[k].cols() > 0)  // a block of no columns of a matrix of none: no data pointer to offset (UBSan)
      cl.X0.block(xd[k], static_cast<Eigen::Index>(column), dist[k].states(), starts[k].cols()) = starts[k];

  // the loop broken at the plant input: the plant driven by v
  const Eigen::MatrixXd Xo = step(B.unit(B.v()));
  const int Nl = cl.loop_states;
  OpenLoop ol;
  ol.A = Xo.topLeftCorner(Nl, Nl);
  ol.B = Xo.col(B.v()).head(Nl);
  ol.C = U.head(Nl);
  ol.D = U(B.v());
  out.open = std::move(ol);
  out.loop = std::move(cl);
  return out;
}

Eigen::MatrixXd shifted_real_form(const Eigen::MatrixXd& a, std::complex<double> lambda) {
  const Eigen::Index n = a.rows();
  const bool real = lambda.imag() == 0.0;
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(real ? n : 2 * n, real ? n : 2 * n);
  m.topLeftCorner(n, n) = a - lambda.real() * Eigen::MatrixXd::Identity(n, n);
  if (!real) {
    m.bottomRightCorner(n, n) = m.topLeftCorner(n, n);
    m.topRightCorner(n, n) = lambda.imag() * Eigen::MatrixXd::Identity(n, n);
    m.bottomLeftCorner(n, n) = -lambda.imag() * Eigen::MatrixXd::Identity(n, n);
  }
  return m;
}

ModeSide mode_side(const Eigen::MatrixXd& a, std::complex<double> lambda) {
  const double radius = std::abs(lambda);
  // far from the circle, rounding cannot have put it on the other side
  if (std::fabs(radius - 1.0) > 1e-6) return radius < 1.0 ? ModeSide::inside : ModeSide::outside;
  const Eigen::Index n = a.rows();
  const std::complex<double> mu = lambda / radius;
  const Eigen::BDCSVD<Eigen::MatrixXd> svd(shifted_real_form(a, mu));  // the smallest singular value of A − μI
  const double smallest = svd.singularValues().minCoeff();
  const double rounding = 64.0 * static_cast<double>(n) * std::numeric_limits<double>::epsilon() * std::max(1.0, a.norm());
  if (smallest <= rounding) return ModeSide::marginal;
  return radius < 1.0 ? ModeSide::inside : ModeSide::outside;
}

bool asymptotically_stable(const Eigen::MatrixXd& a, const std::vector<std::complex<double>>& eigenvalues) {
  for (const auto& l : eigenvalues)
    if (mode_side(a, l) != ModeSide::inside) return false;
  return true;
}

Eigen::MatrixXd observable_basis(const Eigen::MatrixXd& a, const Eigen::MatrixXd& c) {
  const Eigen::Index N = a.rows();
  const double tol = 1e-10 * std::max(1.0, a.cwiseAbs().rowwise().sum().maxCoeff());
  Eigen::MatrixXd basis(N, 0);
  Eigen::MatrixXd grow = c.transpose();
  grow /= std::max(1.0, grow.cwiseAbs().maxCoeff());
  for (Eigen::Index k = 0; k <= N && basis.cols() < N && grow.cols() > 0; ++k) {
    for (int pass = 0; pass < 2 && basis.cols() > 0; ++pass) grow -= basis * (basis.transpose() * grow);
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(grow, Eigen::ComputeThinU);
    Eigen::Index r = 0;
    while (r < svd.singularValues().size() && svd.singularValues()(r) > tol) ++r;
    if (r == 0) break;
    const Eigen::MatrixXd fresh = svd.matrixU().leftCols(r);
    Eigen::MatrixXd wider(N, basis.cols() + r);
    wider << basis, fresh;
    basis = std::move(wider);
    grow = a.transpose() * fresh;
  }
  return basis;
}

std::optional<ClosedLoop> observed_part(const ClosedLoop& cl) {
  const int Nl = cl.loop_states, N = cl.states(), Nd = N - Nl;
  if (Nl == 0 || (Nd > 0 && !cl.A.bottomLeftCorner(Nd, Nl).isZero(0.0))) return std::nullopt;
  const Eigen::MatrixXd All = cl.A.topLeftCorner(Nl, Nl);
  const Eigen::MatrixXd basis = observable_basis(All, cl.C.leftCols(Nl));
  const int r = static_cast<int>(basis.cols());
  if (r == 0 || r == Nl) return std::nullopt;
  // Claim a hidden part only where it is one to rounding: the outputs do not
  // see its complement, and the loop does not carry it into the seen part
  // (a badly scaled loop, e.g. a gain of 1e10, can blur the rank).
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(basis);
  const Eigen::MatrixXd full = qr.householderQ();
  const Eigen::MatrixXd hidden = full.rightCols(Nl - r);
  const Eigen::MatrixXd Cl = cl.C.leftCols(Nl);
  if ((Cl * hidden).norm() > 1e-8 * std::max(1e-300, Cl.norm()) ||
      (basis.transpose() * All * hidden).norm() > 1e-8 * std::max(1e-300, All.norm()))
    return std::nullopt;

  // x_o = Vᵀ x_loop; the disturbances' states as they are
  const int M = r + Nd;
  const auto on_states = [&](const Eigen::MatrixXd& m) {  // rows: [Vᵀ m_loop; m_dist]
    Eigen::MatrixXd out(M, m.cols());
    out.topRows(r) = basis.transpose() * m.topRows(Nl);
    out.bottomRows(Nd) = m.bottomRows(Nd);
    return out;
  };
  ClosedLoop o;
  o.A = Eigen::MatrixXd::Zero(M, M);
  o.A.topLeftCorner(r, r) = basis.transpose() * All * basis;
  o.A.topRightCorner(r, Nd) = basis.transpose() * cl.A.topRightCorner(Nl, Nd);
  o.A.bottomRightCorner(Nd, Nd) = cl.A.bottomRightCorner(Nd, Nd);
  o.Br = on_states(cl.Br);
  o.Bn = on_states(cl.Bn);
  o.Bxi = on_states(cl.Bxi);
  o.C.resize(cl.C.rows(), M);
  o.C.leftCols(r) = cl.C.leftCols(Nl) * basis;
  o.C.rightCols(Nd) = cl.C.rightCols(Nd);
  o.Dr = cl.Dr;
  o.Dn = cl.Dn;
  o.Dxi = cl.Dxi;
  o.noises = cl.noises;
  for (const auto& j : cl.jumps) o.jumps.push_back({j.at, on_states(j.dx)});
  o.X0 = on_states(cl.X0);
  o.loop_states = r;
  o.delay = cl.delay;
  o.blocks.push_back({"the loop as its outputs see it", 0, r});
  for (const auto& b : cl.blocks)
    if (b.offset >= Nl) o.blocks.push_back({b.name, b.offset - Nl + r, b.size});
  return o;
}

Eigen::MatrixXd deterministic_response(const ClosedLoop& loop, const Experiment& e) {
  const std::vector<double> sp = e.setpoint_trajectory();
  const long T = e.samples;
  const int R = loop.delay + 2, N = loop.states(), P = ClosedLoop::output_count;
  // row-major copies (row_products.hpp)
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> A = loop.A, Br = loop.Br, C = loop.C,
                                                                               Dr = loop.Dr;
  // after the last change of the exogenous inputs (the set point window
  // r(t) = y*(t … t+d+1), the jumps), a converged state stays where it is
  long last_event = 0;
  for (long t = 1; t < T + R - 1 && t < static_cast<long>(sp.size()); ++t)
    if (sp[static_cast<std::size_t>(t)] != sp[static_cast<std::size_t>(t - 1)]) last_event = t;
  for (const auto& j : loop.jumps) last_event = std::max(last_event, j.at);
  Eigen::MatrixXd z(T, P);
  std::vector<double> x(static_cast<std::size_t>(N), 0.0), next(static_cast<std::size_t>(N));
  std::size_t j = 0;
  int still = 0;  // samples in a row with x unchanged to rounding
  for (long t = 0; t < T; ++t) {
    for (; j < loop.jumps.size() && loop.jumps[j].at <= t; ++j)
      if (loop.jumps[j].at == t)
        for (int i = 0; i < N; ++i) x[static_cast<std::size_t>(i)] += loop.jumps[j].dx(i);
    // z(t) = C x + Dr r and x(t+1) = A x + Br r, each row summed over x and then over r
    const double* r = sp.data() + t;
    z.row(t).setZero();
    accumulate_row_products(C.data(), P, N, x.data(), 1, &z(t, 0), T);  // z is column-major: row t at stride T
    accumulate_row_products(Dr.data(), P, R, r, 1, &z(t, 0), T);
    std::fill(next.begin(), next.end(), 0.0);
    accumulate_row_products(A.data(), N, N, x.data(), 1, next.data(), 1);
    accumulate_row_products(Br.data(), N, R, r, 1, next.data(), 1);
    double change = 0.0, size = 0.0;
    for (int o = 0; o < N; ++o) {
      const double xo = next[static_cast<std::size_t>(o)];
      change = std::max(change, std::fabs(xo - x[static_cast<std::size_t>(o)]));
      size = std::max(size, std::fabs(xo));
    }
    x.swap(next);
    still = t > last_event && change <= 1e-16 * size ? still + 1 : 0;
    if (still >= 3) {  // the rest of the horizon is this sample again
      for (long u = t + 1; u < T; ++u) z.row(u) = z.row(t);
      break;
    }
  }
  return z;
}

}  // namespace delaylab
