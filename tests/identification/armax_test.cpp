#include "piezotune/identification/armax.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "generated_records.hpp"
#include "piezotune/error.hpp"
#include "piezotune/identification/record_model.hpp"

namespace piezotune::identification {
namespace {

using testing::GenerateRecord;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// The round trip continuous -> ZOH -> continuous loses only rounding: the poles near
// z = 1 (Ts/sqrt(a) = 0.15 at 100 kHz) cost about 1/(1 - |z|) ~ 1e3 of double precision.
constexpr double kRoundTripTolerance = 1e-9;  // relative
// ARMAX from the step record gives the continuous a and b within 1%.
constexpr double kArmaxTolerance = 0.01;

TEST(ArmaxTest, ZohPoleMapRoundTripsUnderDampedAndOverDamped) {
  struct Case {
    double a, b, dp, ts;
  };
  for (const Case& c : {Case{4.4209e-9, 3.7378e-6, 6.8e-6, 1e-5},  // the paper, 100 kHz
                        Case{4.4209e-9, 3.7378e-6, 6.8e-6, 1e-4},  // 10 kHz, wd*Ts = 1.5
                        Case{1e-8, 5e-5, 5e-6, 2e-5},              // zeta = 0.25
                        Case{1e-8, 1e-3, 5e-6, 1e-5}}) {           // over-damped, real poles
    const ArmaxPolynomials p = DiscretizeZoh(c.a, c.b, c.dp, c.ts);
    ASSERT_EQ(p.a.size(), 2u);
    ASSERT_EQ(p.b.size(), 2u);
    const ContinuousDynamics back = ToContinuous(p);
    ASSERT_TRUE(back.valid) << back.reason;
    EXPECT_NEAR(back.a, c.a, kRoundTripTolerance * c.a);
    EXPECT_NEAR(back.b, c.b, kRoundTripTolerance * c.b);
    EXPECT_NEAR(back.dp, c.dp, kRoundTripTolerance * c.dp);
  }
}

TEST(ArmaxTest, ZohPolynomialsPredictThePlantsStepResponse) {
  // A(q) y = B(q) u from DiscretizeZoh against the core's DiscretePlant (hysteresis off).
  PlantParameters p;
  p.A = 1e-18;  // no hysteresis to speak of
  const Record r = GenerateRecord(p, "step:height=5,time=0.001", 1e-5, 0.01, 1, MeasurementModel{});
  const std::vector<double> y_armax = SimulateArmax(DiscretizeZoh(p.a, p.b, p.dp, 1e-5), r, 0.0);
  for (std::size_t k = 0; k < r.size(); ++k) ASSERT_NEAR(y_armax[k], r.y[k], 1e-15) << k;
}

TEST(ArmaxTest, ConversionFailsWithAReason) {
  ArmaxPolynomials unstable{{-1.9, 1.01}, {1e-8, 1e-8}, {}, 1, 1e-5};
  EXPECT_THAT(ToContinuous(unstable).reason, HasSubstr("unstable"));
  ArmaxPolynomials negative{{0.5, 0.06}, {1e-8, 1e-8}, {}, 1, 1e-5};  // z = -0.2, -0.3
  EXPECT_THAT(ToContinuous(negative).reason, HasSubstr("not both in (0, 1)"));
  ArmaxPolynomials third{{-1.0, 0.2, 0.01}, {1e-8}, {}, 1, 1e-5};
  EXPECT_THAT(ToContinuous(third).reason, HasSubstr("na = 2"));
}

TEST(ArmaxTest, StepRecordGivesContinuousDynamicsWithinOnePercent) {
  const PlantParameters p;
  const Record r = ReadRecord(PIEZOTUNE_SOURCE_DIR "/data/step_5V_100kHz.csv");
  const ArmaxResult result = FitArmax(std::span<const Record>(&r, 1), ArmaxOrders{});
  ASSERT_TRUE(result.continuous.valid) << result.continuous.reason;
  EXPECT_NEAR(result.continuous.a, p.a, kArmaxTolerance * p.a);
  EXPECT_NEAR(result.continuous.b, p.b, kArmaxTolerance * p.b);
  EXPECT_NEAR(result.continuous.a, p.a, 3.0 * result.continuous.a_std_error);
  EXPECT_NEAR(result.continuous.b, p.b, 3.0 * result.continuous.b_std_error);
  // The white-noise sensor makes the output-error structure exact: C(q) = A(q).
  EXPECT_NEAR(result.polynomials.c[0], result.polynomials.a[0], 0.05);
  EXPECT_NEAR(result.noise_std, 25e-9, 5e-9);  // 20 nm noise and 50 nm/sqrt(12) quantisation
  EXPECT_GT(result.simulation.front().fit_percent, 99.0);
  // With hysteresis in the record, dp is the small-signal gain: below the plant's dp.
  EXPECT_LT(result.continuous.dp, p.dp);
}

TEST(ArmaxTest, OtherResonanceAndOrders) {
  PlantParameters p;
  p.a = 1.0 / std::pow(2 * M_PI * 1200.0, 2);  // 1.2 kHz
  p.b = 2 * 0.05 * std::sqrt(p.a);             // zeta = 0.05
  const Record r = GenerateRecord(p, "step:height=-4,time=0.001", 1e-5, 0.03, 11);
  const ArmaxResult result = FitArmax(std::span<const Record>(&r, 1), ArmaxOrders{2, 2, 2, 1});
  ASSERT_TRUE(result.continuous.valid);
  EXPECT_NEAR(result.continuous.a, p.a, kArmaxTolerance * p.a);
  EXPECT_NEAR(result.continuous.b, p.b, kArmaxTolerance * p.b);
  // Without the noise model (nc = 0, ARX) the output noise biases the poles: the C(q)
  // recursion is what makes the ARMAX estimate consistent.
  const ArmaxResult arx = FitArmax(std::span<const Record>(&r, 1), ArmaxOrders{2, 2, 0, 1});
  EXPECT_EQ(arx.polynomials.c.size(), 0u);
  ASSERT_TRUE(arx.continuous.valid);
  EXPECT_GT(std::abs(arx.continuous.b - p.b), 3.0 * std::abs(result.continuous.b - p.b));
}

TEST(ArmaxTest, OrdersParseAndReportErrors) {
  const ArmaxOrders o = ParseArmaxOrders("3,2,1,4", "--armax");
  EXPECT_EQ(o.na, 3);
  EXPECT_EQ(o.nk, 4);
  EXPECT_EQ(o.ToString(), "3,2,1,4");
  EXPECT_THAT([] { ParseArmaxOrders("2,2,2", "--armax"); },
              ThrowsMessage<InputError>(HasSubstr("--armax '2,2,2': expected four integers")));
  EXPECT_THAT([] { ParseArmaxOrders("2,x,2,1", "--armax"); },
              ThrowsMessage<InputError>(HasSubstr("'x'")));
  EXPECT_THAT([] { ParseArmaxOrders("0,2,2,1", "--armax"); },
              ThrowsMessage<InputError>(HasSubstr("ArmaxOrders::na = 0. Violated constraint")));
}

TEST(ArmaxTest, RecordsMustShareTheSampleTime) {
  const PlantParameters p;
  const std::vector<Record> records = {GenerateRecord(p, "step:height=1", 1e-5, 0.005, 1),
                                       GenerateRecord(p, "step:height=1", 2e-5, 0.005, 2)};
  EXPECT_THAT([&] { FitArmax(records, ArmaxOrders{}); },
              ThrowsMessage<InputError>(HasSubstr("one sample time")));
}

}  // namespace
}  // namespace piezotune::identification
