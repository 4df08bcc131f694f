// WithActuatorGain (model/plant_parameters.hpp) is the plant of k v: the open-loop
// response of the plant driven by k v equals that of WithActuatorGain(plant, k) driven by
// v, to rounding, with hysteresis and creep, for gains below and above 1.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "piezotune/model/plant_parameters.hpp"
#include "piezotune/sim/scenario.hpp"
#include "piezotune/sim/signal.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune {
namespace {

Trace OpenLoop(const PlantParameters& plant, const std::string& input) {
  Trace trace;
  const ScenarioResult r =
      SimulateScenario(OpenLoopScenario(plant, ParseSignal(input, "input"), 2e-4, 0.3), &trace);
  EXPECT_FALSE(r.diverged) << input;
  return trace;
}

void ExpectSameDeflection(const PlantParameters& plant, double k, const std::string& scaled,
                          const std::string& unscaled) {
  const Trace driven = OpenLoop(plant, scaled);
  const Trace gained = OpenLoop(WithActuatorGain(plant, k), unscaled);
  ASSERT_EQ(driven.size(), gained.size());
  ASSERT_GT(driven.size(), 1000u);
  double peak = 0.0;
  for (double x : driven.x) peak = std::max(peak, std::abs(x));
  ASSERT_GT(peak, 1e-6);  // micrometres of travel, so the hysteresis is exercised
  for (std::size_t i = 0; i < driven.size(); ++i)
    ASSERT_NEAR(gained.x[i], driven.x[i], 1e-12 * peak) << "k " << k << ", sample " << i;
}

TEST(ActuatorGainTest, ThePlantOfKTimesVIsWithActuatorGainDrivenByV) {
  const PlantParameters plant;  // the seed paper's plant
  ExpectSameDeflection(plant, 1.5, "sine:amplitude=3,frequency=10",
                       "sine:amplitude=2,frequency=10");
  ExpectSameDeflection(plant, 0.5, "sine:amplitude=2,frequency=10",
                       "sine:amplitude=4,frequency=10");
}

TEST(ActuatorGainTest, CreepIsScaledWithTheRest) {
  PlantParameters plant;
  plant.creep = {{0.02, 0.05 * plant.dp}, {0.2, 0.1 * plant.dp}};
  ExpectSameDeflection(plant, 1.25, "step:height=5,duration=0.3", "step:height=4,duration=0.3");
  ExpectSameDeflection(plant, 0.75, "sine:amplitude=3,frequency=5", "sine:amplitude=4,frequency=5");
  // Without the creep's gain scaled, the step's slow part would differ.
  PlantParameters creep_unscaled = WithActuatorGain(plant, 1.25);
  creep_unscaled.creep = plant.creep;
  const Trace driven = OpenLoop(plant, "step:height=5,duration=0.3");
  const Trace wrong = OpenLoop(creep_unscaled, "step:height=4,duration=0.3");
  EXPECT_GT(std::abs(driven.x.back() - wrong.x.back()), 1e-8);
}

TEST(ActuatorGainTest, ScalesTheActuatorsGainsAndNothingElse) {
  PlantParameters plant;
  plant.creep = {{0.02, 1e-7}};
  const PlantParameters g = WithActuatorGain(plant, 2.0);
  EXPECT_EQ(g.dp, 2.0 * plant.dp);
  EXPECT_EQ(g.A, 2.0 * plant.A);
  EXPECT_EQ(g.B, 2.0 * plant.B);
  EXPECT_EQ(g.C, 2.0 * plant.C);
  EXPECT_EQ(g.creep[0].k, 2.0 * plant.creep[0].k);
  EXPECT_EQ(g.creep[0].tau, plant.creep[0].tau);
  EXPECT_EQ(g.a, plant.a);
  EXPECT_EQ(g.b, plant.b);
  EXPECT_EQ(g.U.min, plant.U.min);  // the saturation acts on the command, before the gain
  EXPECT_EQ(g.U.max, plant.U.max);
}

}  // namespace
}  // namespace piezotune
