#pragma once
// The tuner's decision vector (docs/design.md "Tuning"): log10 of the gains,
//   x = log10(beta, alpha, lambda1, lambda2, gamma [, theta_max])
// with lambda2 left out when the spec ties lambda1 = lambda2, and theta_max only when
// the spec bounds it. Bounds come from the spec (GainBounds), in the same log10 units.
// With the internal model of the period (harmonics H > 0) the vector goes on with
// log10(harmonic_gain) and the H phases phi_1..phi_H [rad], these linear.

#include <string>
#include <vector>

#include "piezotune/control/gain_set.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune {

class GainSpace {
 public:
  // Throws InputError if a bound is not finite and positive.
  // harmonics: the column's Variant::harmonics (0: no internal model of the period).
  explicit GainSpace(const GainBounds& bounds, int harmonics = 0);

  int dimension() const { return static_cast<int>(names_.size()); }
  const std::vector<std::string>& names() const { return names_; }  // "log10_beta", ...
  const std::vector<double>& lower() const { return lower_; }
  const std::vector<double>& upper() const { return upper_; }
  std::vector<double> center() const;

  GainSet ToGains(const std::vector<double>& x) const;
  // The decision vector of a gain set, clamped into the bounds.
  std::vector<double> FromGains(const GainSet& gains) const;

 private:
  bool tied_lambdas_, has_theta_;
  int harmonics_;
  std::vector<std::string> names_;
  std::vector<double> lower_, upper_;
};

}  // namespace piezotune
