#include "piezotune/tuning/assessment.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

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
  for (const ScenarioResult& r : RunBatch(sweep, {1}))
    peak = std::max(peak, 20.0 * std::log10(r.metrics.fundamental_gain));
  EXPECT_EQ(a.peaking_db, peak);
  const RequirementCheck* peaking = Find(a, "max_peaking_db");
  ASSERT_NE(peaking, nullptr);
  EXPECT_EQ(peaking->achieved, peak);
  EXPECT_EQ(peaking->met, peak <= 0.5);

  double worst_velocity = 0.0;
  for (const ScenarioResult& r :
       RunBatch(factory.Robust(column.reference, spec.variant, kGains), {1}))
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
    const ColumnAssessment a =
        AssessColumn(spec, factory, spec.columns[0], kGains, spec.variant, 0);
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

// A unipolar 0-10 V amplifier and the shipped spec's 20 um sine about 34 um: the plants
// whose exact inverse needs more than 10 V at the crest are exactly the dp -10 % corners
// (scripts/independent_check/closed_loop.py finds the same 32), they are listed with the range
// they need, and the hard constraint is checked as u_cmd inside [0, 10] V.
// The small spec on a 0-10 V amplifier over the nominal plant and the 64 corners of its box,
// infeasible plants excluded, with one column of `reference`.
TuningSpec UnipolarSpec(const std::string& reference) {
  TuningSpec spec = SmallSpec();
  spec.robustness.corners = true;
  spec.robustness.samples = 0;
  spec.saturation = spec.u_range = VoltageRange(0.0, 10.0);
  spec.columns.resize(1);
  spec.columns[0].reference = ParseSignal(reference, "test");
  spec.infeasible = InfeasiblePolicy::kExclude;
  return spec;
}

TEST(AssessmentTest, AUnipolarRangeExcludesThePlantsWhoseInverseLeavesIt) {
  const TuningSpec spec = UnipolarSpec("sine:amplitude=2e-05,frequency=10,offset=3.4e-05");
  const ScenarioFactory factory(spec, PaperModel(), "m.json");
  const ColumnAssessment a = AssessColumn(spec, factory, spec.columns[0], kGains, spec.variant, 0);
  ASSERT_EQ(a.infeasible.size(), 32u);
  for (const PlantBound& p : a.infeasible) {
    EXPECT_THAT(p.plant, ::testing::HasSubstr("dp -10 %"));
    EXPECT_GT(p.max_voltage, 10.0) << p.plant;
    EXPECT_GT(p.min_voltage, 0.0) << p.plant;  // the trough is reachable, the crest is not
    EXPECT_EQ(p.bound, p.max_voltage);
  }
  EXPECT_EQ(a.reference.runs, 1 + 64 - 32);
  EXPECT_EQ(Find(a, "max_abs_u"), nullptr);
  const RequirementCheck* range = Find(a, "u_range_excess");
  ASSERT_NE(range, nullptr);
  EXPECT_EQ(range->achieved, std::max(a.reference.max_u_cmd - 10.0, 0.0 - a.reference.min_u_cmd));
  EXPECT_EQ(range->met, a.reference.min_u_cmd >= 0.0 && a.reference.max_u_cmd <= 10.0);
  const nlohmann::json f = FeasibilityToJson(a, spec.saturation);
  EXPECT_EQ(f.at("saturation_V"), nlohmann::json::array({0.0, 10.0}));
  EXPECT_EQ(f.at("infeasible_plants").size(), 32u);
  EXPECT_TRUE(f.at("infeasible_plants")[0].contains("needs_V"));
}

// The low end decides too: about a 30 um offset the crest fits under 10 V on every corner,
// but the trough of 8 corners needs a negative voltage, which a 0-10 V amplifier cannot give
// (the peak |u| of those plants is below 10 V: a peak test would keep them).
TEST(AssessmentTest, AUnipolarRangeExcludesPlantsWhoseTroughNeedsANegativeVoltage) {
  const TuningSpec spec = UnipolarSpec("sine:amplitude=2e-05,frequency=10,offset=3e-05");
  const ScenarioFactory factory(spec, PaperModel(), "m.json");
  const ReferenceFeasibility f = factory.Feasibility(spec.columns[0].reference);
  ASSERT_EQ(f.infeasible.size(), 8u);  // scripts/independent_check finds the same 8
  for (const std::size_t i : f.infeasible) {
    const FeasibilityBound& b = f.bounds[i];
    EXPECT_LT(b.min_voltage, 0.0) << factory.plants()[i].label;
    EXPECT_LE(b.max_voltage, 10.0) << factory.plants()[i].label;
    EXPECT_LT(b.peak_voltage, 10.0) << factory.plants()[i].label;
    EXPECT_EQ(f.excess[i], -b.min_voltage);
  }
}

}  // namespace
}  // namespace piezotune

namespace piezotune {
namespace {

// A robust set larger than one batch (kPlantsPerBatch) is assessed in parts; the numbers
// are those of the whole set in one batch, recomputed here: the aggregate of every run
// (bit for bit, worst plant included), the bandwidth over every curve, and per check the
// plants that meet it on their own.
TEST(AssessmentTest, ASetLargerThanOneBatchGivesTheWholeSetsNumbersAndCountsEachPlant) {
  TuningSpec spec = testing_support::SmallSpec();
  spec.robustness.samples = static_cast<int>(kPlantsPerBatch) + 44;  // 301 plants with the nominal
  spec.delays = {0, 1};
  SpecColumn& column = spec.columns[0];
  column.reference = ParseSignal("sine:amplitude=5e-05,frequency=30,duration=0.04", "test");
  spec.step_test = ParseSignal("step:height=5e-05,duration=0.01", "test");
  const ScenarioFactory factory(spec, testing_support::PaperModel(), "m.json");
  ASSERT_GT(factory.plants().size(), kPlantsPerBatch);
  const GainSet gains{3e3, 1e8, 3e3, 3e3, 0.3};

  const std::vector<std::size_t> included = factory.Feasibility(column.reference).included;
  const std::vector<Scenario> runs =
      factory.Robust(column.reference, spec.variant, gains, included);
  const std::vector<ScenarioResult> results = RunBatch(runs, {2});
  const std::vector<Scenario> sweep =
      factory.Sweep(spec.sweep, true, spec.variant, gains, included);
  const std::vector<ScenarioResult> sweep_results = RunBatch(sweep, {2});
  // Per plant: the worst error of its runs (every delay) and the lowest bandwidth of its
  // sweep curves.
  const std::size_t per_plant = factory.runs_per_plant();
  const std::size_t points = ExpandSweep(spec.sweep).size();
  std::vector<double> plant_error, plant_bandwidth;
  for (std::size_t p = 0; p < included.size(); ++p) {
    double worst = 0.0;
    for (std::size_t i = p * per_plant; i < (p + 1) * per_plant; ++i)
      worst =
          results[i].diverged ? INFINITY : std::max(worst, results[i].metrics.max_error_percent);
    plant_error.push_back(worst);
    double lowest = INFINITY;
    for (std::size_t d = 0; d < spec.delays.size(); ++d) {
      std::vector<double> f, g;
      for (std::size_t k = 0; k < points; ++k) {
        const std::size_t i = (p * spec.delays.size() + d) * points + k;
        f.push_back(sweep[i].reference.frequency);
        g.push_back(sweep_results[i].metrics.fundamental_gain);
      }
      lowest = std::min(lowest, BandwidthFromSweep(f, g));
    }
    plant_bandwidth.push_back(lowest);
  }
  // Requirements at the plants' medians, so that neither count is trivial.
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  column.requirements.max_error_percent = median(plant_error);
  column.requirements.min_bandwidth = median(plant_bandwidth);
  int error_met = 0, bandwidth_met = 0;
  for (std::size_t p = 0; p < included.size(); ++p) {
    error_met += plant_error[p] <= *column.requirements.max_error_percent;
    bandwidth_met += plant_bandwidth[p] >= *column.requirements.min_bandwidth;
  }
  ASSERT_GT(error_met, 0);
  ASSERT_LT(error_met, static_cast<int>(included.size()));
  ASSERT_LT(bandwidth_met, static_cast<int>(included.size()))
      << "bandwidth " << median(plant_bandwidth);

  const ColumnAssessment a = AssessColumn(spec, factory, column, gains, spec.variant, 2);
  const AggregateMetrics whole = AggregateRuns(runs, results, 0, runs.size());
  EXPECT_EQ(a.reference.runs, whole.runs);
  EXPECT_EQ(a.reference.worst_error_percent, whole.worst_error_percent);
  EXPECT_EQ(a.reference.mean_error_percent, whole.mean_error_percent);
  EXPECT_EQ(a.reference.max_abs_u_cmd, whole.max_abs_u_cmd);
  EXPECT_EQ(a.reference.worst_run, whole.worst_run);
  EXPECT_EQ(a.worst_plant, RunLabel(factory, included, whole.worst_run));
  EXPECT_EQ(a.bandwidth, *std::min_element(plant_bandwidth.begin(), plant_bandwidth.end()));
  const RequirementCheck* error = Find(a, "max_error_percent");
  const RequirementCheck* bandwidth = Find(a, "min_bandwidth");
  ASSERT_NE(error, nullptr);
  ASSERT_NE(bandwidth, nullptr);
  EXPECT_EQ(error->plants, static_cast<int>(included.size()));
  EXPECT_EQ(error->plants_met, error_met);
  EXPECT_EQ(bandwidth->plants, static_cast<int>(included.size()));
  EXPECT_EQ(bandwidth->plants_met, bandwidth_met);
}

}  // namespace
}  // namespace piezotune
