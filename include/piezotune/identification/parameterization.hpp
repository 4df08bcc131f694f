#pragma once
// The plant parameters in the solver's coordinates (docs/design.md, "Identification").
//
// Ceres needs O(1) unknowns: a ~ 4e-9 s^2 next to B ~ 0.26 1/V would wreck the trust
// region and the covariance. Each quantity is one parameter block of size 1, so that any
// subset can be held constant, with theta -> SI:
//
//   a, b, dp, A, tau_i   p = p_ref * exp(theta)             positive, theta = log(p/p_ref)
//   C                    C = C_scale * theta                C_scale = B_ref
//   B                    B = |C| + floor + B_margin_ref * exp(theta)     B > |C| always
//     (held B, free C:   C = (1 - kMinMarginFraction) * B * tanh(theta)  |C| < B always)
//   k_i                  k = k_scale * theta                k_scale = dp_ref
//
// p_ref are the initial values, so every theta starts at 0 (C and k_i at their scaled
// initial values). floor = kMinMarginFraction * B_ref (or half the start's margin if that
// is smaller) keeps B - |C| away from 0 without solver bounds (bounds make Ceres' trust
// region add gradient line searches, three Jacobians per step): the Bouc-Wen jump's back
// branch has the rate B - |C|, and its closed form cancels terms of size A/(B - |C|). The
// loop of B - |C| = 1e-4 B differs from the limit B = |C| by far less than any sensor
// resolves. The per-record offset and h0 are theta * L, L = LengthUnit(records), the
// length unit of the residuals too.
//
// Length unit. The plant's theta are free of units, but the offsets, h0 and residuals scale
// with the record's numbers: in a fixed unit, a record 1e6 times larger (the same numbers
// read as m instead of um) gave offset columns of J 1e8 times smaller than the plant's, and
// the covariance's eigenvalue cut dropped their direction. L = kLengthScale
// (1 um) times the power of 1000 that brings the records' output spread nearest to 10 L,
// so the solver sees spreads of 0.3 .. 300 in any unit: nm, um, mm, m read alike, and
// records of um strokes keep L = 1 um exactly.

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "piezotune/io/csv.hpp"
#include "piezotune/model/discrete_plant.hpp"
#include "piezotune/model/plant_parameters.hpp"

namespace piezotune::identification {

inline constexpr double kLengthScale = 1e-6;  // [m], the length unit of records of um strokes
inline constexpr int kMaxPlantUnknowns = 6 + 2 * kMaxCreepElements;
inline constexpr double kMinMarginFraction = 1e-4;  // B - |C| >= this * B_ref [-]

// The solver's length unit L for `records` [m] (header): kLengthScale * 1000^n, n the
// integer nearest to log1000(spread / (10 kLengthScale)), spread the RMS of y about each
// record's mean over all samples (max |y| for constant records; kLengthScale for zeros).
double LengthUnit(std::span<const Record> records);

// Names and units of the plant unknowns, in solver order: a b dp A B C tau1 k1 tau2 k2 ...
std::vector<std::string> PlantUnknownNames(int num_creep);
std::string UnitOf(const std::string& name);  // "s^2", "m/V", ...; offset/h0: "m"

class PlantParameterization {
 public:
  // `reference` gives p_ref, the scales and U. `c_within_fixed_b`: B is held at its
  // reference value while C is free (the tanh form above).
  PlantParameterization(const PlantParameters& reference, bool c_within_fixed_b);

  int size() const { return 6 + 2 * reference_.num_creep(); }
  const PlantParameters& reference() const { return reference_; }

  // theta of given SI parameters (same number of creep elements as the reference).
  std::vector<double> ToInternal(const PlantParameters& p) const;
  PlantParameters ToParameters(const std::vector<double>& theta) const;
  // d p_SI / d theta, size() x size() (diagonal except for B and C).
  Eigen::MatrixXd Jacobian(const std::vector<double>& theta) const;

  // Coefficients from the blocks theta[0..size()-1][0], in any scalar type.
  template <typename T>
  PlantCoefficients<T> Coefficients(const T* const* theta) const {
    using std::abs;
    using std::exp;
    using std::tanh;
    PlantCoefficients<T> c;
    c.a = T(reference_.a) * exp(theta[0][0]);
    c.b = T(reference_.b) * exp(theta[1][0]);
    c.dp = T(reference_.dp) * exp(theta[2][0]);
    c.A = T(reference_.A) * exp(theta[3][0]);
    if (c_within_fixed_b_) {
      c.B = T(reference_.B);
      c.C = T(1.0 - kMinMarginFraction) * c.B * tanh(theta[5][0]);
    } else {
      c.C = T(c_scale_) * theta[5][0];
      c.B = abs(c.C) + T(b_floor_) + T(b_margin_) * exp(theta[4][0]);
    }
    c.num_creep = reference_.num_creep();
    for (int i = 0; i < c.num_creep; ++i) {
      c.tau[i] = T(reference_.creep[i].tau) * exp(theta[6 + 2 * i][0]);
      c.k[i] = T(k_scale_) * theta[7 + 2 * i][0];
    }
    return c;
  }

 private:
  PlantParameters reference_;
  bool c_within_fixed_b_ = false;
  double c_scale_ = 1.0, b_floor_ = 0.0, b_margin_ = 1.0, k_scale_ = 1.0;
};

}  // namespace piezotune::identification
