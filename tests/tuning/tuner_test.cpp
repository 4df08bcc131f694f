#include "piezotune/error.hpp"
#include "piezotune/tuning/tuner.hpp"
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
#include <cstdio>
#include "piezotune/error.hpp"
#include <functional>
#include "piezotune/error.hpp"
#include <limits>
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
#include <gmock/gmock.h>
#include "piezotune/error.hpp"
#include <gtest/gtest.h>
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
#include "small_spec.hpp"
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
namespace piezotune {
#include "piezotune/error.hpp"
namespace {
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
using testing_support::PaperModel;
#include "piezotune/error.hpp"
using testing_support::SmallSpec;
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
void ExpectWithinBounds(const GainSpace& space, const std::vector<double>& x) {
#include "piezotune/error.hpp"
  ASSERT_EQ(x.size(), space.lower().size());
#include "piezotune/error.hpp"
  for (std::size_t i = 0; i < x.size(); ++i) {
#include "piezotune/error.hpp"
    EXPECT_GE(x[i], space.lower()[i]) << space.names()[i];
#include "piezotune/error.hpp"
    EXPECT_LE(x[i], space.upper()[i]) << space.names()[i];
#include "piezotune/error.hpp"
  }
#include "piezotune/error.hpp"
}
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
TEST(TunerTest, SameSpecAndSeedGiveIdenticalGainsOnOneAndTwoThreads) {
#include "piezotune/error.hpp"
  const TuningSpec spec = SmallSpec();
#include "piezotune/error.hpp"
  TuneOptions one, two;
#include "piezotune/error.hpp"
  one.threads = 1;
#include "piezotune/error.hpp"
  two.threads = 2;
#include "piezotune/error.hpp"
  const TuneResult a = Tune(spec, PaperModel(), "m.json", one);
#include "piezotune/error.hpp"
  const TuneResult b = Tune(spec, PaperModel(), "m.json", two);
#include "piezotune/error.hpp"
  ASSERT_EQ(a.variants.size(), 1u);
#include "piezotune/error.hpp"
  for (std::size_t c = 0; c < spec.columns.size(); ++c) {
#include "piezotune/error.hpp"
    const ColumnOutcome& x = a.variants[0].columns[c];
#include "piezotune/error.hpp"
    const ColumnOutcome& y = b.variants[0].columns[c];
#include "piezotune/error.hpp"
    EXPECT_EQ(x.x, y.x) << spec.columns[c].name;  // bit-identical decision vectors
#include "piezotune/error.hpp"
    EXPECT_EQ(x.evaluations, y.evaluations);
#include "piezotune/error.hpp"
    EXPECT_EQ(x.best.cost, y.best.cost);
#include "piezotune/error.hpp"
  }
#include "piezotune/error.hpp"
  EXPECT_EQ(a.evaluations, b.evaluations);
#include "piezotune/error.hpp"
}
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
TEST(TunerTest, OtherSeedExploresOtherPoints) {
#include "piezotune/error.hpp"
  TuningSpec spec = SmallSpec();
#include "piezotune/error.hpp"
  TuneOptions options;
#include "piezotune/error.hpp"
  const TuneResult a = Tune(spec, PaperModel(), "m.json", options);
#include "piezotune/error.hpp"
  spec.seed += 1;
#include "piezotune/error.hpp"
  const TuneResult b = Tune(spec, PaperModel(), "m.json", options);
#include "piezotune/error.hpp"
  EXPECT_NE(a.variants[0].columns[0].x, b.variants[0].columns[0].x);
#include "piezotune/error.hpp"
}
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
TEST(TunerTest, TunedGainsAreFeasibleAndBeatTable2InTheSameSetting) {
#include "piezotune/error.hpp"
  const TuningSpec spec = SmallSpec();
#include "piezotune/error.hpp"
  const TuneResult result = Tune(spec, PaperModel(), "m.json");
#include "piezotune/error.hpp"
  ASSERT_TRUE(result.feasible);
#include "piezotune/error.hpp"
  EXPECT_TRUE(result.complete);
#include "piezotune/error.hpp"
  const VariantOutcome& v = result.variants[0];
#include "piezotune/error.hpp"
  ASSERT_EQ(v.assessments.size(), 2u);
#include "piezotune/error.hpp"
  const ColumnAssessment& tuned = v.assessments[0];
#include "piezotune/error.hpp"
  // The hard constraint holds on every run of the robust set.
#include "piezotune/error.hpp"
  EXPECT_LE(tuned.reference.max_abs_u_cmd, spec.max_abs_u);
#include "piezotune/error.hpp"
  EXPECT_EQ(tuned.reference.diverged, 0);
#include "piezotune/error.hpp"
  // Table 2's 30 Hz column in the same setting (variant of the paper, Euler N = 20).
#include "piezotune/error.hpp"
  const ScenarioFactory factory(spec, PaperModel(), "m.json");
#include "piezotune/error.hpp"
  Variant paper;
#include "piezotune/error.hpp"
  const ColumnAssessment table2 =
#include "piezotune/error.hpp"
      AssessColumn(spec, factory, spec.columns[0], GainSet{6.0e3, 5.8e6, 6.5e3, 6.5e3, 0.4}, paper, 0);
#include "piezotune/error.hpp"
  EXPECT_LT(tuned.reference.worst_error_percent, table2.reference.worst_error_percent);
#include "piezotune/error.hpp"
  // The tuner's own best cost is the assessed worst-case error (same runs).
#include "piezotune/error.hpp"
  EXPECT_EQ(v.columns[0].best.cost, tuned.reference.worst_error_percent);
#include "piezotune/error.hpp"
}
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
TEST(TunerTest, EveryAlgorithmRunsWithinItsBudgetAndBounds) {
#include "piezotune/error.hpp"
  const TuningSpec base = SmallSpec();
#include "piezotune/error.hpp"
  const GainSpace space(base.bounds);
#include "piezotune/error.hpp"
  const ScenarioFactory factory(base, PaperModel(), "m.json");
#include "piezotune/error.hpp"
  const SpecColumn& column = base.columns[0];
#include "piezotune/error.hpp"
  const ColumnObjective objective(factory.Robust(column.reference, base.variant, space.ToGains(space.center())),
#include "piezotune/error.hpp"
                                  {}, column.objective, ColumnConstraints{base.max_abs_u, {}}, 0.0, 0);
#include "piezotune/error.hpp"
  for (GlobalAlgorithm g : {GlobalAlgorithm::kIsres, GlobalAlgorithm::kOrigDirectL, GlobalAlgorithm::kDirectL,
#include "piezotune/error.hpp"
                            GlobalAlgorithm::kCrs2, GlobalAlgorithm::kMlslLds}) {
#include "piezotune/error.hpp"
    for (LocalAlgorithm l : {LocalAlgorithm::kCobyla, LocalAlgorithm::kBobyqa, LocalAlgorithm::kSbplx,
#include "piezotune/error.hpp"
                             LocalAlgorithm::kNelderMead}) {
#include "piezotune/error.hpp"
      SCOPED_TRACE(ToString(g) + " + " + ToString(l));
#include "piezotune/error.hpp"
      AlgorithmSpec a;
#include "piezotune/error.hpp"
      a.global = g;
#include "piezotune/error.hpp"
      a.local = l;
#include "piezotune/error.hpp"
      a.global_evaluations = 30;
#include "piezotune/error.hpp"
      a.local_evaluations = 12;
#include "piezotune/error.hpp"
      const ColumnOutcome out = TuneColumn(objective, space, a, 3, nullptr);
#include "piezotune/error.hpp"
      EXPECT_GT(out.global.evaluations, 0);
#include "piezotune/error.hpp"
      EXPECT_LE(out.global.evaluations, a.global_evaluations);
#include "piezotune/error.hpp"
      EXPECT_LE(out.local.evaluations, a.local_evaluations);
#include "piezotune/error.hpp"
      EXPECT_EQ(out.evaluations, out.global.evaluations + out.local.evaluations);
#include "piezotune/error.hpp"
      ExpectWithinBounds(space, out.x);
#include "piezotune/error.hpp"
    }
#include "piezotune/error.hpp"
  }
#include "piezotune/error.hpp"
}
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
TEST(TunerTest, StartPointIsEvaluatedFirstAndKeptIfNothingBeatsIt) {
#include "piezotune/error.hpp"
  const TuningSpec spec = SmallSpec();
#include "piezotune/error.hpp"
  const GainSpace space(spec.bounds);
#include "piezotune/error.hpp"
  const ScenarioFactory factory(spec, PaperModel(), "m.json");
#include "piezotune/error.hpp"
  const SpecColumn& column = spec.columns[0];
#include "piezotune/error.hpp"
  const ColumnObjective objective(factory.Robust(column.reference, spec.variant, space.ToGains(space.center())),
#include "piezotune/error.hpp"
                                  {}, column.objective, ColumnConstraints{spec.max_abs_u, {}}, 0.0, 0);
#include "piezotune/error.hpp"
  // A good feasible point from a normal run, then a run that starts there with a
#include "piezotune/error.hpp"
  // budget too small to find anything better by chance.
#include "piezotune/error.hpp"
  const ColumnOutcome tuned = TuneColumn(objective, space, spec.algorithm, 1, nullptr);
#include "piezotune/error.hpp"
  ASSERT_TRUE(tuned.feasible);
#include "piezotune/error.hpp"
  AlgorithmSpec tiny = spec.algorithm;
#include "piezotune/error.hpp"
  tiny.global_evaluations = 3;
#include "piezotune/error.hpp"
  tiny.local_evaluations = 0;
#include "piezotune/error.hpp"
  const ColumnOutcome out = TuneColumn(objective, space, tiny, 2, nullptr, {}, &tuned.x);
#include "piezotune/error.hpp"
  EXPECT_EQ(out.global.evaluations, 3);
#include "piezotune/error.hpp"
  EXPECT_TRUE(out.feasible);
#include "piezotune/error.hpp"
  EXPECT_LE(out.best.cost, tuned.best.cost);
#include "piezotune/error.hpp"
}
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
TEST(TunerTest, StopRequestEndsTheRunAsIncomplete) {
#include "piezotune/error.hpp"
  const TuningSpec spec = SmallSpec();
#include "piezotune/error.hpp"
  std::atomic<bool> stop{true};
#include "piezotune/error.hpp"
  TuneOptions options;
#include "piezotune/error.hpp"
  options.stop = &stop;
#include "piezotune/error.hpp"
  const TuneResult result = Tune(spec, PaperModel(), "m.json", options);
#include "piezotune/error.hpp"
  EXPECT_FALSE(result.complete);
#include "piezotune/error.hpp"
  EXPECT_EQ(result.evaluations, 0);
#include "piezotune/error.hpp"
  EXPECT_FALSE(result.feasible);
#include "piezotune/error.hpp"
  for (const ColumnOutcome& c : result.variants[0].columns) {
#include "piezotune/error.hpp"
    EXPECT_TRUE(c.interrupted);
#include "piezotune/error.hpp"
    EXPECT_EQ(c.global.termination, "interrupted");
#include "piezotune/error.hpp"
  }
#include "piezotune/error.hpp"
}
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
TEST(TunerTest, SpecWithoutFeasibleGainsIsReportedNotThrown) {
#include "piezotune/error.hpp"
  TuningSpec spec = SmallSpec();
#include "piezotune/error.hpp"
  // With n = reference the controller feeds forward xd/dp (7.4 V for 50 um); only
#include "piezotune/error.hpp"
  // theta_hat could cancel it, and gamma <= 1e-3 keeps theta_hat tiny over 0.1 s: no
#include "piezotune/error.hpp"
  // gains keep |u_cmd| <= 5 V. (U stays 10 V, above the plants' feasibility bound of
#include "piezotune/error.hpp"
  // 8.9 V, so this is the tuner's constraint failing, not the physics.)
#include "piezotune/error.hpp"
  spec.variant.nominal_term = NominalTerm::kReference;
#include "piezotune/error.hpp"
  spec.bounds.gamma = {1e-4, 1e-3};
#include "piezotune/error.hpp"
  spec.max_abs_u = 5.0;
#include "piezotune/error.hpp"
  spec.columns.resize(1);
#include "piezotune/error.hpp"
  const TuneResult result = Tune(spec, PaperModel(), "m.json");
#include "piezotune/error.hpp"
  EXPECT_TRUE(result.complete);
#include "piezotune/error.hpp"
  EXPECT_FALSE(result.feasible);
#include "piezotune/error.hpp"
  const ColumnOutcome& c = result.variants[0].columns[0];
#include "piezotune/error.hpp"
  EXPECT_FALSE(c.feasible);
#include "piezotune/error.hpp"
  EXPECT_GT(c.evaluations, 0);
#include "piezotune/error.hpp"
  EXPECT_GT(c.best.violation, 0.0);
#include "piezotune/error.hpp"
}
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
TEST(TunerTest, VariantSearchKeepsTheBestCandidate) {
#include "piezotune/error.hpp"
  TuningSpec spec = SmallSpec();
#include "piezotune/error.hpp"
  spec.columns.resize(1);
#include "piezotune/error.hpp"
  Variant paper;  // the paper's own form: Euler N = 20, n = none
#include "piezotune/error.hpp"
  spec.variant_candidates = {paper, spec.variant};
#include "piezotune/error.hpp"
  spec.search_variants = true;
#include "piezotune/error.hpp"
  const TuneResult result = Tune(spec, PaperModel(), "m.json");
#include "piezotune/error.hpp"
  ASSERT_EQ(result.variants.size(), 2u);
#include "piezotune/error.hpp"
  const VariantOutcome& winner = result.variants[static_cast<std::size_t>(result.winner)];
#include "piezotune/error.hpp"
  for (const VariantOutcome& v : result.variants) {
#include "piezotune/error.hpp"
    ASSERT_EQ(v.assessments.size(), 1u);
#include "piezotune/error.hpp"
    if (v.feasible == winner.feasible) {
#include "piezotune/error.hpp"
      EXPECT_LE(winner.score, v.score);
#include "piezotune/error.hpp"
    }
#include "piezotune/error.hpp"
  }
#include "piezotune/error.hpp"
}
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
}  // namespace
#include "piezotune/error.hpp"
}  // namespace piezotune
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
namespace piezotune {
#include "piezotune/error.hpp"
namespace {
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
// A planted bad corner: a box on dp alone, +-20 %. The controller feeds the reference
#include "piezotune/error.hpp"
// forward through the nominal dp, so the plant with dp -20 % falls short by 1/0.8 - 1 = 25 %
#include "piezotune/error.hpp"
// of the feed-forward and the one at +20 % overshoots by 17 %: the low corner is the worst.
#include "piezotune/error.hpp"
// The first active set is the nominal plant alone; the analysis must find that corner and
#include "piezotune/error.hpp"
// add it, and the box search must find no plant meaningfully worse than it.
#include "piezotune/error.hpp"
TEST(WorstCaseAnalysisTest, FindsAPlantedBadCornerAndAddsItToTheActiveSet) {
#include "piezotune/error.hpp"
  TuningSpec spec = testing_support::SmallSpec();
#include "piezotune/error.hpp"
  spec.columns.resize(1);  // 30 Hz, 30 um: every plant of the box stays below U
#include "piezotune/error.hpp"
  spec.columns[0].reference = ParseSignal("sine:amplitude=3e-05,frequency=30,duration=0.1", "test");
#include "piezotune/error.hpp"
  spec.step_test = ParseSignal("step:height=3e-05,duration=0.05", "test");
#include "piezotune/error.hpp"
  spec.variant.nominal_term = NominalTerm::kReference;
#include "piezotune/error.hpp"
  spec.variant.hysteresis_feedforward = true;
#include "piezotune/error.hpp"
  spec.robustness.parameters = {"dp"};
#include "piezotune/error.hpp"
  spec.robustness.percent = 20.0;
#include "piezotune/error.hpp"
  spec.robustness.samples = 0;
#include "piezotune/error.hpp"
  spec.robustness.corners = true;
#include "piezotune/error.hpp"
  spec.analysis.initial_plants = 0;
#include "piezotune/error.hpp"
  spec.analysis.rounds = 1;
#include "piezotune/error.hpp"
  spec.analysis.search_evaluations = 8;
#include "piezotune/error.hpp"
  const TuneResult result = Tune(spec, testing_support::PaperModel(), "m.json");
#include "piezotune/error.hpp"
  ASSERT_FALSE(result.refused);
#include "piezotune/error.hpp"
  const ColumnOutcome& c = result.variants[0].columns[0];
#include "piezotune/error.hpp"
  ASSERT_FALSE(c.analysis.added.empty());
#include "piezotune/error.hpp"
  EXPECT_EQ(c.analysis.added.front(), "corner dp -20 %");
#include "piezotune/error.hpp"
  EXPECT_GE(c.analysis.rounds, 1);
#include "piezotune/error.hpp"
  EXPECT_GT(c.analysis.search_evaluations, 0);
#include "piezotune/error.hpp"
  // The gains kept were judged on the whole set: nominal and both corners.
#include "piezotune/error.hpp"
  EXPECT_EQ(c.best.metrics.runs, 3);
#include "piezotune/error.hpp"
}
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
// With one sample of measurement delay, aligning the feedback reference with the delayed
#include "piezotune/error.hpp"
// measurement (xd at t_{k-1}) beats comparing y_k = x_{k-1} with xd(t_k): the
#include "piezotune/error.hpp"
// misalignment is worth 2*pi*30 Hz*Ts = 3.8 % of the amplitude at 30 Hz, which the
#include "piezotune/error.hpp"
// feedback otherwise enforces as a one-sample lead of x.
#include "piezotune/error.hpp"
TEST(DelayCompensationTest, AlignedBeatsNoneAt30HzWithOneSampleOfDelay) {
#include "piezotune/error.hpp"
  TuningSpec spec = testing_support::SmallSpec();
#include "piezotune/error.hpp"
  spec.columns.resize(1);
#include "piezotune/error.hpp"
  spec.columns[0].reference = ParseSignal("sine:amplitude=5e-05,frequency=30,duration=0.2", "test");
#include "piezotune/error.hpp"
  spec.variant.nominal_term = NominalTerm::kReference;
#include "piezotune/error.hpp"
  spec.variant.hysteresis_feedforward = true;
#include "piezotune/error.hpp"
  spec.delays = {1};
#include "piezotune/error.hpp"
  spec.algorithm.global_evaluations = 150;
#include "piezotune/error.hpp"
  spec.algorithm.local_evaluations = 60;
#include "piezotune/error.hpp"
  spec.analysis.rounds = 0;
#include "piezotune/error.hpp"
  auto worst_error = [&](DelayCompensation compensation) {
#include "piezotune/error.hpp"
    TuningSpec s = spec;
#include "piezotune/error.hpp"
    s.variant.delay_compensation = compensation;
#include "piezotune/error.hpp"
    s.variant.compensated_delay = 1;
#include "piezotune/error.hpp"
    const TuneResult r = Tune(s, testing_support::PaperModel(), "m.json");
#include "piezotune/error.hpp"
    EXPECT_FALSE(r.refused);
#include "piezotune/error.hpp"
    EXPECT_TRUE(r.feasible);
#include "piezotune/error.hpp"
    if (r.refused) return std::numeric_limits<double>::quiet_NaN();
#include "piezotune/error.hpp"
    return r.variants[0].assessments.at(0).reference.worst_error_percent;
#include "piezotune/error.hpp"
  };
#include "piezotune/error.hpp"
  const double aligned = worst_error(DelayCompensation::kAligned);
#include "piezotune/error.hpp"
  const double none = worst_error(DelayCompensation::kNone);
#include "piezotune/error.hpp"
  std::printf("30 Hz, delay 1: aligned %.3f %%, none %.3f %%\n", aligned, none);
#include "piezotune/error.hpp"
  EXPECT_LT(aligned, 0.8 * none);
#include "piezotune/error.hpp"
}
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
}  // namespace
#include "piezotune/error.hpp"
}  // namespace piezotune
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
namespace piezotune {
#include "piezotune/error.hpp"
namespace {
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
using ::testing::HasSubstr;
#include "piezotune/error.hpp"
using ::testing::ThrowsMessage;
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
// Settings built in code are validated like those read from files: each entry point
#include "piezotune/error.hpp"
// refuses a bad one with a message naming the field, before any work.
#include "piezotune/error.hpp"
TEST(ValidatedOptionsTest, BadSettingsAreRefusedNamingTheField) {
#include "piezotune/error.hpp"
  const TuningSpec good = testing_support::SmallSpec();
#include "piezotune/error.hpp"
  EXPECT_NO_THROW(good.Validate());
#include "piezotune/error.hpp"
  struct Case {
#include "piezotune/error.hpp"
    std::function<void(TuningSpec&)> spoil;
#include "piezotune/error.hpp"
    std::string field;
#include "piezotune/error.hpp"
  };
#include "piezotune/error.hpp"
  const std::vector<Case> cases = {
#include "piezotune/error.hpp"
      {[](TuningSpec& s) { s.algorithm.global_evaluations = -5; }, "TuningSpec::algorithm.global_evaluations"},
#include "piezotune/error.hpp"
      {[](TuningSpec& s) { s.columns.clear(); }, "TuningSpec::columns"},
#include "piezotune/error.hpp"
      {[](TuningSpec& s) { s.delays.clear(); }, "TuningSpec::delays"},
#include "piezotune/error.hpp"
      {[](TuningSpec& s) { s.sample_time = 0.0; }, "TuningSpec::sample_time"},
#include "piezotune/error.hpp"
      {[](TuningSpec& s) { s.analysis.rounds = -1; }, "TuningSpec::analysis.rounds"},
#include "piezotune/error.hpp"
      {[](TuningSpec& s) { s.robustness.noise_seeds = 0; }, "TuningSpec::robustness.noise_seeds"},
#include "piezotune/error.hpp"
      {[](TuningSpec& s) { s.variant.compensated_delay = -1.0; }, "Variant::compensated_delay"},
#include "piezotune/error.hpp"
  };
#include "piezotune/error.hpp"
  for (const Case& c : cases) {
#include "piezotune/error.hpp"
    TuningSpec spec = good;
#include "piezotune/error.hpp"
    c.spoil(spec);
#include "piezotune/error.hpp"
    EXPECT_THAT([&] { Tune(spec, testing_support::PaperModel(), "m.json"); },
#include "piezotune/error.hpp"
                ThrowsMessage<InputError>(HasSubstr(c.field)));
#include "piezotune/error.hpp"
  }
#include "piezotune/error.hpp"
  TuneOptions options;
#include "piezotune/error.hpp"
  options.threads = -2;
#include "piezotune/error.hpp"
  EXPECT_THAT([&] { Tune(good, testing_support::PaperModel(), "m.json", options); },
#include "piezotune/error.hpp"
              ThrowsMessage<InputError>(HasSubstr("TuneOptions::threads")));
#include "piezotune/error.hpp"
  EXPECT_THAT([&] { RunBatch({}, BatchOptions{-1}); },
#include "piezotune/error.hpp"
              ThrowsMessage<InputError>(HasSubstr("BatchOptions::threads")));
#include "piezotune/error.hpp"
}
#include "piezotune/error.hpp"

#include "piezotune/error.hpp"
}  // namespace
#include "piezotune/error.hpp"
}  // namespace piezotune
