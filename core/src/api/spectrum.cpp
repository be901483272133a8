#include <delaylab/spectrum.hpp>

#include <delaylab/errors.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <string>

namespace delaylab {

namespace {
void require_square(const Eigen::MatrixXd& a, const char* what) {
  if (a.rows() != a.cols())
    throw Error(std::string(what) + ": the matrix is " + std::to_string(a.rows()) + "×" + std::to_string(a.cols()) +
                ", not square");
}
}  // namespace

std::vector<std::complex<double>> eigenvalues(const Eigen::MatrixXd& a) {
  require_square(a, "eigenvalues");
  if (a.size() == 0) return {};
  const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(a, false).eigenvalues();
  return {ev.data(), ev.data() + ev.size()};
}

double spectral_radius(const std::vector<std::complex<double>>& eigenvalues) {
  double r = 0.0;
  for (const auto& z : eigenvalues) r = std::max(r, std::abs(z));
  return r;
}

double spectral_radius(const Eigen::MatrixXd& a) { return spectral_radius(eigenvalues(a)); }

Eigen::MatrixXd hessenberg_form(const Eigen::MatrixXd& a) {
  require_square(a, "Hessenberg form");
  if (a.size() == 0) return {};
  return Eigen::HessenbergDecomposition<Eigen::MatrixXd>(a).matrixH();
}

Eigen::VectorXd symmetric_eigenvalues(const Eigen::MatrixXd& a) {
  require_square(a, "symmetric eigenvalues");
  if (a.size() == 0) return {};
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(a, Eigen::EigenvaluesOnly).eigenvalues();
}

Eigen::MatrixXd covariance_factor(const Eigen::MatrixXd& p) {
  require_square(p, "covariance factor");
  if (p.size() == 0) return {};
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(p);
  return eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

}  // namespace delaylab
