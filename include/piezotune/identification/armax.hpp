#pragma once
// ARMAX dynamics by prediction-error minimisation (docs/design.md, "Identification") and
// the map between the discrete polynomials and the continuous second-order dynamics a, b, dp.
//
// Model, in deviations from the rest before the record (q^-1: the unit delay):
//   A(q) dy_k = B(q) du_k + C(q) e_k,   dy = y - y_offset,  du = u - u_0,
//   A = 1 + a_1 q^-1 + ... + a_na q^-na
//   B = b_1 q^-nk + ... + b_nb q^-(nk+nb-1)
//   C = 1 + c_1 q^-1 + ... + c_nc q^-nc
// with dy, du and e zero before the record (the plant at rest). The prediction errors
//   e_k = dy_k + sum_i a_i dy_k-i - sum_j b_j du_k-nk-j+1 - sum_i c_i e_k-i
// are minimised over (a, b, c, y_offset per record) in Ceres, the C(q) recursion
// differentiated with Jets. Start: the least-squares ARX fit refined by instrumental
// variables (Steiglitz-McBride passes, consistent under output noise), with C = A (the
// output-error structure, exact for white measurement noise); C = 0 if that start does
// not converge.
//
// ZOH pole mapping (na = 2). a x'' + b x' + x = dp v has the poles
//   s_1,2 = (-b +- sqrt(b^2 - 4a)) / (2a);
// its exact ZOH discretisation has the poles z_i = exp(s_i Ts), so
//   A(q) = (1 - z_1 q^-1)(1 - z_2 q^-1):  a_1 = -(z_1 + z_2),  a_2 = z_1 z_2,
// and the static gain B(1)/A(1) = dp (ZOH keeps it). Inverse:
//   complex z (under-damped): sigma = -ln(a_2) / (2 Ts),  wd = acos(-a_1 / (2 sqrt(a_2))) / Ts,
//                             1/a = sigma^2 + wd^2,  b/a = 2 sigma;
//   real z_1, z_2 in (0, 1):  s_i = ln(z_i) / Ts,  1/a = s_1 s_2,  b/a = -(s_1 + s_2);
//   dp = (b_1 + ... + b_nb) / (1 + a_1 + a_2).
// It is one to one for stable poles with wd Ts < pi (a resonance below the Nyquist
// frequency, which acos guarantees); unstable poles or a real pole <= 0 have no
// continuous second-order counterpart and the conversion fails with the reason. With
// hysteresis in the record, dp is the record's small-signal static gain (dp minus the
// Bouc-Wen slope), not the plant's dp.

#include <Eigen/Core>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "piezotune/identification/fit_metrics.hpp"
#include "piezotune/io/csv.hpp"

namespace piezotune::identification {

inline constexpr int kMaxArmaxOrder = 8;

struct ArmaxOrders {
  int na = 2, nb = 2, nc = 2, nk = 1;
  void Validate() const;         // throws InputError "ArmaxOrders::na = 0. Violated ..."
  std::string ToString() const;  // "2,2,2,1"
  int num_coefficients() const { return na + nb + nc; }
};

// "na,nb,nc,nk"; throws InputError "<what> '<text>': ..." naming the problem.
ArmaxOrders ParseArmaxOrders(std::string_view text, std::string_view what);

struct ArmaxPolynomials {
  std::vector<double> a;  // a_1 .. a_na [-]
  std::vector<double> b;  // b_1 .. b_nb [m/V]
  std::vector<double> c;  // c_1 .. c_nc [-]
  int nk = 1;
  double sample_time = 0.0;  // [s]
};

// The exact ZOH discretisation of a x'' + b x' + x = dp v (na = nb = 2, nk = 1, no C),
// from the core's DiscretePlant (DiscreteTransferOf).
ArmaxPolynomials DiscretizeZoh(double a, double b, double dp, double sample_time);

struct ContinuousDynamics {
  bool valid = false;
  std::string reason;                 // why not, when !valid
  double a = 0.0, b = 0.0, dp = 0.0;  // [s^2], [s], [m/V]
  // Delta-method standard errors from the coefficient covariance; NaN without one.
  double a_std_error = 0.0, b_std_error = 0.0, dp_std_error = 0.0;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // of (a, b, dp), SI
};

// The inverse map above. `covariance`: of (a_1 .. a_na, b_1 .. b_nb) in SI, optional.
ContinuousDynamics ToContinuous(const ArmaxPolynomials& polynomials,
                                const Eigen::MatrixXd* covariance = nullptr);

struct ArmaxOptions {
  int max_iterations = 200;
};

struct ArmaxResult {
  ArmaxOrders orders;
  ArmaxPolynomials polynomials;
  std::vector<double> y_offsets;   // per record [m]
  std::vector<std::string> names;  // a1 .. b1 .. c1 ..
  std::vector<double> std_errors;  // of `names`, SI (NaN when the covariance failed)
  Eigen::MatrixXd covariance;      // of `names`, SI, scaled by the residual variance
  double noise_std = 0.0;          // std of e [m]
  ContinuousDynamics continuous;
  std::vector<FitMetrics> simulation;  // per record: free-run B/A du
  std::vector<FitMetrics> one_step;    // per record: y_hat_k|k-1 = y_k - e_k
  std::string termination;             // Ceres' termination message
  bool converged = false;
  int iterations = 0;
  double final_cost = 0.0;  // 0.5 sum e^2 in um^2
};

// Fits one ARMAX model to all records (one sample time; offsets per record).
// Throws InputError if the records disagree on the sample time or are too short.
ArmaxResult FitArmax(std::span<const Record> records, const ArmaxOrders& orders,
                     const ArmaxOptions& options = {});

// Predictions of a fitted model on a record with output offset y_offset.
std::vector<double> SimulateArmax(const ArmaxPolynomials& p, const Record& record, double y_offset);
std::vector<double> PredictArmaxOneStep(const ArmaxPolynomials& p, const Record& record,
                                        double y_offset);

}  // namespace piezotune::identification
