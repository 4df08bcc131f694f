#include "piezotune/sim/feasibility.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "piezotune/model/bouc_wen.hpp"

namespace piezotune {
namespace {

constexpr double kTs = 2e-4;
// docs/design.md "Delay, amplifier range, feasibility"'s figures are given to 3 significant digits;
// the issue asks for 1 %.
constexpr double kBoundTolerance = 0.01;

Signal Sine(double frequency) {
  return ParseSignal("sine:amplitude=5e-05,frequency=" + std::to_string(frequency), "test");
}

// dp -10 %, A +10 %, B -10 % (with a, b at -10 % and C at +10 %: docs/design.md "Delay, amplifier
// range, feasibility" quotes 10.10 V for the step when C is at -10 % as well).
PlantParameters HardCorner() {
  PlantParameters p;
  p.a *= 0.9;
  p.b *= 0.9;
  p.dp *= 0.9;
  p.A *= 1.1;
  p.B *= 0.9;
  p.C *= 1.1;
  return p;
}

TEST(FeasibilityBoundTest, NominalPaperPlantNeeds886VoltsForA50MicronSine) {
  for (double f : {1.0, 10.0, 30.0}) {
    const Signal s = Sine(f);
    const FeasibilityBound b = InverseVoltageBound(PlantParameters{}, s, kTs, DefaultDuration(s));
    EXPECT_TRUE(b.solved);
    EXPECT_NEAR(b.peak_voltage, 8.86, kBoundTolerance * 8.86) << f << " Hz";
    EXPECT_GE(b.time_of_peak, s.period());  // measured after the first period
    std::printf("nominal, %g Hz: %.4f V at t = %.4f s\n", f, b.peak_voltage, b.time_of_peak);
  }
}

TEST(FeasibilityBoundTest, TheHardCornerExceedsTenVolts) {
  const PlantParameters p = HardCorner();
  for (double f : {1.0, 10.0, 30.0}) {
    const Signal s = Sine(f);
    const double bound = InverseVoltageBound(p, s, kTs, DefaultDuration(s)).peak_voltage;
    EXPECT_NEAR(bound, 10.22, kBoundTolerance * 10.22) << f << " Hz";
    std::printf("corner, %g Hz: %.4f V\n", f, bound);
  }
  const Signal step = ParseSignal("step:height=5e-05,duration=0.1", "test");
  const double bound = InverseVoltageBound(p, step, kTs, 0.1).peak_voltage;
  EXPECT_NEAR(bound, 10.08, kBoundTolerance * 10.08);
  std::printf("corner, step: %.4f V\n", bound);
}

// A step's bound is the static inverse: dp*u - h(u) = height with h the Bouc-Wen branch
// from rest, h(u) = A/(B+C)*(1 - exp(-(B+C)*u)) in closed form.
TEST(FeasibilityBoundTest, AStepNeedsTheStaticInverseOfItsHeight) {
  const PlantParameters p;
  const Signal step = ParseSignal("step:height=4e-05,duration=0.02", "test");
  const double u = InverseVoltageBound(p, step, kTs, 0.02).peak_voltage;
  const double k = p.B + p.C;
  const double h = p.A / k * (1.0 - std::exp(-k * u));
  EXPECT_NEAR(p.dp * u - h, 4e-5, 1e-15);
}

// With a faster sine the inertia and damping add to the bound: a*xd'' + b*xd' grows
// with the frequency. Without hysteresis (A -> 0) the bound of a sine is the peak of
// |xd + b xd' + a xd''|/dp = amplitude*|1 - a w^2 + i b w|/dp.
TEST(FeasibilityBoundTest, WithoutHysteresisASineNeedsTheInverseFrequencyResponse) {
  PlantParameters p;
  p.A = 1e-15;
  const double f = 500.0, w = 2.0 * 3.14159265358979323846 * f;
  const Signal s = ParseSignal("sine:amplitude=5e-05,frequency=500", "test");
  const double ts = 1e-6;  // fine sampling so the sampled peak is the continuous one
  const double bound = InverseVoltageBound(p, s, ts, 4.0 / f).peak_voltage;
  const double exact = 5e-5 * std::hypot(1.0 - p.a * w * w, p.b * w) / p.dp;
  EXPECT_NEAR(bound, exact, 1e-4 * exact);
}

// The signed extremes: without hysteresis an offset sine needs
// (offset -+ amplitude*|1 - a w^2 + i b w|)/dp, and the peak is the larger magnitude.
TEST(FeasibilityBoundTest, AnOffsetSineNeedsItsRangeOfVoltagesNotJustAPeak) {
  PlantParameters p;
  p.A = 1e-15;
  const double f = 200.0, w = 2.0 * 3.14159265358979323846 * f;
  const Signal s = ParseSignal("sine:amplitude=2e-05,frequency=200,offset=3.4e-05", "test");
  const FeasibilityBound b = InverseVoltageBound(p, s, 1e-6, 4.0 / f);
  const double swing = 2e-5 * std::hypot(1.0 - p.a * w * w, p.b * w) / p.dp, middle = 3.4e-5 / p.dp;
  EXPECT_NEAR(b.min_voltage, middle - swing, 1e-4 * swing);
  EXPECT_NEAR(b.max_voltage, middle + swing, 1e-4 * swing);
  EXPECT_EQ(b.peak_voltage, std::max(std::abs(b.min_voltage), std::abs(b.max_voltage)));
  EXPECT_GT(b.min_voltage, 0.0);  // all of it inside a unipolar amplifier's range
  EXPECT_TRUE(VoltageRange(0.0, 10.0).contains(b.min_voltage, b.max_voltage));
  EXPECT_FALSE(VoltageRange(b.min_voltage + 0.1, 10.0).contains(b.min_voltage, b.max_voltage));
  EXPECT_FALSE(VoltageRange(0.0, b.max_voltage - 0.1).contains(b.min_voltage, b.max_voltage));
}

}  // namespace
}  // namespace piezotune
