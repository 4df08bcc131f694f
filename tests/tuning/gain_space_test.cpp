#include "piezotune/tuning/gain_space.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// pow(10, log10(g)) returns g to within a few ulps.
constexpr double kRoundTripRelative = 1e-13;

TEST(GainSpaceTest, DimensionFollowsTheSpecChoices) {
  GainBounds bounds;
  EXPECT_EQ(GainSpace(bounds).dimension(), 5);
  bounds.lambda1_equals_lambda2 = true;
  EXPECT_EQ(GainSpace(bounds).dimension(), 4);
  bounds.theta_max = Range{1e-7, 1e-4};
  const GainSpace space(bounds);
  EXPECT_EQ(space.dimension(), 5);
  EXPECT_EQ(space.names(), (std::vector<std::string>{"log10_beta", "log10_alpha", "log10_lambda1",
                                                     "log10_gamma", "log10_theta_max"}));
  EXPECT_DOUBLE_EQ(space.lower().back(), -7.0);
  EXPECT_DOUBLE_EQ(space.upper().back(), -4.0);
}

TEST(GainSpaceTest, DecisionVectorIsLog10OfTheGains) {
  const GainSpace space{GainBounds{}};
  const GainSet g = space.ToGains({2.0, 5.0, 3.0, 4.0, -1.0});
  EXPECT_NEAR(g.beta, 1e2, 1e2 * kRoundTripRelative);
  EXPECT_NEAR(g.alpha, 1e5, 1e5 * kRoundTripRelative);
  EXPECT_NEAR(g.lambda1, 1e3, 1e3 * kRoundTripRelative);
  EXPECT_NEAR(g.lambda2, 1e4, 1e4 * kRoundTripRelative);
  EXPECT_NEAR(g.gamma, 0.1, 0.1 * kRoundTripRelative);
  EXPECT_TRUE(std::isinf(g.theta_max));
}

TEST(GainSpaceTest, RoundTripAndTiedLambdas) {
  GainBounds bounds;
  bounds.lambda1_equals_lambda2 = true;
  bounds.theta_max = Range{1e-7, 1e-3};
  const GainSpace space(bounds);
  const GainSet in{120.0, 2e3, 1.5e3, 999.0, 0.3, 2e-5};
  const GainSet out = space.ToGains(space.FromGains(in));
  EXPECT_NEAR(out.beta, in.beta, in.beta * kRoundTripRelative);
  EXPECT_NEAR(out.alpha, in.alpha, in.alpha * kRoundTripRelative);
  EXPECT_NEAR(out.lambda1, in.lambda1, in.lambda1 * kRoundTripRelative);
  EXPECT_EQ(out.lambda2, out.lambda1);  // tied: lambda2 is not a coordinate
  EXPECT_NEAR(out.gamma, in.gamma, in.gamma * kRoundTripRelative);
  EXPECT_NEAR(out.theta_max, in.theta_max, in.theta_max * kRoundTripRelative);
}

TEST(GainSpaceTest, FromGainsClampsIntoTheBounds) {
  GainBounds bounds;
  bounds.beta = {10.0, 100.0};
  const GainSpace space(bounds);
  EXPECT_DOUBLE_EQ(space.FromGains(GainSet{1e6, 1e3, 1e3, 1e3, 1.0})[0], 2.0);
  EXPECT_DOUBLE_EQ(space.FromGains(GainSet{1.0, 1e3, 1e3, 1e3, 1.0})[0], 1.0);
}

TEST(GainSpaceTest, RefusesNonPositiveBounds) {
  GainBounds bounds;
  bounds.gamma = {0.0, 1.0};
  EXPECT_THAT([&] { GainSpace{bounds}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("GainBounds::gamma.lower")));
}

}  // namespace
}  // namespace piezotune
