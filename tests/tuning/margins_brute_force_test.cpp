// The margins' bracketing (ComputeMargins) against brute force on a small spec: every
// point of every grid evaluated on a factory built from that point's own spec
// (MarginSetting), for each column and margin; the margin is the value before the first
// failing point, the failure that point's value. Also: the spec's actuator_gain reaches
// each run's plant and not the robust set or its feasibility bounds.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "piezotune/model/plant_parameters.hpp"
#include "piezotune/tuning/margins.hpp"
#include "small_spec.hpp"

namespace piezotune {
namespace {

using testing_support::PaperModel;
using testing_support::SmallSpec;

const GainSet kGains{3e3, 1e8, 3e3, 3e3, 0.3};

// The small spec with requirements each margin reaches within its grid.
TuningSpec MarginSpec() {
  TuningSpec spec = SmallSpec();
  spec.columns[0].requirements.max_error_percent = 20.0;
  spec.columns[1].requirements.settling_time = 0.01;
  return spec;
}

Variant VariantOf(const TuningSpec& spec, const SpecColumn& column) {
  return column.variant.value_or(spec.variant);
}

// The verdict at every grid point, each on its own spec's factory.
std::vector<bool> EveryPoint(const TuningSpec& spec, const SpecColumn& column, MarginKind kind) {
  std::vector<bool> verdicts;
  for (int i = 0; i < MarginGridPoints(spec, kind); ++i) {
    const TuningSpec setting = MarginSetting(spec, kind, i);
    const ScenarioFactory factory(OneColumnSpec(setting, column), PaperModel(), "m.json", 2);
    verdicts.push_back(
        EvaluateMarginPoint(setting, factory, column, kGains, VariantOf(spec, column), 2).meets);
  }
  return verdicts;
}

std::string Pattern(const std::vector<bool>& verdicts) {
  std::string text;
  for (bool v : verdicts) text += v ? '+' : '-';
  return text;
}

TEST(MarginsBruteForceTest, EveryMarginEqualsTheFirstFailureOfEveryGridPoint) {
  const TuningSpec spec = MarginSpec();
  int transitions = 0;
  for (const SpecColumn& column : spec.columns) {
    const ColumnMargins m =
        ComputeMargins(spec, PaperModel(), "m.json", column, kGains, VariantOf(spec, column), 2);
    for (const MarginKind kind : kMarginKinds) {
      const std::vector<bool> verdicts = EveryPoint(spec, column, kind);
      const int n = static_cast<int>(verdicts.size());
      int f = 0;
      while (f < n && verdicts[f]) ++f;
      const Margin& margin = m.of(kind);
      const std::string where = column.name + " " + ToString(kind) + ": " + Pattern(verdicts);
      ASSERT_EQ(margin.applies, n > 0) << where;
      if (n == 0) continue;
      if (f > 0) {
        EXPECT_EQ(margin.margin, MarginGridValue(spec, kind, f - 1)) << where;
      } else {
        EXPECT_TRUE(std::isnan(margin.margin)) << where;
      }
      if (f < n) {
        EXPECT_EQ(margin.failure, MarginGridValue(spec, kind, f)) << where;
      } else {
        EXPECT_TRUE(std::isnan(margin.failure)) << where;
      }
      EXPECT_EQ(margin.beyond_grid, f == n) << where;
      if (f > 0 && f < n) ++transitions;
    }
  }
  // Not a vacuous agreement: most margins fall inside their grids on this spec.
  EXPECT_GE(transitions, 5);
}

// A verdict that passes again beyond its first failure: the 30 Hz column from an actuator
// gain of +7 dB, whose worst error wanders around 11.2 % as the gain grows (11.08 % at
// +1.5 dB, 11.47 % at +1.8, 11.12 % at +1.9, 11.01 % at +2.4, then up to divergence).
// The margin is the last point before the first failure, not before the last one.
TEST(MarginsBruteForceTest, AVerdictThatPassesAgainHasItsMarginBeforeTheFirstFailure) {
  TuningSpec spec = SmallSpec();
  spec.actuator_gain = std::pow(10.0, 7.0 / 20.0);
  spec.columns.resize(1);
  spec.columns[0].requirements.max_error_percent = 11.2;
  const SpecColumn& column = spec.columns[0];
  const std::vector<bool> verdicts = EveryPoint(spec, column, MarginKind::kGainHigh);
  const std::string pattern = Pattern(verdicts);
  ASSERT_EQ(pattern.substr(0, 30), "++++++++++++++++++-+---++-----") << pattern;
  const ColumnMargins m =
      ComputeMargins(spec, PaperModel(), "m.json", column, kGains, VariantOf(spec, column), 2);
  const Margin& high = m.of(MarginKind::kGainHigh);
  EXPECT_EQ(high.margin, MarginGridValue(spec, MarginKind::kGainHigh, 17)) << pattern;  // +1.7 dB
  EXPECT_EQ(high.failure, MarginGridValue(spec, MarginKind::kGainHigh, 18)) << pattern;
  EXPECT_EQ(high.limit.requirement, "max_error_percent");
  EXPECT_GT(high.limit.achieved, 11.2);
}

TEST(MarginsBruteForceTest, ActuatorGainReachesEachRunsPlantNotTheSetOrItsBounds) {
  TuningSpec spec = SmallSpec();
  spec.infeasible = InfeasiblePolicy::kExclude;
  TuningSpec gained = spec;
  gained.actuator_gain = 1.7;
  const ScenarioFactory one(spec, PaperModel(), "m.json", 2);
  const ScenarioFactory k(gained, PaperModel(), "m.json", 2);
  const Signal& reference = spec.columns[0].reference;
  const std::vector<Scenario> runs_one = one.Robust(reference, spec.variant, kGains);
  const std::vector<Scenario> runs_k = k.Robust(reference, spec.variant, kGains);
  ASSERT_EQ(runs_one.size(), runs_k.size());
  ASSERT_FALSE(runs_k.empty());
  for (std::size_t i = 0; i < runs_k.size(); ++i) {
    const PlantParameters expected = WithActuatorGain(runs_one[i].plant, 1.7);
    EXPECT_EQ(runs_k[i].plant.dp, expected.dp) << i;
    EXPECT_EQ(runs_k[i].plant.A, expected.A) << i;
    EXPECT_EQ(runs_k[i].plant.B, expected.B) << i;
    EXPECT_EQ(runs_k[i].plant.C, expected.C) << i;
    EXPECT_EQ(runs_k[i].model.dp, runs_one[i].model.dp) << i;  // the controller's model: k = 1
  }
  ASSERT_EQ(one.plants().size(), k.plants().size());
  for (std::size_t p = 0; p < k.plants().size(); ++p)
    EXPECT_EQ(k.plants()[p].parameters.dp, one.plants()[p].parameters.dp) << p;
  const ReferenceFeasibility f_one = one.Feasibility(reference), f_k = k.Feasibility(reference);
  EXPECT_EQ(f_k.included, f_one.included);
  ASSERT_EQ(f_k.bounds.size(), f_one.bounds.size());
  for (std::size_t p = 0; p < f_k.bounds.size(); ++p)
    EXPECT_EQ(f_k.bounds[p].peak_voltage, f_one.bounds[p].peak_voltage) << p;
}

}  // namespace
}  // namespace piezotune
