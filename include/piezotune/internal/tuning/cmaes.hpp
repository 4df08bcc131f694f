#pragma once
// CMA-ES (internal to the tuner): Hansen's covariance matrix adaptation evolution strategy
// ("The CMA Evolution Strategy: A Tutorial", 2016, the (mu/mu_w, lambda) form with rank-one
// and rank-mu updates and cumulative step-size adaptation), written as ask and tell so
// that a generation of several instances is one simulator batch. It works in the unit cube
// [0, 1]^n (the tuner maps the log-gain box onto it); a sample outside is projected onto
// the cube and the projected point is both evaluated and used in the update.
//
// Ranking is by the caller (Deb's rules in the tuner: feasible points by cost, before
// infeasible ones by violation), so the constraint handling stays the objective's.
// Deterministic: the draws come from the instance's own Random stream.

#include <Eigen/Dense>
#include <cstdint>
#include <vector>

#include "piezotune/sim/random.hpp"

namespace piezotune::internal {

class CmaEs {
 public:
  // n dimensions, the start mean (in the cube), the initial step (cube units), the
  // population lambda (0: the default 4 + floor(3 ln n)) and the stream's seed.
  CmaEs(const Eigen::VectorXd& mean, double sigma, int lambda, std::uint64_t seed);

  int lambda() const { return lambda_; }
  int generation() const { return generation_; }
  double sigma() const { return sigma_; }
  const Eigen::VectorXd& mean() const { return mean_; }

  // The next generation's lambda points, in the cube.
  const std::vector<Eigen::VectorXd>& Ask();
  // `order` lists the indices of Ask's points, best first (all lambda of them).
  void Tell(const std::vector<int>& order);
  // The search has converged: its largest step along any principal axis, sigma *
  // sqrt(max eigenvalue of C), is below `tolerance` (cube units), or C lost its shape.
  bool Converged(double tolerance) const;

 private:
  void Decompose();

  int n_, lambda_, mu_;
  Eigen::VectorXd weights_;
  double mueff_, cc_, cs_, c1_, cmu_, damps_, chi_n_;
  Eigen::VectorXd mean_, pc_, ps_, eigenvalues_;
  Eigen::MatrixXd c_, b_, inverse_sqrt_c_;
  double sigma_;
  int generation_ = 0;
  bool degenerate_ = false;
  Random random_;
  std::vector<Eigen::VectorXd> points_;
};

}  // namespace piezotune::internal
