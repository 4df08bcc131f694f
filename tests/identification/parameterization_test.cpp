#include "piezotune/identification/parameterization.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "piezotune/sim/random.hpp"

namespace piezotune::identification {
namespace {

PlantParameters Reference() {
  PlantParameters p;
  p.creep = {{0.3, 0.2e-6}};
  return p;
}

void ExpectSameParameters(const PlantParameters& x, const PlantParameters& y) {
  constexpr double kRelative = 1e-12;  // exp/log round trip in double
  EXPECT_NEAR(x.a, y.a, kRelative * y.a);
  EXPECT_NEAR(x.b, y.b, kRelative * y.b);
  EXPECT_NEAR(x.dp, y.dp, kRelative * y.dp);
  EXPECT_NEAR(x.A, y.A, kRelative * y.A);
  EXPECT_NEAR(x.B, y.B, kRelative * y.B);
  EXPECT_NEAR(x.C, y.C, kRelative * y.B);
  ASSERT_EQ(x.num_creep(), y.num_creep());
  for (int i = 0; i < x.num_creep(); ++i) {
    EXPECT_NEAR(x.creep[i].tau, y.creep[i].tau, kRelative * y.creep[i].tau);
    EXPECT_NEAR(x.creep[i].k, y.creep[i].k, kRelative * y.dp);
  }
}

TEST(ParameterizationTest, ReferenceMapsToZeroAndBack) {
  for (bool c_within_fixed_b : {false, true}) {
    const PlantParameterization map(Reference(), c_within_fixed_b);
    const std::vector<double> theta = map.ToInternal(Reference());
    for (int i = 0; i < 5; ++i) EXPECT_NEAR(theta[i], 0.0, 1e-15) << i;
    ExpectSameParameters(map.ToParameters(theta), Reference());
    PlantParameters other = Reference();
    other.a *= 1.7;
    other.C = -0.1;
    other.creep[0].k = -0.5e-6;
    if (!c_within_fixed_b) other.B = 0.4;
    ExpectSameParameters(map.ToParameters(map.ToInternal(other)), other);
  }
}

TEST(ParameterizationTest, AnyInternalPointIsAValidPlant) {
  Random random(7);
  for (bool c_within_fixed_b : {false, true}) {
    const PlantParameterization map(Reference(), c_within_fixed_b);
    for (int trial = 0; trial < 200; ++trial) {
      std::vector<double> theta(map.size());
      for (double& t : theta) t = 6.0 * (random.Uniform() - 0.5);
      const PlantParameters p = map.ToParameters(theta);
      EXPECT_GT(p.B, std::abs(p.C)) << "trial " << trial;
      EXPECT_NO_THROW(p.Validate()) << "trial " << trial;
    }
  }
}

TEST(ParameterizationTest, JacobianMatchesCentralDifferences) {
  const PlantParameterization map(Reference(), false);
  std::vector<double> theta = {0.1, -0.2, 0.05, 0.3, -0.4, 0.2, 0.1, 1.5};
  const Eigen::MatrixXd jacobian = map.Jacobian(theta);
  constexpr double kStep = 1e-6;
  auto values = [&](const std::vector<double>& t) {
    const PlantParameters p = map.ToParameters(t);
    return std::vector<double>{p.a, p.b, p.dp, p.A, p.B, p.C, p.creep[0].tau, p.creep[0].k};
  };
  for (int c = 0; c < map.size(); ++c) {
    std::vector<double> plus = theta, minus = theta;
    plus[c] += kStep;
    minus[c] -= kStep;
    const auto vp = values(plus), vm = values(minus);
    for (int r = 0; r < map.size(); ++r) {
      const double numeric = (vp[r] - vm[r]) / (2 * kStep);
      EXPECT_NEAR(jacobian(r, c), numeric, 1e-7 * std::abs(numeric) + 1e-20) << r << "," << c;
    }
  }
}

TEST(ParameterizationTest, NamesAndUnits) {
  EXPECT_EQ(PlantUnknownNames(1),
            (std::vector<std::string>{"a", "b", "dp", "A", "B", "C", "tau1", "k1"}));
  EXPECT_EQ(UnitOf("a"), "s^2");
  EXPECT_EQ(UnitOf("B"), "1/V");
  EXPECT_EQ(UnitOf("k1"), "m/V");
  EXPECT_EQ(UnitOf("offset"), "m");
}

TEST(ParameterizationTest, LengthUnitFollowsTheRecordsSpreadInStepsOf1000) {
  auto record = [](double amplitude, double level) {
    Record r;
    for (int k = 0; k < 100; ++k) r.y.push_back(level + amplitude * std::sin(0.1 * k));
    return r;
  };
  auto unit = [](const Record& r) { return LengthUnit(std::span<const Record>(&r, 1)); };
  EXPECT_EQ(unit(record(10e-6, 50e-6)), kLengthScale);  // um strokes: the former unit exactly
  EXPECT_EQ(unit(record(200e-6, 0.0)), kLengthScale);
  EXPECT_EQ(unit(record(10.0, 50.0)), 1.0);  // the same numbers read as m
  EXPECT_EQ(unit(record(10e-12, 0.0)), 1e-12);
  EXPECT_EQ(unit(record(0.0, 3e-3)), 1e-3);  // constant: its level
  EXPECT_EQ(unit(record(0.0, 0.0)), kLengthScale);
  EXPECT_EQ(LengthUnit({}), kLengthScale);
}

}  // namespace
}  // namespace piezotune::identification
