#include "piezotune/tuning/assessment.hpp"

#include <algorithm>
#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "small_spec.hpp"

namespace piezotune {
namespace {

using testing_support::PaperModel;
using testing_support::SmallSpec;

const GainSet kGains{3e3, 1e8, 3e3, 3e3, 0.3};

const RequirementCheck* Find(const ColumnAssessment& a, const std::string& name) {
  for (const RequirementCheck& c : a.checks)
    if (c.name == name) return &c;
  return nullptr;
}

// The peaking and velocity-estimate requirements are checked on numbers recomputed here
// from the runs themselves: the largest sweep gain over every plant and delay in dB, and
// the worst steady-state RMS of x2_hat - (x_{k+1}-x_k)/Ts of the column's runs.
TEST(AssessmentTest, PeakingAndVelocityEstimateRequirementsCheckTheRunsWorstCase) {
  TuningSpec spec = SmallSpec();
  spec.delays = {0, 1};
  SpecColumn& column = spec.columns[0];
  column.requirements.max_peaking_db = 0.5;
  column.requirements.max_velocity_estimate_error_percent = 1e6;
  const ScenarioFactory factory(spec, PaperModel(), "m.json");
  const ColumnAssessment a = AssessColumn(spec, factory, column, kGains, spec.variant, 1);

  const std::vector<Scenario> sweep = factory.Sweep(spec.sweep, true, spec.variant, kGains);
  ASSERT_EQ(sweep.size(), factory.plants().size() * 2 * ExpandSweep(spec.sweep).size());
  double peak = -INFINITY;
  for (const ScenarioResult& r : RunBatch(sweep, {1})) peak = std::max(peak, 20.0 * std::log10(r.metrics.fundamental_gain));
  EXPECT_EQ(a.peaking_db, peak);
  const RequirementCheck* peaking = Find(a, "max_peaking_db");
  ASSERT_NE(peaking, nullptr);
  EXPECT_EQ(peaking->achieved, peak);
  EXPECT_EQ(peaking->met, peak <= 0.5);

  double worst_velocity = 0.0;
  for (const ScenarioResult& r : RunBatch(factory.Robust(column.reference, spec.variant, kGains), {1}))
    worst_velocity = std::max(worst_velocity, r.metrics.observer_velocity_rms_percent);
  const RequirementCheck* velocity = Find(a, "max_velocity_estimate_error_percent");
  ASSERT_NE(velocity, nullptr);
  EXPECT_EQ(velocity->achieved, worst_velocity);
  EXPECT_GT(worst_velocity, 0.0);
  EXPECT_TRUE(velocity->met);
}

// Plants above U that the spec does not exclude fail the column with a feasibility row;
// excluded, they leave the runs and are listed.
TEST(AssessmentTest, PlantsAboveUFailTheColumnUnlessExcluded) {
  TuningSpec spec = SmallSpec();
  spec.robustness.corners = true;  // 8 of the 64 corners need more than 10 V
  spec.columns.resize(1);
  for (InfeasiblePolicy policy : {InfeasiblePolicy::kError, InfeasiblePolicy::kExclude}) {
    spec.infeasible = policy;
    const ScenarioFactory factory(spec, PaperModel(), "m.json");
    const ColumnAssessment a = AssessColumn(spec, factory, spec.columns[0], kGains, spec.variant, 0);
    EXPECT_EQ(a.infeasible.size(), 8u);
    EXPECT_NEAR(a.worst_bound.bound, 10.22, 0.01 * 10.22);
    EXPECT_NEAR(a.nominal_bound, 8.86, 0.01 * 8.86);
    const RequirementCheck* bound = Find(a, "feasibility_bound");
    if (policy == InfeasiblePolicy::kError) {
      ASSERT_NE(bound, nullptr);
      EXPECT_FALSE(bound->met);
      EXPECT_FALSE(a.meets);
      EXPECT_EQ(a.reference.runs, 1 + 64 + 3);
    } else {
      EXPECT_EQ(bound, nullptr);
      EXPECT_EQ(a.reference.runs, 1 + 64 + 3 - 8);
    }
  }
}

}  // namespace
}  // namespace piezotune
