#include "piezotune/identification/parameterization.hpp"

#include <ceres/jet.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "piezotune/error.hpp"

namespace piezotune::identification {

double LengthUnit(std::span<const Record> records) {
  // Centre of the band of spreads that keep L = kLengthScale, in units of L [-].
  constexpr double kSpreadPerUnit = 10.0;
  constexpr int kMaxExponent = 100;  // |n|: L stays a normal double
  // Spread below this fraction of max |y|: rounding of the mean of a constant record [-].
  constexpr double kConstantSpread = 1e-12;
  double sum = 0.0, peak = 0.0;
  std::size_t count = 0;
  for (const Record& r : records) {
    if (r.y.empty()) continue;
    double mean = 0.0;
    for (double y : r.y) mean += y;
    mean /= static_cast<double>(r.y.size());
    for (double y : r.y) {
      sum += (y - mean) * (y - mean);
      peak = std::max(peak, std::abs(y));
    }
    count += r.y.size();
  }
  double spread = count > 0 ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
  if (!(spread > kConstantSpread * peak)) spread = peak;  // a constant record: its level
  if (!(spread > 0.0) || !std::isfinite(spread)) return kLengthScale;
  const double decades = std::log10(spread / (kSpreadPerUnit * kLengthScale));
  const int n =
      std::clamp(static_cast<int>(std::lround(decades / 3.0)), -kMaxExponent, kMaxExponent);
  // n = 0 returns the constant itself: records of um strokes keep their coordinates bit for
  // bit. Otherwise 10^k in one rounding (1e-6 * 1e6 in two need not be 1).
  if (n == 0) return kLengthScale;
  return std::pow(10.0, static_cast<double>(3 * n + std::lround(std::log10(kLengthScale))));
}

std::vector<std::string> PlantUnknownNames(int num_creep) {
  std::vector<std::string> names = {"a", "b", "dp", "A", "B", "C"};
  for (int i = 1; i <= num_creep; ++i) {
    const std::string index = std::to_string(i);
    names.push_back(
        std::string("tau").append(index));  // append: GCC 12 -Wrestrict false positive on "tau" + s
    names.push_back(std::string("k").append(index));
  }
  return names;
}

std::string UnitOf(const std::string& name) {
  if (name == "a") return "s^2";
  if (name == "b") return "s";
  if (name == "dp" || name == "A") return "m/V";
  if (name == "B" || name == "C") return "1/V";
  if (name.starts_with("tau")) return "s";
  if (name.starts_with("k")) return "m/V";
  return "m";  // offset, h0
}

PlantParameterization::PlantParameterization(const PlantParameters& reference,
                                             bool c_within_fixed_b)
    : reference_(reference), c_within_fixed_b_(c_within_fixed_b) {
  reference_.Validate();
  c_scale_ = reference_.B;
  const double margin = reference_.B - std::abs(reference_.C);
  b_floor_ = std::min(kMinMarginFraction * reference_.B, 0.5 * margin);
  b_margin_ = margin - b_floor_;
  k_scale_ = reference_.dp;
}

std::vector<double> PlantParameterization::ToInternal(const PlantParameters& p) const {
  if (p.num_creep() != reference_.num_creep())
    throw InputError("PlantParameterization: creep element count differs from the reference");
  std::vector<double> theta(size(), 0.0);
  theta[0] = std::log(p.a / reference_.a);
  theta[1] = std::log(p.b / reference_.b);
  theta[2] = std::log(p.dp / reference_.dp);
  theta[3] = std::log(p.A / reference_.A);
  if (c_within_fixed_b_) {
    theta[4] = 0.0;
    constexpr double kMaxTanh = 1.0 - 1e-12;  // atanh finite for a C at the edge
    theta[5] = std::atanh(
        std::clamp(p.C / ((1.0 - kMinMarginFraction) * reference_.B), -kMaxTanh, kMaxTanh));
  } else {
    theta[5] = p.C / c_scale_;
    theta[4] = std::log((p.B - std::abs(p.C) - b_floor_) / b_margin_);
  }
  for (int i = 0; i < p.num_creep(); ++i) {
    theta[6 + 2 * i] = std::log(p.creep[i].tau / reference_.creep[i].tau);
    theta[7 + 2 * i] = p.creep[i].k / k_scale_;
  }
  return theta;
}

PlantParameters PlantParameterization::ToParameters(const std::vector<double>& theta) const {
  std::vector<const double*> blocks(theta.size());
  for (std::size_t i = 0; i < theta.size(); ++i) blocks[i] = &theta[i];
  const PlantCoefficients<double> c = Coefficients(blocks.data());
  PlantParameters p = reference_;
  p.a = c.a;
  p.b = c.b;
  p.dp = c.dp;
  p.A = c.A;
  p.B = c.B;
  p.C = c.C;
  for (int i = 0; i < c.num_creep; ++i) p.creep[i] = {c.tau[i], c.k[i]};
  return p;
}

Eigen::MatrixXd PlantParameterization::Jacobian(const std::vector<double>& theta) const {
  using Jet = ceres::Jet<double, kMaxPlantUnknowns>;
  const int n = size();
  std::vector<Jet> values(n);
  std::vector<const Jet*> blocks(n);
  for (int i = 0; i < n; ++i) {
    values[i] = Jet(theta[i], i);
    blocks[i] = &values[i];
  }
  const PlantCoefficients<Jet> c = Coefficients(blocks.data());
  std::vector<const Jet*> out = {&c.a, &c.b, &c.dp, &c.A, &c.B, &c.C};
  for (int i = 0; i < c.num_creep; ++i) {
    out.push_back(&c.tau[i]);
    out.push_back(&c.k[i]);
  }
  Eigen::MatrixXd jacobian(n, n);
  for (int r = 0; r < n; ++r)
    for (int col = 0; col < n; ++col) jacobian(r, col) = out[r]->v[col];
  return jacobian;
}

}  // namespace piezotune::identification
