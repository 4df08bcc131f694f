#pragma once
// The model is equivariant in the length unit. With y' = factor * y the
// fit is the same plant with dp, A, k_i, offset and h0 (units m/V and m) times factor and
// a, b, B, C, tau_i unchanged, so every relative standard error must be the same. Held
// unknowns keep their start values and are not compared.

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "piezotune/identification/grey_box.hpp"

namespace piezotune::identification::testing {

// Estimated values agree to this fraction: the two fits take the same steps in theta.
inline constexpr double kEquivariantValueTolerance = 1e-6;
// Relative standard errors agree to this fraction (1%).
inline constexpr double kEquivariantErrorTolerance = 0.01;

inline void ExpectEstimatesEquivariant(const IdentificationResult& r,
                                       const IdentificationResult& scaled, double factor) {
  ASSERT_EQ(r.estimates.size(), scaled.estimates.size());
  int compared = 0;
  for (std::size_t i = 0; i < r.estimates.size(); ++i) {
    const ParameterEstimate& e = r.estimates[i];
    const ParameterEstimate& s = scaled.estimates[i];
    ASSERT_EQ(e.name, s.name);
    EXPECT_EQ(e.free && e.identifiable, s.free && s.identifiable) << e.name;
    if (!e.free) continue;  // held at a start value, which does not scale
    const double f = e.unit.starts_with("m") ? factor : 1.0;
    EXPECT_NEAR(s.value / f, e.value, kEquivariantValueTolerance * std::abs(e.value)) << e.name;
    if (!std::isfinite(e.std_error) || e.value == 0.0) {
      EXPECT_EQ(std::isfinite(e.std_error), std::isfinite(s.std_error)) << e.name;
      continue;
    }
    const double relative = e.std_error / std::abs(e.value);
    const double relative_scaled = s.std_error / std::abs(s.value);
    EXPECT_NEAR(relative_scaled / relative, 1.0, kEquivariantErrorTolerance)
        << e.name << ": relative standard error " << 100.0 * relative << "% against "
        << 100.0 * relative_scaled << "% with y times " << factor;
    ++compared;
  }
  EXPECT_GT(compared, 0);
}

}  // namespace piezotune::identification::testing
