#include "piezotune/identification/record_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "generated_records.hpp"

namespace piezotune::identification {
namespace {

using testing::GenerateRecord;

// Same arithmetic as SimulateScenario (the same DiscretePlant steps from the same zero
// state), so only the last bits may differ.
constexpr double kExactTolerance = 1e-18;  // [m], 1e-13 of a 10 um deflection
// The difference-equation predictor re-associates the sums of the state-space step.
constexpr double kPredictorTolerance = 1e-15;  // [m]

PlantParameters CreepPlant() {
  PlantParameters p;
  p.creep = {{0.05, 0.4e-6}, {0.5, 0.2e-6}};
  return p;
}

double MaxAbsDifference(const std::vector<double>& x, const std::vector<double>& y) {
  double m = 0.0;
  for (std::size_t k = 0; k < x.size(); ++k) m = std::max(m, std::abs(x[k] - y[k]));
  return m;
}

TEST(RecordModelTest, SimulationReproducesANoiseFreeGeneratedRecord) {
  for (const PlantParameters& p : {PlantParameters{}, CreepPlant()}) {
    const Record r = GenerateRecord(p, "chirp:amplitude=8,from=1,to=2000,duration=0.05", 1e-5, 0.05,
                                    1, MeasurementModel{});
    const std::vector<double> y_hat = SimulateRecord(p, RecordState{}, r);
    EXPECT_LT(MaxAbsDifference(y_hat, r.y), kExactTolerance) << p.num_creep() << " creep elements";
  }
}

TEST(RecordModelTest, InputDelayMatchesTheSensorDelayOfAGeneratedRecord) {
  // From rest at 0 V, a sensor delay of d samples and an input delay of d samples give
  // the same output.
  const PlantParameters p;
  const Record r =
      GenerateRecord(p, "sine:amplitude=5,frequency=50", 1e-4, 0.05, 1, MeasurementModel{0, 0, 3});
  RecordState s;
  s.delay = 3;
  EXPECT_LT(MaxAbsDifference(SimulateRecord(p, s, r), r.y), kExactTolerance);
  s.delay = 2;
  EXPECT_GT(MaxAbsDifference(SimulateRecord(p, s, r), r.y), 1e-8);
}

TEST(RecordModelTest, OneStepPredictionOfNoiseFreeDataIsExact) {
  for (const PlantParameters& p : {PlantParameters{}, CreepPlant()}) {
    const Record r = GenerateRecord(p, "chirp:amplitude=8,from=1,to=3000,duration=0.02", 1e-5, 0.02,
                                    1, MeasurementModel{});
    EXPECT_LT(MaxAbsDifference(PredictRecordOneStep(p, RecordState{}, r), r.y), kPredictorTolerance)
        << p.num_creep() << " creep elements";
  }
}

TEST(RecordModelTest, OneStepPredictionUsesTheMeasurements) {
  // A wrong model: its free-run simulation drifts away, its one-step prediction is pulled
  // back by the measured outputs every sample.
  const PlantParameters truth;
  PlantParameters wrong = truth;
  wrong.dp *= 1.2;
  const Record r =
      GenerateRecord(truth, "sine:amplitude=5,frequency=200", 1e-5, 0.02, 1, MeasurementModel{});
  const double simulation = MaxAbsDifference(SimulateRecord(wrong, RecordState{}, r), r.y);
  const double one_step = MaxAbsDifference(PredictRecordOneStep(wrong, RecordState{}, r), r.y);
  EXPECT_GT(simulation, 1e-6);
  EXPECT_LT(one_step, 0.1 * simulation);
}

TEST(RecordModelTest, RestStateIsAnEquilibriumOfThePlant) {
  const PlantParameters p = CreepPlant();
  const auto c = PlantCoefficients<double>::FromParameters(p);
  PlantState<double> s = RestState(c, 3.0, 2e-6);
  const PlantState<double> start = s;
  const DiscretePlant<double> plant(c, 1e-4);
  for (int k = 0; k < 100; ++k) plant.Step(s, 3.0);
  // Rounding only, accumulated over 100 steps: 1e-12 of the deflection (m) and of the
  // velocity scale x/sqrt(a) (m/s).
  const double x_scale = std::abs(start.q[0]), v_scale = x_scale * p.natural_frequency();
  for (int i = 0; i < plant.num_linear_states(); ++i)
    EXPECT_NEAR(s.q[i], start.q[i], 1e-12 * (i == 1 ? v_scale : x_scale)) << i;
  EXPECT_EQ(s.h, start.h);
}

TEST(RecordModelTest, PlantInputSaturatesAndDelays) {
  Record r;
  r.u = {1.0, 12.0, -15.0, 2.0};
  EXPECT_EQ(PlantInput(r, 10.0, 0), (std::vector<double>{1.0, 10.0, -10.0, 2.0}));
  EXPECT_EQ(PlantInput(r, 10.0, 2), (std::vector<double>{1.0, 1.0, 1.0, 10.0}));
  EXPECT_THROW(PlantInput(r, 10.0, kMaxInputDelay + 1), std::invalid_argument);
}

}  // namespace
}  // namespace piezotune::identification
