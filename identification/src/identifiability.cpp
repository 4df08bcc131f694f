// Identifiability of identify's unknowns: relative standard errors from the sandwich
// covariance, null directions and their partners, and an aliased resonance.
#include "piezotune/internal/identification/identifiability.hpp"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <numeric>
#include <set>

#include "piezotune/error.hpp"
#include "piezotune/identification/parameterization.hpp"
#include "piezotune/internal/identification/output_error_fit.hpp"
#include "piezotune/internal/identification/start.hpp"
#include "piezotune/model/bouc_wen.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/parallel.hpp"

namespace piezotune::identification {

namespace {
constexpr double kMinOutputSpread = 1e-12;  // [m], scale of an offset on a constant record
// Unknowns with at least this weight in a null direction are named as confounded.
constexpr double kPartnerComponent = 0.1;
}  // namespace

std::string Join(const std::vector<std::string>& names, const char* separator) {
  std::string out;
  for (const auto& n : names) {
    if (!out.empty()) out += separator;
    out += n;
  }
  return out;
}

std::vector<double> UnknownScales(const PlantParameters& p, std::span<const Record> records) {
  std::vector<double> s = {p.a, p.b, p.dp, p.A, p.B, p.B};
  for (const auto& c : p.creep) {
    s.push_back(c.tau);
    s.push_back(p.dp);
  }
  for (const Record& r : records) {
    s.push_back(std::max(Spread(r.y), kMinOutputSpread));
    s.push_back(p.hysteresis_saturation());
  }
  return s;
}

// Degrees-of-freedom correction N / (N - p) of the score covariance.
double DofFactor(std::size_t n, std::size_t p) {
  return static_cast<double>(n) / std::max(1.0, static_cast<double>(n) - static_cast<double>(p));
}

// One pass of the identifiability test of the header over `set` (unknown indices), with
// the sandwich covariance (J'J)^-1 S (J'J)^-1 (output_error_fit.hpp). Returns the flagged
// unknowns, in the order found.
std::vector<Flag> FindUnidentifiable(OutputErrorFit& fit, std::vector<int> set,
                                     const std::vector<double>& scales) {
  std::vector<Flag> flags;
  if (set.empty()) return flags;
  Eigen::VectorXd residuals;
  const Eigen::MatrixXd jacobian = fit.Jacobian(set, &residuals);
  const Eigen::MatrixXd score_covariance =
      fit.ScoreCovariance(jacobian, residuals) * DofFactor(fit.num_residuals(), set.size());
  const Eigen::MatrixXd si = fit.SiJacobian();
  std::vector<int> columns(set.size());
  std::iota(columns.begin(), columns.end(), 0);
  while (!columns.empty()) {
    const int m = static_cast<int>(columns.size());
    Eigen::MatrixXd j(jacobian.rows(), m), meat(m, m);
    for (int c = 0; c < m; ++c) {
      j.col(c) = jacobian.col(columns[c]);
      for (int r = 0; r < m; ++r) meat(r, c) = score_covariance(columns[r], columns[c]);
    }
    const Eigen::MatrixXd information = j.transpose() * j;
    Eigen::VectorXd scale(m);
    int zero_column = -1;
    for (int c = 0; c < m; ++c) {
      scale(c) = std::sqrt(information(c, c));
      if (!(scale(c) > 0.0)) zero_column = c;
    }
    auto flag = [&](int c, std::string note) {
      flags.push_back({set[columns[c]], std::move(note)});
      columns.erase(columns.begin() + c);
    };
    if (zero_column >= 0) {
      flag(zero_column, "the output does not depend on it");
      continue;
    }
    const Eigen::MatrixXd normalized =
        scale.cwiseInverse().asDiagonal() * information * scale.cwiseInverse().asDiagonal();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(normalized);
    const double ratio = eigen.eigenvalues()(0) / eigen.eigenvalues()(m - 1);
    if (ratio < kRankTolerance) {
      const Eigen::VectorXd direction = eigen.eigenvectors().col(0);
      int worst = 0;
      direction.cwiseAbs().maxCoeff(&worst);
      std::vector<std::string> partners;
      for (int c = 0; c < m; ++c)
        if (c != worst && std::abs(direction(c)) > kPartnerComponent)
          partners.push_back(fit.name(set[columns[c]]));
      flag(worst, "J^T J singular (eigenvalue ratio " + FormatNumber(ratio) + ")" +
                      (partners.empty() ? "" : ", confounded with " + Join(partners)));
      continue;
    }
    // Sandwich covariance in theta, then SI by the delta method over these columns.
    const Eigen::MatrixXd bread = scale.cwiseInverse().asDiagonal() *
                                  normalized.ldlt().solve(Eigen::MatrixXd::Identity(m, m)) *
                                  scale.cwiseInverse().asDiagonal();
    const Eigen::MatrixXd covariance = bread * meat * bread;
    Eigen::MatrixXd g(m, m);
    for (int r = 0; r < m; ++r)
      for (int c = 0; c < m; ++c) g(r, c) = si(set[columns[r]], set[columns[c]]);
    const Eigen::MatrixXd covariance_si = g * covariance * g.transpose();
    int worst = -1;
    double worst_ratio = 1.0;
    for (int c = 0; c < m; ++c) {
      const double r = std::sqrt(std::max(0.0, covariance_si(c, c))) / scales[set[columns[c]]];
      if (!(r <= worst_ratio)) {
        worst_ratio = r;
        worst = c;
      }
    }
    if (worst >= 0) {
      flag(worst,
           "standard error " + FormatNumber(std::round(100.0 * worst_ratio)) + "% of its scale");
      continue;
    }
    break;
  }
  return flags;
}

// a and b when the model's resonance is above the Nyquist frequency of every record:
// the samples alias the resonance, and what the fit makes of a and b is not the plant's.
std::vector<Flag> UnresolvedResonance(const PlantParameters& p, std::span<const Record> records,
                                      const std::vector<bool>& free) {
  std::vector<Flag> flags;
  double fastest = records.front().sample_time;
  for (const Record& r : records) fastest = std::min(fastest, r.sample_time);
  const double resonance = p.natural_frequency() / (2.0 * std::numbers::pi);  // [Hz]
  const double nyquist = 0.5 / fastest;                                       // [Hz]
  if (resonance < nyquist) return flags;
  const std::string note = "the fitted resonance, " + FormatNumber(std::round(resonance)) +
                           " Hz, is above the Nyquist frequency of every record (at most " +
                           FormatNumber(nyquist) + " Hz): the samples alias it";
  if (free[0]) flags.push_back({0, note});
  if (free[1]) flags.push_back({1, note});
  return flags;
}

}  // namespace piezotune::identification
