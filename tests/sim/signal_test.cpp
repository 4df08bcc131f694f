#include "piezotune/sim/signal.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(SignalTest, ParsesEveryKindAndRoundTripsThroughText) {
  for (const char* text : {"sine:amplitude=5e-05,frequency=10", "step:height=5e-05",
                           "sweep:from=1,to=1000,points=30,amplitude=5e-05",
                           "multisine:amplitude=2,from=1,to=100,points=8",
                           "chirp:amplitude=1,from=1,to=50,duration=2"}) {
    const Signal s = ParseSignal(text, "test");
    EXPECT_EQ(s.ToString(), text);
  }
}

TEST(SignalTest, RejectsBadTextWithTheReason) {
  EXPECT_THAT([] { ParseSignal("sine:freq=1,amplitude=1", "--reference"); },
              ThrowsMessage<std::invalid_argument>(
                  HasSubstr("--reference 'sine:freq=1,amplitude=1': unknown key 'freq'")));
  EXPECT_THAT([] { ParseSignal("sine:frequency=1", "--reference"); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("missing key 'amplitude'")));
  EXPECT_THAT(
      [] { ParseSignal("sine:frequency=x,amplitude=1", "r"); },
      ThrowsMessage<std::invalid_argument>(HasSubstr("frequency = 'x' is not a finite number")));
  EXPECT_THAT([] { ParseSignal("sine:frequency=-1,amplitude=1", "r"); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("frequency > 0")));
  EXPECT_THAT([] { ParseSignal("square:height=1", "r"); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("unknown kind 'square'")));
  EXPECT_THAT([] { ParseSignal("sweep:from=10,to=1,points=3", "r"); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("to > from")));
  EXPECT_THAT([] { ParseSignal("sweep:from=1,to=10,points=2.5", "r"); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("whole number")));
}

// Derivatives are exact: compare with central differences of the value.
void ExpectConsistentDerivatives(const Signal& s, double t) {
  const double h = 1e-6;
  const auto c = s.Evaluate(t), p = s.Evaluate(t + h), m = s.Evaluate(t - h);
  const double scale = std::max({std::abs(c.rate), std::abs(c.acceleration) * h, 1e-12});
  EXPECT_NEAR((p.value - m.value) / (2 * h), c.rate, 1e-5 * scale + 1e-9);
  EXPECT_NEAR((p.rate - m.rate) / (2 * h), c.acceleration,
              1e-5 * std::max(std::abs(c.acceleration), 1e-9) + 1e-6);
}

TEST(SignalTest, DerivativesAreExact) {
  ExpectConsistentDerivatives(ParseSignal("sine:amplitude=5e-05,frequency=10", "t"), 0.0123);
  ExpectConsistentDerivatives(ParseSignal("chirp:amplitude=1,from=1,to=50,duration=2", "t"), 0.7);
  ExpectConsistentDerivatives(ParseSignal("multisine:amplitude=2,from=1,to=100,points=8", "t"),
                              0.31);
  const Signal sine = ParseSignal("sine:amplitude=5e-05,frequency=10", "t");
  EXPECT_NEAR(sine.peak_rate(), 2 * std::numbers::pi * 10 * 5e-5, 1e-15);
  EXPECT_DOUBLE_EQ(DefaultDuration(sine), 1.0);
  EXPECT_DOUBLE_EQ(DefaultDuration(ParseSignal("sine:amplitude=1,frequency=1", "t")), 10.0);
}

TEST(SignalTest, CubicSplineInterpolatesAndHasConsistentDerivatives) {
  std::vector<double> t, s;
  for (int i = 0; i <= 100; ++i) {
    t.push_back(i * 0.01);
    s.push_back(std::sin(2 * std::numbers::pi * t.back()));
  }
  const CubicSpline spline(t, s);
  for (int i = 0; i <= 100; ++i) EXPECT_NEAR(spline.Evaluate(t[i]).value, s[i], 1e-15);
  // A natural spline of a smooth function: within O(h^4) of it and of its derivative O(h^3).
  EXPECT_NEAR(spline.Evaluate(0.505).value, std::sin(2 * std::numbers::pi * 0.505), 1e-7);
  EXPECT_NEAR(spline.Evaluate(0.505).rate,
              2 * std::numbers::pi * std::cos(2 * std::numbers::pi * 0.505), 1e-4);
}

}  // namespace
}  // namespace piezotune
