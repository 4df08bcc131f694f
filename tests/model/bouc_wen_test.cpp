#include "piezotune/model/bouc_wen.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "piezotune/model/plant_parameters.hpp"

namespace piezotune {
namespace {

// Reference integration of dh/dv = A - B*s*h - C*|h| over a monotone jump with many
// small RK4 steps in v; the closed form must agree to near rounding.
double IntegrateJump(double h, double dv, double A, double B, double C) {
  constexpr int kSteps = 200000;
  const double s = dv > 0 ? 1.0 : -1.0;
  const double dw = dv / kSteps;
  auto f = [&](double hh) { return A - B * s * hh - C * std::abs(hh); };
  for (int i = 0; i < kSteps; ++i) {
    const double k1 = f(h), k2 = f(h + 0.5 * dw * k1), k3 = f(h + 0.5 * dw * k2),
                 k4 = f(h + dw * k3);
    h += dw / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return h;
}

TEST(BoucWenJumpTest, MatchesFineIntegrationOnBothBranchesAndAcrossZero) {
  const PlantParameters p;
  // Tolerance: RK4 with 2e5 steps has error far below 1e-15 m on these jumps; the
  // kink at h = 0 costs one step of first-order error, about dw*A*B ~ 1e-16 m.
  constexpr double kTolerance = 1e-13;  // [m]
  for (double h0 : {0.0, 3e-6, -3e-6, 9e-6, -9e-6}) {
    for (double dv : {0.5, -0.5, 4.0, -4.0, 20.0, -20.0}) {
      EXPECT_NEAR(BoucWenJump(h0, dv, p.A, p.B, p.C), IntegrateJump(h0, dv, p.A, p.B, p.C),
                  kTolerance)
          << "h0 = " << h0 << ", dv = " << dv;
    }
  }
}

TEST(BoucWenJumpTest, StaysPreciseWhenBApproachesAbsC) {
  // B - |C| = 1e-6 B: h_inf on the back branch is 1e6 times the saturation. The closed
  // form must not lose the result to cancellation (compare with fine integration).
  const double A = 3.08e-6, C = -0.2, B = 0.2 * (1 + 1e-6);
  for (double h0 : {5e-6, -5e-6})
    for (double dv : {0.3, -0.3, 3.0, -3.0})
      EXPECT_NEAR(BoucWenJump(h0, dv, A, B, C), IntegrateJump(h0, dv, A, B, C), 1e-14)
          << "h0 = " << h0 << ", dv = " << dv;
}

TEST(BoucWenJumpTest, SplitJumpsComposeExactly) {
  const PlantParameters p;
  // Rate independence: one jump of 7 V equals seven jumps of 1 V, also through h = 0.
  double h_split = -5e-6;
  for (int i = 0; i < 7; ++i) h_split = BoucWenJump(h_split, 1.0, p.A, p.B, p.C);
  EXPECT_NEAR(BoucWenJump(-5e-6, 7.0, p.A, p.B, p.C), h_split, 1e-18);
}

TEST(BoucWenJumpTest, SaturatesAtAOverBPlusC) {
  const PlantParameters p;
  const double limit = p.A / (p.B + p.C);  // 10.4 um for the paper's values
  EXPECT_NEAR(limit, 10.38e-6, 0.005e-6);  // docs/design.md "Plant": 10.4 um
  EXPECT_NEAR(BoucWenJump(0.0, 500.0, p.A, p.B, p.C), limit, 1e-15);
  EXPECT_NEAR(BoucWenJump(0.0, -500.0, p.A, p.B, p.C), -limit, 1e-15);
  // Never beyond the limit from inside, for any monotone input.
  double h = 0.0;
  for (int i = 0; i < 1000; ++i) {
    h = BoucWenJump(h, 0.1, p.A, p.B, p.C);
    ASSERT_LE(h, limit * (1 + 1e-12));
  }
}

TEST(BoucWenJumpTest, LoopClosesUnderPeriodicInput) {
  const PlantParameters p;
  // Drive v = 10 sin(2 pi k/N): each half cycle contracts
  // the distance to the periodic orbit by exp(-(B - |C|)*20 V) ~ 0.01, so by cycle 6 the loop
  // is closed to rounding.
  constexpr int kPerCycle = 400;
  double h = 0.0, v_prev = 0.0;
  std::vector<double> cycle2, cycle3;
  for (int k = 0; k < 8 * kPerCycle; ++k) {
    const double v = 10.0 * std::sin(2.0 * std::numbers::pi * k / kPerCycle);
    h = BoucWenJump(h, v - v_prev, p.A, p.B, p.C);
    v_prev = v;
    if (k / kPerCycle == 6) cycle2.push_back(h);
    if (k / kPerCycle == 7) cycle3.push_back(h);
  }
  double worst = 0.0, width = 0.0;
  for (int i = 0; i < kPerCycle; ++i) worst = std::max(worst, std::abs(cycle2[i] - cycle3[i]));
  // Loop width at v = 0: ascending (k = 0) vs descending (k = N/2) branch.
  width = std::abs(cycle3[0] - cycle3[kPerCycle / 2]);
  EXPECT_LT(worst, 1e-15);  // closed to rounding
  EXPECT_GT(width, 1e-6);   // and it is a real loop, not a line
}

}  // namespace
}  // namespace piezotune
