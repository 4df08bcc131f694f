#include "piezotune/identification/fit_metrics.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace piezotune::identification {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(FitMetricsTest, PerfectModelScores100AndTheMeanScores0) {
  const std::vector<double> y = {1.0, 3.0, 2.0, 6.0};
  const FitMetrics perfect = ComputeFit(y, y);
  EXPECT_EQ(perfect.fit_percent, 100.0);
  EXPECT_EQ(perfect.rmse, 0.0);
  EXPECT_EQ(perfect.max_error, 0.0);
  const std::vector<double> mean(4, 3.0);
  EXPECT_NEAR(ComputeFit(y, mean).fit_percent, 0.0, 1e-12);
}

TEST(FitMetricsTest, FormulasOnAKnownExample) {
  const std::vector<double> y = {0.0, 2.0, 4.0, 6.0};      // mean 3, ||y - mean|| = sqrt(20)
  const std::vector<double> y_hat = {1.0, 2.0, 4.0, 4.0};  // errors -1, 0, 0, 2
  const FitMetrics m = ComputeFit(y, y_hat);
  EXPECT_NEAR(m.fit_percent, 100.0 * (1.0 - std::sqrt(5.0 / 20.0)), 1e-12);
  EXPECT_NEAR(m.rmse, std::sqrt(5.0 / 4.0), 1e-12);
  EXPECT_EQ(m.max_error, 2.0);
  EXPECT_EQ(m.samples, 4u);
  // From sample 2 on: y = {4, 6}, errors {0, 2}: fit = 1 - 2/sqrt(2) < 0.
  const FitMetrics tail = ComputeFit(y, y_hat, 2);
  EXPECT_NEAR(tail.fit_percent, 100.0 * (1.0 - 2.0 / std::sqrt(2.0)), 1e-12);
  EXPECT_EQ(tail.samples, 2u);
}

TEST(FitMetricsTest, ConstantRecordHasNoFitPercent) {
  const std::vector<double> y(5, 1.0), y_hat(5, 2.0);
  EXPECT_TRUE(std::isnan(ComputeFit(y, y_hat).fit_percent));
}

TEST(FitMetricsTest, RejectsMismatchedLengths) {
  const std::vector<double> y(5, 1.0), y_hat(4, 1.0);
  EXPECT_THAT([&] { ComputeFit(y, y_hat); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("5 samples")));
  EXPECT_THAT([&] { ComputeFit(y, y, 5); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("empty")));
}

}  // namespace
}  // namespace piezotune::identification
