#include <delaylab/linear.hpp>

#include <delaylab/errors.hpp>
#include <delaylab/plugin.hpp>

namespace delaylab {

Linearity Linearity::of(LinearRealization realization) {
  Linearity l;
  l.realization_ = std::move(realization);
  return l;
}

Linearity Linearity::none(std::string reason) {
  Linearity l;
  l.reason_ = std::move(reason);
  return l;
}

const LinearRealization& Linearity::realization() const {
  if (!realization_) throw Error("no linear realization: " + reason_);
  return *realization_;
}

std::vector<std::string> linear_inputs(PluginKind kind, int delay) {
  switch (kind) {
    case PluginKind::plant: return {"u", "xi"};
    case PluginKind::predictor: return {"y", "u"};
    case PluginKind::disturbance: return {};
    case PluginKind::controller: {
      std::vector<std::string> in;
      for (int i = 0; i <= delay + 1; ++i) in.push_back("y_sp[t+" + std::to_string(i) + "]");
      for (int i = 0; i <= delay; ++i) in.push_back("yhat[t+" + std::to_string(i) + "|t]");
      in.push_back("y");
      return in;
    }
  }
  return {};
}

std::vector<std::string> linear_outputs(PluginKind kind, int delay, const std::vector<std::string>& extra_signals) {
  switch (kind) {
    case PluginKind::plant: return {"y", "y_true"};
    case PluginKind::disturbance: return {"xi"};
    case PluginKind::controller: return {"u"};
    case PluginKind::predictor: {
      std::vector<std::string> out;
      for (int i = 0; i <= delay; ++i) out.push_back("yhat[t+" + std::to_string(i) + "|t]");
      out.insert(out.end(), extra_signals.begin(), extra_signals.end());
      return out;
    }
  }
  return {};
}

std::string check_realization(const LinearRealization& r, PluginKind kind, int delay,
                              const std::vector<std::string>& extra_signals) {
  const Eigen::Index n = r.A.rows();
  const Eigen::Index m = static_cast<Eigen::Index>(linear_inputs(kind, delay).size() + r.noises.size());
  const Eigen::Index p = static_cast<Eigen::Index>(linear_outputs(kind, delay, extra_signals).size());
  auto dims = [](const Eigen::MatrixXd& x) {
    return std::to_string(x.rows()) + "×" + std::to_string(x.cols());
  };
  auto want = [](Eigen::Index rows, Eigen::Index cols) { return std::to_string(rows) + "×" + std::to_string(cols); };
  if (r.A.cols() != n) return "A is " + dims(r.A) + ", not square";
  if (r.B.rows() != n || r.B.cols() != m)
    return "B is " + dims(r.B) + ", expected " + want(n, m) + " (states × (signal inputs + noises))";
  if (r.C.rows() != p || r.C.cols() != n) return "C is " + dims(r.C) + ", expected " + want(p, n) + " (outputs × states)";
  if (r.D.rows() != p || r.D.cols() != m) return "D is " + dims(r.D) + ", expected " + want(p, m);
  for (const Eigen::MatrixXd* x : {&r.A, &r.B, &r.C, &r.D})
    if (!x->allFinite()) return "a matrix has a non-finite entry";
  for (const auto& j : r.jumps) {
    if (j.at < 0) return "a jump at sample " + std::to_string(j.at) + " (must be ≥ 0)";
    if (j.dx.size() != n) return "a jump of " + std::to_string(j.dx.size()) + " states, the realization has " + std::to_string(n);
    if (!j.dx.allFinite()) return "a jump has a non-finite entry";
  }
  if (r.initial_covariance.size() > 0) {
    const Eigen::MatrixXd& p0 = r.initial_covariance;
    if (p0.rows() != n || p0.cols() != n) return "the initial covariance is " + dims(p0) + ", expected " + want(n, n);
    if (!p0.allFinite()) return "the initial covariance has a non-finite entry";
    if ((p0 - p0.transpose()).norm() > 1e-12 * std::max(1.0, p0.norm())) return "the initial covariance is not symmetric";
  }
  // measured / updated before u(t) exists: no feed-through from u
  if (kind == PluginKind::plant && !r.D.col(0).isZero(0.0))
    return "D feeds u(t) through to y(t), but the engine measures the plant before u(t) is computed";
  if (kind == PluginKind::predictor && !r.D.col(1).isZero(0.0))
    return "D feeds u(t) through to ŷ, but the engine updates the predictor before u(t) is computed";
  return {};
}

}  // namespace delaylab
