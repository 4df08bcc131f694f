#include "piezotune/internal/tuning/cmaes.hpp"

#include <algorithm>
#include <cmath>

namespace piezotune::internal {

namespace {

constexpr double kMinEigenvalue = 1e-300;  // below it C has lost a direction (degenerate)
constexpr double kMaxSigma = 1.0;          // a step beyond the cube's width explores nothing more

}  // namespace

CmaEs::CmaEs(const Eigen::VectorXd& mean, double sigma, int lambda, std::uint64_t seed)
    : n_(static_cast<int>(mean.size())), mean_(mean), sigma_(sigma), random_(seed) {
  const double n = n_;
  lambda_ = lambda > 0 ? lambda : 4 + static_cast<int>(std::floor(3.0 * std::log(n)));
  mu_ = lambda_ / 2;
  weights_.resize(mu_);
  for (int i = 0; i < mu_; ++i) weights_[i] = std::log((lambda_ + 1) / 2.0) - std::log(i + 1.0);
  weights_ /= weights_.sum();
  mueff_ = 1.0 / weights_.squaredNorm();
  cc_ = (4.0 + mueff_ / n) / (n + 4.0 + 2.0 * mueff_ / n);
  cs_ = (mueff_ + 2.0) / (n + mueff_ + 5.0);
  c1_ = 2.0 / ((n + 1.3) * (n + 1.3) + mueff_);
  cmu_ =
      std::min(1.0 - c1_, 2.0 * (mueff_ - 2.0 + 1.0 / mueff_) / ((n + 2.0) * (n + 2.0) + mueff_));
  damps_ = 1.0 + 2.0 * std::max(0.0, std::sqrt((mueff_ - 1.0) / (n + 1.0)) - 1.0) + cs_;
  chi_n_ = std::sqrt(n) * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
  pc_ = Eigen::VectorXd::Zero(n_);
  ps_ = Eigen::VectorXd::Zero(n_);
  c_ = Eigen::MatrixXd::Identity(n_, n_);
  Decompose();
}

void CmaEs::Decompose() {
  c_ = 0.5 * (c_ + c_.transpose()).eval();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(c_);
  b_ = eigen.eigenvectors();
  eigenvalues_ = eigen.eigenvalues();
  degenerate_ = eigen.info() != Eigen::Success || !eigenvalues_.allFinite() ||
                eigenvalues_.minCoeff() < kMinEigenvalue;
  if (degenerate_) eigenvalues_ = eigenvalues_.cwiseMax(kMinEigenvalue);
  inverse_sqrt_c_ = b_ * eigenvalues_.cwiseSqrt().cwiseInverse().asDiagonal() * b_.transpose();
}

const std::vector<Eigen::VectorXd>& CmaEs::Ask() {
  points_.assign(static_cast<std::size_t>(lambda_), Eigen::VectorXd(n_));
  const Eigen::VectorXd scale = eigenvalues_.cwiseSqrt();
  for (Eigen::VectorXd& x : points_) {
    Eigen::VectorXd z(n_);
    for (int i = 0; i < n_; ++i) z[i] = random_.Normal();
    x = (mean_ + sigma_ * (b_ * scale.cwiseProduct(z))).cwiseMax(0.0).cwiseMin(1.0);
  }
  return points_;
}

void CmaEs::Tell(const std::vector<int>& order) {
  const Eigen::VectorXd old = mean_;
  mean_.setZero();
  for (int i = 0; i < mu_; ++i)
    mean_ += weights_[i] * points_[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])];
  const Eigen::VectorXd step = (mean_ - old) / sigma_;
  ps_ = (1.0 - cs_) * ps_ + std::sqrt(cs_ * (2.0 - cs_) * mueff_) * (inverse_sqrt_c_ * step);
  const double ps_norm = ps_.norm();
  const bool hsig =
      ps_norm / std::sqrt(1.0 - std::pow(1.0 - cs_, 2.0 * (generation_ + 1))) / chi_n_ <
      1.4 + 2.0 / (n_ + 1.0);
  pc_ = (1.0 - cc_) * pc_ + (hsig ? std::sqrt(cc_ * (2.0 - cc_) * mueff_) : 0.0) * step;
  Eigen::MatrixXd rank_mu = Eigen::MatrixXd::Zero(n_, n_);
  for (int i = 0; i < mu_; ++i) {
    const Eigen::VectorXd y =
        (points_[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])] - old) / sigma_;
    rank_mu += weights_[i] * y * y.transpose();
  }
  c_ = (1.0 - c1_ - cmu_) * c_ +
       c1_ * (pc_ * pc_.transpose() + (hsig ? 0.0 : cc_ * (2.0 - cc_)) * c_) + cmu_ * rank_mu;
  sigma_ = std::min(sigma_ * std::exp((cs_ / damps_) * (ps_norm / chi_n_ - 1.0)), kMaxSigma);
  ++generation_;
  Decompose();
}

bool CmaEs::Converged(double tolerance) const {
  return degenerate_ || !std::isfinite(sigma_) ||
         sigma_ * std::sqrt(eigenvalues_.maxCoeff()) < tolerance;
}

}  // namespace piezotune::internal
