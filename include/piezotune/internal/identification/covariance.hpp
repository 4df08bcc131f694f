#pragma once
// Internal: (J'J)^-1 of a least-squares problem, free of the scale of J's columns.
//
// ceres::Covariance (DENSE_SVD) forms J'J as it is and cuts eigenvalues below a fraction
// of the largest: with columns of different scale (an offset's against a plant gain's,
// 1e8 apart for a record in m of um-size numbers) the cut removes the direction
// of the small column and the variances depend on the units. Here the columns are scaled
// to unit norm first, D = diag(1/||J_i||), and
//   (J'J)^-1 = D ((J D)'(J D))^-1 D = D V S^-2 V' D,   J D = U S V'  (thin SVD),
// so the cut acts on the correlation structure only, and the SVD of J D never squares its
// condition number.

#include <Eigen/Dense>

namespace piezotune::identification {

// (J'J)^-1 as above, the pseudo-inverse where an eigenvalue of (J D)'(J D) is below
// `min_reciprocal_condition` of the largest (a zero column gives zero rows and columns).
// False when J has no columns, no non-zero entry or a non-finite one.
inline bool EquilibratedInverse(const Eigen::MatrixXd& jacobian, double min_reciprocal_condition,
                                Eigen::MatrixXd& out) {
  const Eigen::Index m = jacobian.cols();
  if (m == 0 || !jacobian.allFinite()) return false;
  Eigen::VectorXd d(m);
  for (Eigen::Index c = 0; c < m; ++c) {
    const double norm = jacobian.col(c).norm();
    d(c) = norm > 0.0 ? 1.0 / norm : 1.0;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(jacobian * d.asDiagonal(), Eigen::ComputeThinV);
  const Eigen::VectorXd& s = svd.singularValues();  // descending
  if (!(s(0) > 0.0)) return false;
  Eigen::VectorXd inverse_eigenvalues = Eigen::VectorXd::Zero(m);
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (s(i) * s(i) >= min_reciprocal_condition * s(0) * s(0))
      inverse_eigenvalues(i) = 1.0 / (s(i) * s(i));
  const Eigen::MatrixXd& v = svd.matrixV();
  out = d.asDiagonal() * (v * inverse_eigenvalues.asDiagonal() * v.transpose()) * d.asDiagonal();
  return out.allFinite();
}

}  // namespace piezotune::identification
