#include "piezotune/tuning/objective.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "piezotune/tuning/scenario_set.hpp"
#include "small_spec.hpp"

namespace piezotune {
namespace {

using testing_support::PaperModel;
using testing_support::SmallSpec;

// Table 2's 30 Hz column (docs/design.md "Reference numbers").
const GainSet kTable2At30Hz{6.0e3, 5.8e6, 6.5e3, 6.5e3, 0.4};

struct Fixture {
  TuningSpec spec = SmallSpec();
  ScenarioFactory factory{spec, PaperModel(), "m.json"};
  std::vector<Scenario> Robust(const GainSet& g, const Variant* variant = nullptr) const {
    return factory.Robust(spec.columns[0].reference, variant ? *variant : spec.variant, g);
  }
  Variant paper;  // the paper's form: eq. 23 as printed, n = 0, explicit Euler N = 20
};

TEST(ColumnObjectiveTest, WorstCaseCostAndViolationAreThoseOfOneBatch) {
  const Fixture f;
  const GainSet gains{50.0, 3e3, 300.0, 30.0, 0.01};
  const ColumnObjective objective(f.Robust(gains), {}, f.spec.objective,
                                  ColumnConstraints{10.0, {}}, 0.0, 1);
  const Evaluation e = objective.Evaluate(gains);

  const auto results = RunBatch(f.Robust(gains), {1});
  double worst = 0.0, max_u = 0.0;
  for (const ScenarioResult& r : results) {
    ASSERT_FALSE(r.diverged);
    worst = std::max(worst, r.metrics.max_error_percent);
    max_u = std::max(max_u, r.metrics.max_abs_u_cmd);
  }
  EXPECT_EQ(e.cost, worst);  // same runs, same arithmetic: bit-identical
  EXPECT_EQ(e.violation, max_u / 10.0 - 1.0);
  EXPECT_EQ(e.feasible, max_u <= 10.0);
  EXPECT_EQ(e.metrics.runs, 4);
  EXPECT_EQ(objective.samples_per_evaluation(), CountSamples(f.Robust(gains)));
}

TEST(ColumnObjectiveTest, AggregateRunsTakesTheWorstAndMeanWhereverTheWorstRunSits) {
  // Hand-made results, the worst run in the middle of the range and not the last: every
  // worst is a max over the runs, every mean the plain average of the hand values.
  const std::vector<Scenario> scenarios(5);
  std::vector<ScenarioResult> results(5);
  const double error[] = {9.0, 1.0, 5.0, 2.0, 8.0};  // run 0 is outside the range
  const double settling[] = {1.0, 3e-3, 7e-3, 2e-3, 1e-3};
  const double overshoot[] = {50.0, 1.0, 0.5, 4.0, 2.0};
  const double position[] = {9.0, 0.3, 0.1, 0.2, 0.05};
  const double u[] = {99.0, 4.0, 9.0, 3.0, 6.0};
  for (int i = 0; i < 5; ++i) {
    ScenarioMetrics& m = results[static_cast<std::size_t>(i)].metrics;
    m.max_error_percent = error[i];
    m.settling_time = settling[i];
    m.overshoot_percent = overshoot[i];
    m.observer_position_rms_percent = position[i];
    m.observer_convergence_time = 1e-3 * i;
    m.max_abs_u_cmd = u[i];
  }
  const AggregateMetrics a = AggregateRuns(scenarios, results, 1, 4);
  EXPECT_EQ(a.runs, 3);
  EXPECT_EQ(a.worst_error_percent, 5.0);
  EXPECT_EQ(a.worst_run, 2u);
  EXPECT_DOUBLE_EQ(a.mean_error_percent, (1.0 + 5.0 + 2.0) / 3.0);
  EXPECT_EQ(a.worst_settling_time, 7e-3);
  EXPECT_EQ(a.worst_overshoot_percent, 4.0);
  EXPECT_EQ(a.worst_position_estimate_rms_percent, 0.3);
  EXPECT_DOUBLE_EQ(a.worst_observer_convergence, 3e-3);
  EXPECT_EQ(a.max_abs_u_cmd, 9.0);
}

TEST(ColumnObjectiveTest, TheWorstRunIsTheFirstDivergedOneEvenWithLargerErrorsAfterIt) {
  // Run 1 diverges; run 2 has the largest finite error. The worst run (the plant a
  // verify names) is the diverged one, and the aggregate is infinite.
  const std::vector<Scenario> scenarios(4);
  std::vector<ScenarioResult> results(4);
  const double error[] = {1.0, 2.0, 7.0, 3.0};
  for (int i = 0; i < 4; ++i) {
    results[static_cast<std::size_t>(i)].metrics.max_error_percent = error[i];
    results[static_cast<std::size_t>(i)].metrics.max_abs_u_cmd = 1.0;
  }
  results[1].diverged = true;
  const AggregateMetrics a = AggregateRuns(scenarios, results, 0, 4);
  EXPECT_EQ(a.diverged, 1);
  EXPECT_EQ(a.worst_run, 1u);
  EXPECT_TRUE(std::isinf(a.worst_error_percent));
  // In parts, as an assessment folds them: the same.
  RunAggregator parts;
  for (std::size_t i = 0; i < 4; ++i) parts.Add(scenarios[i], results[i], i);
  EXPECT_EQ(parts.Result().worst_run, 1u);
}

TEST(ColumnObjectiveTest, MeanAggregateAveragesTheRuns) {
  const Fixture f;
  ObjectiveSpec mean = f.spec.objective;
  mean.aggregate = Aggregate::kMean;
  const GainSet gains{50.0, 3e3, 300.0, 30.0, 0.01};
  const Evaluation e =
      ColumnObjective(f.Robust(gains), {}, mean, ColumnConstraints{10.0, {}}, 0.0, 1)
          .Evaluate(gains);
  double sum = 0.0;
  for (const ScenarioResult& r : RunBatch(f.Robust(gains), {1})) sum += r.metrics.max_error_percent;
  EXPECT_NEAR(e.cost, sum / 4.0, 1e-12 * sum);
  EXPECT_LT(e.cost, e.metrics.worst_error_percent);
}

TEST(ColumnObjectiveTest, VoltageAboveTheLimitIsAViolationNotAClamp) {
  const Fixture f;
  // Table 2's 30 Hz gains in the paper's own form chatter far beyond 10 V at
  // Ts = 0.2 ms (docs/design.md "Reference numbers").
  const Evaluation e = ColumnObjective(f.Robust(kTable2At30Hz, &f.paper), {}, f.spec.objective,
                                       ColumnConstraints{10.0, {}}, 0.0, 1)
                           .Evaluate(kTable2At30Hz);
  EXPECT_FALSE(e.feasible);
  EXPECT_GT(e.metrics.max_abs_u_cmd, 10.0);
  EXPECT_DOUBLE_EQ(e.violation, std::min(e.metrics.max_abs_u_cmd / 10.0 - 1.0, kDivergedViolation));
}

// An amplifier range [u_min, u_max]: the constraint is on the signed extremes of u_cmd, the
// excess over the range's half-width. A range that holds every command passes whatever
// max |u_cmd| is; a unipolar one fails a command that goes negative.
TEST(ColumnObjectiveTest, ARangeConstrainsTheSignedExtremesOfTheCommand) {
  const Fixture f;
  const GainSet gains{50.0, 3e3, 300.0, 30.0, 0.01};
  const auto results = RunBatch(f.Robust(gains), {1});
  double lowest = 1e300, highest = -1e300;
  for (const ScenarioResult& r : results) {
    lowest = std::min(lowest, r.metrics.min_u_cmd);
    highest = std::max(highest, r.metrics.max_u_cmd);
  }
  ASSERT_LT(lowest, 0.0) << "a sine about zero commands both signs";
  for (const VoltageRange range :
       {VoltageRange(lowest - 1.0, highest + 2.0), VoltageRange(0.0, highest + 2.0),
        VoltageRange(lowest - 1.0, 0.5 * highest)}) {
    const Evaluation e =
        ColumnObjective(f.Robust(gains), {}, f.spec.objective, ColumnConstraints{range, {}}, 0.0, 1)
            .Evaluate(gains);
    EXPECT_EQ(e.metrics.min_u_cmd, lowest);
    EXPECT_EQ(e.metrics.max_u_cmd, highest);
    const double excess = std::max(highest - range.max, range.min - lowest);
    EXPECT_EQ(e.violation, excess / (0.5 * (range.max - range.min))) << range.text();
    EXPECT_EQ(e.feasible, range.min <= lowest && highest <= range.max) << range.text();
  }
}

TEST(ColumnObjectiveTest, DivergingRunsAreInfeasibleNotErrors) {
  const Fixture f;
  // Explicit Euler of the super-twisting terms with these gains is unstable.
  const GainSet wild{1e6, 1e10, 1e6, 1e6, 1e4};
  const auto scenarios = f.Robust(wild, &f.paper);
  const auto results = RunBatch(scenarios, {1});
  ASSERT_TRUE(std::any_of(results.begin(), results.end(), [](const ScenarioResult& r) {
    return r.diverged;
  })) << "precondition: these gains must make some run diverge";
  const Evaluation e =
      ColumnObjective(scenarios, {}, f.spec.objective, ColumnConstraints{10.0, {}}, 0.0, 1)
          .Evaluate(wild);
  EXPECT_FALSE(e.feasible);
  EXPECT_EQ(e.violation, kDivergedViolation);
  EXPECT_EQ(e.cost, kInfeasibleCost);
  EXPECT_GT(e.metrics.diverged, 0);
}

TEST(ColumnObjectiveTest, SettlingWeightCountsMillisecondsOnSteps) {
  const Fixture f;
  const SpecColumn& step = f.spec.columns[1];
  const GainSet gains{50.0, 3e3, 300.0, 30.0, 0.01};
  const auto scenarios = f.factory.Robust(step.reference, f.spec.variant, gains);
  const Evaluation e =
      ColumnObjective(scenarios, {}, step.objective, ColumnConstraints{10.0, {}}, 0.0, 1)
          .Evaluate(gains);
  ASSERT_TRUE(e.metrics.finite());
  const double settling = std::isfinite(e.metrics.worst_settling_time)
                              ? e.metrics.worst_settling_time
                              : scenarios[0].run_length();
  EXPECT_NEAR(e.cost, e.metrics.worst_error_percent + 1e3 * settling, 1e-9 * e.cost);
}

TEST(ColumnObjectiveTest, OvershootWeightCountsPercentOnSteps) {
  const Fixture f;
  const SpecColumn& step = f.spec.columns[1];
  ObjectiveSpec objective;
  objective.weights.error = 1.0;
  objective.weights.overshoot = 0.5;
  const GainSet gains{50.0, 3e3, 300.0, 30.0, 0.01};
  const auto scenarios = f.factory.Robust(step.reference, f.spec.variant, gains);
  const Evaluation e =
      ColumnObjective(scenarios, {}, objective, ColumnConstraints{10.0, {}}, 0.0, 1)
          .Evaluate(gains);
  ASSERT_TRUE(e.metrics.finite());
  ASSERT_TRUE(std::isfinite(e.metrics.worst_overshoot_percent));
  EXPECT_NEAR(e.cost, e.metrics.worst_error_percent + 0.5 * e.metrics.worst_overshoot_percent,
              1e-9 * e.cost);
  // On a sine the overshoot is not measured and the term is absent.
  const auto sines = f.Robust(gains);
  const Evaluation sine =
      ColumnObjective(sines, {}, objective, ColumnConstraints{10.0, {}}, 0.0, 1).Evaluate(gains);
  EXPECT_EQ(sine.cost, sine.metrics.worst_error_percent);
}

}  // namespace
}  // namespace piezotune
