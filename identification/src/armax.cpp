#include "piezotune/identification/armax.hpp"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <complex>
#include <limits>
#include <memory>
#include <stdexcept>

#include "piezotune/error.hpp"
#include "piezotune/identification/parameterization.hpp"
#include "piezotune/identification/record_model.hpp"
#include "piezotune/internal/identification/covariance.hpp"
#include "piezotune/model/constraint.hpp"

namespace piezotune::identification {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kArmaxStride = 8;         // Jet width of the dynamic autodiff passes
constexpr int kInstrumentalPasses = 3;  // Steiglitz-McBride passes of the linear start
// Pseudo-inverse cut for the coefficient covariance: directions whose eigenvalue is below
// this fraction of the largest carry no information from the record.
constexpr double kCovarianceReciprocalCondition = 1e-14;
using ContinuousJet = ceres::Jet<double, 2 + kMaxArmaxOrder>;

// Records in the solver's units: y, offsets and b in `unit` (LengthUnit of the records:
// in a fixed unit the a and c columns of J scale with the record's numbers and the b
// columns do not), u as deviation from the rest input u_0 [V].
struct ScaledRecord {
  std::vector<double> y;   // y / unit
  std::vector<double> du;  // u - u_0
};

ScaledRecord Scale(const Record& r, double unit) {
  ScaledRecord s;
  s.y.resize(r.size());
  s.du.resize(r.size());
  for (std::size_t k = 0; k < r.size(); ++k) {
    s.y[k] = r.y[k] / unit;
    s.du[k] = r.u[k] - r.u[0];
  }
  return s;
}

// The prediction errors e_k (see the header) in scaled units, for any scalar.
template <typename T>
void ArmaxErrors(const ArmaxOrders& o, const T* a, const T* b, const T* c, const ScaledRecord& r,
                 const T& offset, T* e) {
  const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(r.y.size());
  auto dy = [&](std::ptrdiff_t k) { return k >= 0 ? T(r.y[k]) - offset : T(0.0); };
  for (std::ptrdiff_t k = 0; k < n; ++k) {
    T value = dy(k);
    for (int i = 1; i <= o.na; ++i) value += a[i - 1] * dy(k - i);
    for (int j = 1; j <= o.nb; ++j) {
      const std::ptrdiff_t lag = k - o.nk - j + 1;
      if (lag >= 0) value -= b[j - 1] * r.du[lag];
    }
    for (int i = 1; i <= o.nc; ++i)
      if (k - i >= 0) value -= c[i - 1] * e[k - i];
    e[k] = value;
  }
}

struct ArmaxResidual {
  ArmaxOrders orders;
  const ScaledRecord* record;

  template <typename T>
  bool operator()(T const* const* parameters, T* residuals) const {
    const T* theta = parameters[0];
    ArmaxErrors(orders, theta, theta + orders.na, theta + orders.na + orders.nb, *record,
                parameters[1][0], residuals);
    return std::isfinite(ScalarValue(residuals[record->y.size() - 1]));
  }
};

bool RootsInsideUnitCircle(const std::vector<double>& monic_tail) {
  const int n = static_cast<int>(monic_tail.size());
  if (n == 0) return true;
  Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(n, n);
  for (int j = 0; j < n; ++j) companion(0, j) = -monic_tail[j];
  for (int i = 1; i < n; ++i) companion(i, i - 1) = 1.0;
  const Eigen::VectorXcd roots = companion.eigenvalues();
  for (int i = 0; i < n; ++i)
    if (std::abs(roots(i)) >= 1.0) return false;
  return true;
}

// Mean of the outputs that cannot yet depend on an input change: the rest level.
double RestLevel(const ScaledRecord& r, int nk) {
  std::size_t first_change = r.du.size();
  for (std::size_t k = 0; k < r.du.size(); ++k)
    if (r.du[k] != 0.0) {
      first_change = k;
      break;
    }
  const std::size_t last =
      std::min(r.y.size(), first_change + static_cast<std::size_t>(std::max(nk, 1)));
  double sum = 0.0;
  for (std::size_t k = 0; k < last; ++k) sum += r.y[k];
  return last > 0 ? sum / static_cast<double>(last) : 0.0;
}

template <typename T>
struct ContinuousT {
  T a, b, dp;
};

// The inverse ZOH map of the header, on any scalar; returns false with a reason.
template <typename T>
bool ContinuousFromDiscrete(const T& a1, const T& a2, const T& b_sum, double ts,
                            ContinuousT<T>& out, std::string& reason) {
  using std::acos;
  using std::log;
  using std::sqrt;
  const double a1v = ScalarValue(a1), a2v = ScalarValue(a2);
  const double discriminant = a1v * a1v - 4.0 * a2v;
  T sigma2, inv_a;  // b/a and 1/a
  if (discriminant < 0.0) {
    if (!(a2v < 1.0)) {
      reason = "unstable complex poles (|z| = " + FormatNumber(std::sqrt(a2v)) + " >= 1)";
      return false;
    }
    const T r = sqrt(a2);
    const T sigma = -log(a2) / (2.0 * ts);
    const T wd = acos(-a1 / (2.0 * r)) / ts;
    inv_a = sigma * sigma + wd * wd;
    sigma2 = 2.0 * sigma;
  } else {
    const T root = sqrt(a1 * a1 - 4.0 * a2);
    const T z1 = (-a1 + root) / 2.0, z2 = (-a1 - root) / 2.0;
    const double z1v = ScalarValue(z1), z2v = ScalarValue(z2);
    if (!(z1v > 0.0 && z1v < 1.0 && z2v > 0.0 && z2v < 1.0)) {
      reason = "real poles z = " + FormatNumber(z1v) + ", " + FormatNumber(z2v) +
               " not both in (0, 1): no continuous second-order counterpart";
      return false;
    }
    const T s1 = log(z1) / ts, s2 = log(z2) / ts;
    inv_a = s1 * s2;
    sigma2 = -(s1 + s2);
  }
  const T static_denominator = T(1.0) + a1 + a2;
  if (!(ScalarValue(static_denominator) > 0.0) || !(ScalarValue(inv_a) > 0.0)) {
    reason = "A(1) = " + FormatNumber(ScalarValue(static_denominator)) + ": no static gain";
    return false;
  }
  out.a = T(1.0) / inv_a;
  out.b = sigma2 / inv_a;
  out.dp = b_sum / static_denominator;
  return true;
}

}  // namespace

void ArmaxOrders::Validate() const {
  detail::Require(na >= 1 && na <= kMaxArmaxOrder, "ArmaxOrders::na", na,
                  "1 <= na <= " + std::to_string(kMaxArmaxOrder));
  detail::Require(nb >= 1 && nb <= kMaxArmaxOrder, "ArmaxOrders::nb", nb,
                  "1 <= nb <= " + std::to_string(kMaxArmaxOrder));
  detail::Require(nc >= 0 && nc <= kMaxArmaxOrder, "ArmaxOrders::nc", nc,
                  "0 <= nc <= " + std::to_string(kMaxArmaxOrder));
  detail::Require(nk >= 0 && nk <= kMaxInputDelay, "ArmaxOrders::nk", nk,
                  "0 <= nk <= " + std::to_string(kMaxInputDelay));
}

std::string ArmaxOrders::ToString() const {
  return std::to_string(na) + "," + std::to_string(nb) + "," + std::to_string(nc) + "," +
         std::to_string(nk);
}

ArmaxOrders ParseArmaxOrders(std::string_view text, std::string_view what) {
  std::vector<int> values;
  std::size_t start = 0;
  const std::string prefix = std::string(what) + " '" + std::string(text) + "': ";
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string_view field = text.substr(start, comma - start);
    int value = 0;
    const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
    if (field.empty() || ec != std::errc() || ptr != field.data() + field.size())
      throw InputError(prefix + "expected four integers na,nb,nc,nk, got '" + std::string(field) +
                       "'");
    values.push_back(value);
    start = comma + 1;
  }
  if (values.size() != 4) throw InputError(prefix + "expected four integers na,nb,nc,nk");
  ArmaxOrders o{values[0], values[1], values[2], values[3]};
  try {
    o.Validate();
  } catch (const std::invalid_argument& e) {
    throw InputError(prefix + e.what());
  }
  return o;
}

ArmaxPolynomials DiscretizeZoh(double a, double b, double dp, double sample_time) {
  PlantParameters p;
  p.a = a;
  p.b = b;
  p.dp = dp;
  p.creep.clear();
  const DiscreteTransfer t = DiscreteTransferOf(p, sample_time);
  ArmaxPolynomials poly;
  poly.a = t.alpha;
  poly.b = t.beta_v;
  poly.nk = 1;
  poly.sample_time = sample_time;
  return poly;
}

ContinuousDynamics ToContinuous(const ArmaxPolynomials& p, const Eigen::MatrixXd* covariance) {
  ContinuousDynamics out;
  const int na = static_cast<int>(p.a.size()), nb = static_cast<int>(p.b.size());
  if (na != 2) {
    out.reason = "the continuous second-order map needs na = 2 (got " + std::to_string(na) + ")";
    return out;
  }
  if (nb > kMaxArmaxOrder) {
    out.reason = "nb > " + std::to_string(kMaxArmaxOrder);
    return out;
  }
  // Jets over (a_1, a_2, b_1 .. b_nb) give the delta-method gradient.
  const ContinuousJet a1(p.a[0], 0), a2(p.a[1], 1);
  ContinuousJet b_sum(0.0);
  for (int j = 0; j < nb; ++j) b_sum += ContinuousJet(p.b[j], 2 + j);
  ContinuousT<ContinuousJet> c;
  if (!ContinuousFromDiscrete(a1, a2, b_sum, p.sample_time, c, out.reason)) return out;
  out.valid = true;
  out.a = c.a.a;
  out.b = c.b.a;
  out.dp = c.dp.a;
  out.a_std_error = out.b_std_error = out.dp_std_error = kNaN;
  if (covariance && covariance->rows() == 2 + nb) {
    Eigen::MatrixXd g(3, 2 + nb);
    g.row(0) = c.a.v.head(2 + nb).transpose();
    g.row(1) = c.b.v.head(2 + nb).transpose();
    g.row(2) = c.dp.v.head(2 + nb).transpose();
    out.covariance = g * *covariance * g.transpose();
    out.a_std_error = std::sqrt(std::max(0.0, out.covariance(0, 0)));
    out.b_std_error = std::sqrt(std::max(0.0, out.covariance(1, 1)));
    out.dp_std_error = std::sqrt(std::max(0.0, out.covariance(2, 2)));
  }
  return out;
}

namespace {

void RequireArmaxRecords(std::span<const Record> records, const ArmaxOrders& orders) {
  if (records.empty()) throw InputError("ARMAX: no records");
  const double ts = records.front().sample_time;
  const std::size_t min_samples =
      static_cast<std::size_t>(4 * (orders.num_coefficients() + orders.nk) + 10);
  for (const Record& r : records) {
    if (std::abs(r.sample_time - ts) > 1e-9 * ts)
      throw InputError(
          r.file + ": ARMAX needs one sample time for all records: " + FormatNumber(r.sample_time) +
          " s here, " + FormatNumber(ts) + " s in " + records.front().file);
    if (r.size() < min_samples)
      throw InputError(r.file + ": ARMAX " + orders.ToString() + " needs at least " +
                       std::to_string(min_samples) + " samples, got " + std::to_string(r.size()));
  }
}

// The ARX regression target = phi (a, b) over every sample of every record, the outputs
// taken about the records' rest levels.
struct ArxRegression {
  std::vector<double> offsets;  // rest level of each record [unit]
  Eigen::MatrixXd phi;
  Eigen::VectorXd target;
};

ArxRegression ArxRegressionOf(const std::vector<ScaledRecord>& scaled, const ArmaxOrders& orders) {
  const int na = orders.na, nb = orders.nb;
  ArxRegression arx;
  std::size_t total = 0;
  for (const auto& s : scaled) {
    arx.offsets.push_back(RestLevel(s, orders.nk));
    total += s.y.size();
  }
  arx.phi.resize(total, na + nb);
  arx.target.resize(total);
  std::size_t row = 0;
  for (std::size_t r = 0; r < scaled.size(); ++r) {
    const auto& s = scaled[r];
    const auto n = static_cast<std::ptrdiff_t>(s.y.size());
    for (std::ptrdiff_t k = 0; k < n; ++k, ++row) {
      for (int i = 1; i <= na; ++i)
        arx.phi(row, i - 1) = k - i >= 0 ? -(s.y[k - i] - arx.offsets[r]) : 0.0;
      for (int j = 1; j <= nb; ++j) {
        const std::ptrdiff_t lag = k - orders.nk - j + 1;
        arx.phi(row, na + j - 1) = lag >= 0 ? s.du[lag] : 0.0;
      }
      arx.target(row) = s.y[k] - arx.offsets[r];
    }
  }
  return arx;
}

// The noise-free output x of A x = B du for the coefficients (a, b), zero before the record.
std::vector<double> NoiseFreeOutput(const ScaledRecord& s, const ArmaxOrders& orders,
                                    const Eigen::VectorXd& ab) {
  const int na = orders.na, nb = orders.nb;
  const auto n = static_cast<std::ptrdiff_t>(s.y.size());
  std::vector<double> x(n, 0.0);
  for (std::ptrdiff_t k = 0; k < n; ++k) {
    double value = 0.0;
    for (int i = 1; i <= na; ++i)
      if (k - i >= 0) value -= ab(i - 1) * x[k - i];
    for (int j = 1; j <= nb; ++j) {
      const std::ptrdiff_t lag = k - orders.nk - j + 1;
      if (lag >= 0) value += ab(na + j - 1) * s.du[lag];
    }
    x[k] = value;
  }
  return x;
}

// Refined instrumental variables (Steiglitz-McBride) from the ARX solution: instruments
// from the noise-free simulation of the current A, B. Consistent under output noise
// where ARX is not, so the PEM starts next to its optimum. The ARX solution when the
// refined A is unstable.
Eigen::VectorXd InstrumentalVariables(const std::vector<ScaledRecord>& scaled,
                                      const ArmaxOrders& orders, const ArxRegression& arx,
                                      const Eigen::VectorXd& arx_solution) {
  const int na = orders.na, nb = orders.nb;
  Eigen::VectorXd iv = arx_solution;
  std::vector<double> a_tail(na);
  for (int pass = 0; pass < kInstrumentalPasses; ++pass) {
    for (int i = 0; i < na; ++i) a_tail[i] = iv(i);
    if (!RootsInsideUnitCircle(a_tail)) break;
    Eigen::MatrixXd z(arx.phi.rows(), na + nb);
    std::size_t row = 0;
    for (const ScaledRecord& s : scaled) {
      const std::vector<double> x = NoiseFreeOutput(s, orders, iv);
      const auto n = static_cast<std::ptrdiff_t>(s.y.size());
      for (std::ptrdiff_t k = 0; k < n; ++k, ++row) {
        for (int i = 1; i <= na; ++i) z(row, i - 1) = k - i >= 0 ? -x[k - i] : 0.0;
        for (int j = 0; j < nb; ++j) z(row, na + j) = arx.phi(row, na + j);
      }
    }
    const Eigen::MatrixXd zt_phi = z.transpose() * arx.phi;
    const Eigen::VectorXd next = zt_phi.colPivHouseholderQr().solve(z.transpose() * arx.target);
    if (!next.allFinite()) break;
    iv = next;
  }
  for (int i = 0; i < na; ++i) a_tail[i] = iv(i);
  return RootsInsideUnitCircle(a_tail) ? iv : arx_solution;
}

// Starts of the prediction-error fit from the linear (a, b): C = A (the output-error
// structure), then C = 0 if that one fails.
std::vector<std::vector<double>> PredictionErrorStarts(const Eigen::VectorXd& linear,
                                                       const ArmaxOrders& orders) {
  const int na = orders.na, nb = orders.nb, nc = orders.nc;
  std::vector<std::vector<double>> starts;
  std::vector<double> start(orders.num_coefficients(), 0.0);
  for (int i = 0; i < na + nb; ++i) start[i] = linear(i);
  std::vector<double> c_tail(nc, 0.0);
  for (int i = 0; i < std::min(na, nc); ++i) c_tail[i] = linear(i);
  if (nc > 0 && RootsInsideUnitCircle(c_tail)) {
    std::copy(c_tail.begin(), c_tail.end(), start.begin() + na + nb);
    starts.push_back(start);
    std::fill(start.begin() + na + nb, start.end(), 0.0);
  }
  starts.push_back(start);  // C = 0
  return starts;
}

// One residual block per record over the coefficients `theta` and the record's offset.
void AddArmaxResiduals(ceres::Problem& problem, const std::vector<ScaledRecord>& scaled,
                       const ArmaxOrders& orders, std::vector<double>& theta,
                       std::vector<double>& offsets) {
  for (std::size_t r = 0; r < scaled.size(); ++r) {
    auto* cost = new ceres::DynamicAutoDiffCostFunction<ArmaxResidual, kArmaxStride>(
        new ArmaxResidual{orders, &scaled[r]});
    cost->AddParameterBlock(orders.num_coefficients());
    cost->AddParameterBlock(1);
    cost->SetNumResiduals(static_cast<int>(scaled[r].y.size()));
    problem.AddResidualBlock(cost, nullptr, theta.data(), &offsets[r]);
  }
}

ceres::Solver::Options PredictionErrorSolverOptions(int max_iterations) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = max_iterations;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.num_threads = 1;  // deterministic cost sums
  return so;
}

struct PredictionErrorFit {
  double cost = std::numeric_limits<double>::infinity();  // [unit^2]
  std::vector<double> theta, offsets;                     // b and offsets in unit
  ceres::Solver::Summary summary;
};

// The prediction-error fit from each start in turn, until one converges; the usable one
// of least cost. Throws InputError naming `file` when none is usable.
PredictionErrorFit FitPredictionError(const std::vector<ScaledRecord>& scaled,
                                      const ArmaxOrders& orders, const ArmaxOptions& options,
                                      const std::vector<std::vector<double>>& starts,
                                      const std::vector<double>& offsets, const std::string& file) {
  PredictionErrorFit best;
  for (const auto& initial : starts) {
    std::vector<double> theta = initial;
    std::vector<double> off = offsets;
    ceres::Problem problem;
    AddArmaxResiduals(problem, scaled, orders, theta, off);
    ceres::Solver::Summary summary;
    ceres::Solve(PredictionErrorSolverOptions(options.max_iterations), &problem, &summary);
    if (summary.IsSolutionUsable() && summary.final_cost < best.cost) {
      best.cost = summary.final_cost;
      best.theta = theta;
      best.offsets = off;
      best.summary = summary;
    }
    if (summary.termination_type == ceres::CONVERGENCE) break;  // the first start that converges
  }
  if (best.theta.empty()) throw InputError(file + ": ARMAX fit failed (no usable solution)");
  return best;
}

// The Jacobian of every unknown (coefficients, then the offsets), dense.
Eigen::MatrixXd DenseJacobian(ceres::Problem& problem, std::vector<double>& theta,
                              std::vector<double>& offsets) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks.push_back(theta.data());
  for (double& o : offsets) eo.parameter_blocks.push_back(&o);
  eo.apply_loss_function = false;
  eo.num_threads = 1;
  ceres::CRSMatrix crs;
  double cost = 0.0;
  problem.Evaluate(eo, &cost, nullptr, nullptr, &crs);
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int i = crs.rows[r]; i < crs.rows[r + 1]; ++i) jacobian(r, crs.cols[i]) = crs.values[i];
  return jacobian;
}

// The noise level and the covariance of (a, b, c) in SI, scaled by the residual
// variance: marginal over the offsets (the (a, b, c) block of the inverse over all).
void CoefficientCovariance(const std::vector<ScaledRecord>& scaled, const ArmaxOrders& orders,
                           const PredictionErrorFit& best, double unit, ArmaxResult& result) {
  const int p_count = orders.num_coefficients();
  std::size_t total = 0;
  for (const auto& s : scaled) total += s.y.size();
  ceres::Problem problem;
  std::vector<double> theta = best.theta, off = best.offsets;
  AddArmaxResiduals(problem, scaled, orders, theta, off);
  const double dof = static_cast<double>(total) - static_cast<double>(p_count + scaled.size());
  const double sigma2 = 2.0 * best.cost / std::max(dof, 1.0);  // unit^2
  result.noise_std = std::sqrt(sigma2) * unit;
  result.covariance = Eigen::MatrixXd::Constant(p_count, p_count, kNaN);
  result.std_errors.assign(p_count, kNaN);
  const Eigen::MatrixXd jacobian = DenseJacobian(problem, theta, off);
  Eigen::MatrixXd inverse;
  if (!EquilibratedInverse(jacobian, kCovarianceReciprocalCondition, inverse)) return;
  const Eigen::MatrixXd c = inverse.topLeftCorner(p_count, p_count);
  Eigen::VectorXd to_si = Eigen::VectorXd::Ones(p_count);
  for (int j = 0; j < orders.nb; ++j) to_si(orders.na + j) = unit;
  result.covariance = sigma2 * to_si.asDiagonal() * c * to_si.asDiagonal();
  for (int i = 0; i < p_count; ++i)
    result.std_errors[i] = std::sqrt(std::max(0.0, result.covariance(i, i)));
}

std::vector<std::string> CoefficientNames(const ArmaxOrders& orders) {
  std::vector<std::string> names;
  for (int i = 1; i <= orders.na; ++i) names.push_back("a" + std::to_string(i));
  for (int j = 1; j <= orders.nb; ++j) names.push_back("b" + std::to_string(j));
  for (int i = 1; i <= orders.nc; ++i) names.push_back("c" + std::to_string(i));
  return names;
}

// The polynomials in SI from the solver's coefficients (b in `unit`).
ArmaxPolynomials PolynomialsOf(const std::vector<double>& theta, const ArmaxOrders& orders,
                               double unit, double sample_time) {
  const int na = orders.na, nb = orders.nb;
  ArmaxPolynomials poly;
  poly.a.assign(theta.begin(), theta.begin() + na);
  for (int j = 0; j < nb; ++j) poly.b.push_back(theta[na + j] * unit);
  poly.c.assign(theta.begin() + na + nb, theta.end());
  poly.nk = orders.nk;
  poly.sample_time = sample_time;
  return poly;
}

}  // namespace

ArmaxResult FitArmax(std::span<const Record> records, const ArmaxOrders& orders,
                     const ArmaxOptions& options) {
  orders.Validate();
  RequireArmaxRecords(records, orders);
  const double unit = LengthUnit(records);  // [m]
  std::vector<ScaledRecord> scaled;
  for (const Record& r : records) scaled.push_back(Scale(r, unit));

  // The linear start: ARX by least squares, refined by instrumental variables.
  const ArxRegression arx = ArxRegressionOf(scaled, orders);
  const Eigen::VectorXd arx_solution = arx.phi.colPivHouseholderQr().solve(arx.target);
  const Eigen::VectorXd linear = InstrumentalVariables(scaled, orders, arx, arx_solution);
  const PredictionErrorFit best =
      FitPredictionError(scaled, orders, options, PredictionErrorStarts(linear, orders),
                         arx.offsets, records.front().file);

  ArmaxResult result;
  result.orders = orders;
  CoefficientCovariance(scaled, orders, best, unit, result);
  result.names = CoefficientNames(orders);
  result.polynomials = PolynomialsOf(best.theta, orders, unit, records.front().sample_time);
  for (double o : best.offsets) result.y_offsets.push_back(o * unit);

  const int ab_count = orders.na + orders.nb;
  const Eigen::MatrixXd ab_covariance = result.covariance.topLeftCorner(ab_count, ab_count);
  const bool have_covariance = std::isfinite(ab_covariance.sum());
  result.continuous = ToContinuous(result.polynomials, have_covariance ? &ab_covariance : nullptr);

  const ArmaxPolynomials& poly = result.polynomials;
  for (std::size_t r = 0; r < records.size(); ++r) {
    result.simulation.push_back(
        ComputeFit(records[r].y, SimulateArmax(poly, records[r], result.y_offsets[r])));
    result.one_step.push_back(
        ComputeFit(records[r].y, PredictArmaxOneStep(poly, records[r], result.y_offsets[r])));
  }
  result.termination = best.summary.message;
  result.converged = best.summary.termination_type == ceres::CONVERGENCE;
  result.iterations = static_cast<int>(best.summary.iterations.size());
  result.final_cost = best.cost * (unit / kLengthScale) * (unit / kLengthScale);  // um^2
  return result;
}

std::vector<double> SimulateArmax(const ArmaxPolynomials& p, const Record& record,
                                  double y_offset) {
  const double unit = LengthUnit(std::span<const Record>(&record, 1));
  const ScaledRecord s = Scale(record, unit);
  const auto n = static_cast<std::ptrdiff_t>(s.y.size());
  const int na = static_cast<int>(p.a.size()), nb = static_cast<int>(p.b.size());
  std::vector<double> dy(n, 0.0), y_hat(n);
  for (std::ptrdiff_t k = 0; k < n; ++k) {
    double value = 0.0;
    for (int i = 1; i <= na; ++i)
      if (k - i >= 0) value -= p.a[i - 1] * dy[k - i];
    for (int j = 1; j <= nb; ++j) {
      const std::ptrdiff_t lag = k - p.nk - j + 1;
      if (lag >= 0) value += p.b[j - 1] / unit * s.du[lag];
    }
    dy[k] = value;
    y_hat[k] = value * unit + y_offset;
  }
  return y_hat;
}

std::vector<double> PredictArmaxOneStep(const ArmaxPolynomials& p, const Record& record,
                                        double y_offset) {
  const double unit = LengthUnit(std::span<const Record>(&record, 1));
  const ScaledRecord s = Scale(record, unit);
  ArmaxOrders o{static_cast<int>(p.a.size()), static_cast<int>(p.b.size()),
                static_cast<int>(p.c.size()), p.nk};
  std::vector<double> b_scaled(p.b.size());
  for (std::size_t j = 0; j < p.b.size(); ++j) b_scaled[j] = p.b[j] / unit;
  std::vector<double> e(s.y.size());
  ArmaxErrors(o, p.a.data(), b_scaled.data(), p.c.data(), s, y_offset / unit, e.data());
  std::vector<double> y_hat(s.y.size());
  for (std::size_t k = 0; k < s.y.size(); ++k) y_hat[k] = record.y[k] - e[k] * unit;
  return y_hat;
}

}  // namespace piezotune::identification
