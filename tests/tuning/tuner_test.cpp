#include "piezotune/tuning/tuner.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <vector>

#include "piezotune/error.hpp"
#include "small_spec.hpp"

namespace piezotune {
namespace {

using testing_support::PaperModel;
using testing_support::SmallSpec;

void ExpectWithinBounds(const GainSpace& space, const std::vector<double>& x) {
  ASSERT_EQ(x.size(), space.lower().size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    EXPECT_GE(x[i], space.lower()[i]) << space.names()[i];
    EXPECT_LE(x[i], space.upper()[i]) << space.names()[i];
  }
}

TEST(TunerTest, SameSpecAndSeedGiveIdenticalGainsOnOneAndTwoThreads) {
  const TuningSpec spec = SmallSpec();
  TuneOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const TuneResult a = Tune(spec, PaperModel(), "m.json", one);
  const TuneResult b = Tune(spec, PaperModel(), "m.json", two);
  ASSERT_EQ(a.variants.size(), 1u);
  for (std::size_t c = 0; c < spec.columns.size(); ++c) {
    const ColumnOutcome& x = a.variants[0].columns[c];
    const ColumnOutcome& y = b.variants[0].columns[c];
    EXPECT_EQ(x.x, y.x) << spec.columns[c].name;  // bit-identical decision vectors
    EXPECT_EQ(x.evaluations, y.evaluations);
    EXPECT_EQ(x.best.cost, y.best.cost);
  }
  EXPECT_EQ(a.evaluations, b.evaluations);
}

// The batched search (CMA-ES and its lockstep polishes, through a round of the analysis):
// the same gains, counts and agreement on one and two threads.
TEST(TunerTest, BatchedSearchGivesIdenticalGainsOnOneAndTwoThreads) {
  TuningSpec spec = SmallSpec();
  spec.algorithm = AlgorithmSpec{};
  spec.algorithm.global_evaluations = 240;
  spec.algorithm.starts = 3;
  spec.algorithm.local_evaluations = 30;
  TuneOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const TuneResult a = Tune(spec, PaperModel(), "m.json", one);
  const TuneResult b = Tune(spec, PaperModel(), "m.json", two);
  for (std::size_t c = 0; c < spec.columns.size(); ++c) {
    const ColumnOutcome& x = a.variants[0].columns[c];
    const ColumnOutcome& y = b.variants[0].columns[c];
    EXPECT_EQ(x.x, y.x) << spec.columns[c].name;
    EXPECT_EQ(x.evaluations, y.evaluations);
    EXPECT_EQ(x.batches, y.batches);
    EXPECT_EQ(x.agreement.costs, y.agreement.costs);
    EXPECT_EQ(x.agreement.starts, 3);
    EXPECT_LT(x.batches, x.evaluations / 2) << "candidates share batches";
  }
}

TEST(TunerTest, OtherSeedExploresOtherPoints) {
  TuningSpec spec = SmallSpec();
  TuneOptions options;
  const TuneResult a = Tune(spec, PaperModel(), "m.json", options);
  spec.seed += 1;
  const TuneResult b = Tune(spec, PaperModel(), "m.json", options);
  EXPECT_NE(a.variants[0].columns[0].x, b.variants[0].columns[0].x);
}

TEST(TunerTest, TunedGainsAreFeasibleAndBeatTable2InTheSameSetting) {
  const TuningSpec spec = SmallSpec();
  const TuneResult result = Tune(spec, PaperModel(), "m.json");
  ASSERT_TRUE(result.feasible);
  EXPECT_TRUE(result.complete);
  const VariantOutcome& v = result.variants[0];
  ASSERT_EQ(v.assessments.size(), 2u);
  const ColumnAssessment& tuned = v.assessments[0];
  // The hard constraint holds on every run of the robust set.
  EXPECT_LE(tuned.reference.max_abs_u_cmd, spec.u_range.max);
  EXPECT_EQ(tuned.reference.diverged, 0);
  // Table 2's 30 Hz column in the same setting (variant of the paper, Euler N = 20).
  const ScenarioFactory factory(spec, PaperModel(), "m.json");
  Variant paper;
  const ColumnAssessment table2 = AssessColumn(spec, factory, spec.columns[0],
                                               GainSet{6.0e3, 5.8e6, 6.5e3, 6.5e3, 0.4}, paper, 0);
  EXPECT_LT(tuned.reference.worst_error_percent, table2.reference.worst_error_percent);
  // The tuner's own best cost is the assessed worst-case error (same runs).
  EXPECT_EQ(v.columns[0].best.cost, tuned.reference.worst_error_percent);
}

TEST(TunerTest, EveryAlgorithmRunsWithinItsBudgetAndBounds) {
  const TuningSpec base = SmallSpec();
  const GainSpace space(base.bounds);
  const ScenarioFactory factory(base, PaperModel(), "m.json");
  const SpecColumn& column = base.columns[0];
  const ColumnObjective objective(
      factory.Robust(column.reference, base.variant, space.ToGains(space.center())), {},
      column.objective, ColumnConstraints{base.u_range, {}}, 0.0, 0);
  for (GlobalAlgorithm g :
       {GlobalAlgorithm::kIsres, GlobalAlgorithm::kOrigDirectL, GlobalAlgorithm::kDirectL,
        GlobalAlgorithm::kCrs2, GlobalAlgorithm::kMlslLds}) {
    for (LocalAlgorithm l : {LocalAlgorithm::kCobyla, LocalAlgorithm::kBobyqa,
                             LocalAlgorithm::kSbplx, LocalAlgorithm::kNelderMead}) {
      SCOPED_TRACE(ToString(g) + " + " + ToString(l));
      AlgorithmSpec a;
      a.global = g;
      a.local = l;
      a.global_evaluations = 30;
      a.local_evaluations = 12;
      const ColumnOutcome out = TuneColumn(objective, space, a, 3, nullptr);
      EXPECT_GT(out.global.evaluations, 0);
      EXPECT_LE(out.global.evaluations, a.global_evaluations);
      EXPECT_LE(out.local.evaluations, a.local_evaluations);
      EXPECT_EQ(out.evaluations, out.global.evaluations + out.local.evaluations);
      ExpectWithinBounds(space, out.x);
    }
  }
}

TEST(TunerTest, StartPointIsEvaluatedFirstAndKeptIfNothingBeatsIt) {
  const TuningSpec spec = SmallSpec();
  const GainSpace space(spec.bounds);
  const ScenarioFactory factory(spec, PaperModel(), "m.json");
  const SpecColumn& column = spec.columns[0];
  const ColumnObjective objective(
      factory.Robust(column.reference, spec.variant, space.ToGains(space.center())), {},
      column.objective, ColumnConstraints{spec.u_range, {}}, 0.0, 0);
  // A good feasible point from a normal run, then a run that starts there with a
  // budget too small to find anything better by chance.
  const ColumnOutcome tuned = TuneColumn(objective, space, spec.algorithm, 1, nullptr);
  ASSERT_TRUE(tuned.feasible);
  AlgorithmSpec tiny = spec.algorithm;
  tiny.global_evaluations = 3;
  tiny.local_evaluations = 0;
  const ColumnOutcome out = TuneColumn(objective, space, tiny, 2, nullptr, {}, &tuned.x);
  EXPECT_EQ(out.global.evaluations, 3);
  EXPECT_TRUE(out.feasible);
  EXPECT_LE(out.best.cost, tuned.best.cost);
}

TEST(TunerTest, StopRequestEndsTheRunAsIncomplete) {
  const TuningSpec spec = SmallSpec();
  std::atomic<bool> stop{true};
  TuneOptions options;
  options.stop = &stop;
  const TuneResult result = Tune(spec, PaperModel(), "m.json", options);
  EXPECT_FALSE(result.complete);
  EXPECT_EQ(result.evaluations, 0);
  EXPECT_FALSE(result.feasible);
  for (const ColumnOutcome& c : result.variants[0].columns) {
    EXPECT_TRUE(c.interrupted);
    EXPECT_EQ(c.global.termination, "interrupted");
  }
}

TEST(TunerTest, SpecWithoutFeasibleGainsIsReportedNotThrown) {
  TuningSpec spec = SmallSpec();
  // With n = reference the controller feeds forward xd/dp (7.4 V for 50 um); only
  // theta_hat could cancel it, and gamma <= 1e-3 keeps theta_hat tiny over 0.1 s: no
  // gains keep |u_cmd| <= 5 V. (U stays 10 V, above the plants' feasibility bound of
  // 8.9 V, so this is the tuner's constraint failing, not the physics.)
  spec.variant.nominal_term = NominalTerm::kReference;
  spec.bounds.gamma = {1e-4, 1e-3};
  spec.u_range = 5.0;
  spec.columns.resize(1);
  const TuneResult result = Tune(spec, PaperModel(), "m.json");
  EXPECT_TRUE(result.complete);
  EXPECT_FALSE(result.feasible);
  const ColumnOutcome& c = result.variants[0].columns[0];
  EXPECT_FALSE(c.feasible);
  EXPECT_GT(c.evaluations, 0);
  EXPECT_GT(c.best.violation, 0.0);
}

TEST(TunerTest, VariantSearchKeepsTheBestCandidate) {
  TuningSpec spec = SmallSpec();
  spec.columns.resize(1);
  Variant paper;  // the paper's own form: Euler N = 20, n = none
  spec.variant_candidates = {paper, spec.variant};
  spec.search_variants = true;
  const TuneResult result = Tune(spec, PaperModel(), "m.json");
  ASSERT_EQ(result.variants.size(), 2u);
  const VariantOutcome& winner = result.variants[static_cast<std::size_t>(result.winner)];
  for (const VariantOutcome& v : result.variants) {
    ASSERT_EQ(v.assessments.size(), 1u);
    if (v.feasible == winner.feasible) {
      EXPECT_LE(winner.score, v.score);
    }
  }
}

}  // namespace
}  // namespace piezotune

namespace piezotune {
namespace {

// A planted bad corner: a box on dp alone, +-20 %. The controller feeds the reference
// forward through the nominal dp, so the plant with dp -20 % falls short by 1/0.8 - 1 = 25 %
// of the feed-forward and the one at +20 % overshoots by 17 %: the low corner is the worst.
// The first active set is the nominal plant alone; the analysis must find that corner and
// add it, and the box search must find no plant meaningfully worse than it.
TEST(WorstCaseAnalysisTest, FindsAPlantedBadCornerAndAddsItToTheActiveSet) {
  TuningSpec spec = testing_support::SmallSpec();
  spec.columns.resize(1);  // 30 Hz, 30 um: every plant of the box stays below U
  spec.columns[0].reference = ParseSignal("sine:amplitude=3e-05,frequency=30,duration=0.1", "test");
  spec.step_test = ParseSignal("step:height=3e-05,duration=0.05", "test");
  spec.variant.nominal_term = NominalTerm::kReference;
  spec.variant.hysteresis_feedforward = true;
  spec.robustness.parameters = {"dp"};
  spec.robustness.percent = 20.0;
  spec.robustness.samples = 0;
  spec.robustness.corners = true;
  spec.analysis.initial_plants = 0;
  spec.analysis.rounds = 1;
  spec.analysis.search_evaluations = 8;
  const TuneResult result = Tune(spec, testing_support::PaperModel(), "m.json");
  ASSERT_FALSE(result.refused);
  const ColumnOutcome& c = result.variants[0].columns[0];
  ASSERT_FALSE(c.analysis.added.empty());
  EXPECT_EQ(c.analysis.added.front(), "corner dp -20 %");
  EXPECT_GE(c.analysis.rounds, 1);
  EXPECT_GT(c.analysis.search_evaluations, 0);
  // The gains kept were judged on the whole set: nominal and both corners.
  EXPECT_EQ(c.best.metrics.runs, 3);
}

// With one sample of measurement delay, aligning the feedback reference with the delayed
// measurement (xd at t_{k-1}) beats comparing y_k = x_{k-1} with xd(t_k): the
// misalignment is worth 2*pi*30 Hz*Ts = 3.8 % of the amplitude at 30 Hz, which the
// feedback otherwise enforces as a one-sample lead of x.
TEST(DelayCompensationTest, AlignedBeatsNoneAt30HzWithOneSampleOfDelay) {
  TuningSpec spec = testing_support::SmallSpec();
  spec.columns.resize(1);
  spec.columns[0].reference = ParseSignal("sine:amplitude=5e-05,frequency=30,duration=0.2", "test");
  spec.variant.nominal_term = NominalTerm::kReference;
  spec.variant.hysteresis_feedforward = true;
  spec.delays = {1};
  spec.algorithm.global_evaluations = 150;
  spec.algorithm.local_evaluations = 60;
  spec.analysis.rounds = 0;
  auto worst_error = [&](DelayCompensation compensation) {
    TuningSpec s = spec;
    s.variant.delay_compensation = compensation;
    s.variant.compensated_delay = 1;
    const TuneResult r = Tune(s, testing_support::PaperModel(), "m.json");
    EXPECT_FALSE(r.refused);
    EXPECT_TRUE(r.feasible);
    if (r.refused) return std::numeric_limits<double>::quiet_NaN();
    return r.variants[0].assessments.at(0).reference.worst_error_percent;
  };
  // One short search can end on a poor point of either variant (measured with seed 7:
  // aligned 4.70 %, against 1.29-1.62 % over seeds 0-3), so each is the median of four
  // tuner seeds, as a method comparison.
  auto median_error = [&](DelayCompensation compensation) {
    std::vector<double> errors;
    for (std::uint64_t seed = 0; seed < 4; ++seed) {
      spec.seed = seed;
      errors.push_back(worst_error(compensation));
    }
    std::sort(errors.begin(), errors.end());
    std::printf("30 Hz, delay 1, %s: %.3f %.3f %.3f %.3f %%\n",
                compensation == DelayCompensation::kAligned ? "aligned" : "none", errors[0],
                errors[1], errors[2], errors[3]);
    return 0.5 * (errors[1] + errors[2]);
  };
  const double aligned = median_error(DelayCompensation::kAligned);
  const double none = median_error(DelayCompensation::kNone);
  EXPECT_LT(aligned, 0.8 * none);
}

}  // namespace
}  // namespace piezotune

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// Settings built in code are validated like those read from files: each entry point
// refuses a bad one with a message naming the field, before any work.
TEST(ValidatedOptionsTest, BadSettingsAreRefusedNamingTheField) {
  const TuningSpec good = testing_support::SmallSpec();
  EXPECT_NO_THROW(good.Validate());
  struct Case {
    std::function<void(TuningSpec&)> spoil;
    std::string field;
  };
  const std::vector<Case> cases = {
      {[](TuningSpec& s) { s.algorithm.global_evaluations = -5; },
       "TuningSpec::algorithm.global_evaluations"},
      {[](TuningSpec& s) { s.columns.clear(); }, "TuningSpec::columns"},
      {[](TuningSpec& s) { s.delays.clear(); }, "TuningSpec::delays"},
      {[](TuningSpec& s) { s.sample_time = 0.0; }, "TuningSpec::sample_time"},
      {[](TuningSpec& s) { s.analysis.rounds = -1; }, "TuningSpec::analysis.rounds"},
      {[](TuningSpec& s) { s.robustness.noise_seeds = 0; }, "TuningSpec::robustness.noise_seeds"},
      {[](TuningSpec& s) { s.variant.compensated_delay = -1.0; },
       "TuningSpec::variant.compensated_delay"},
  };
  for (const Case& c : cases) {
    TuningSpec spec = good;
    c.spoil(spec);
    EXPECT_THAT([&] { Tune(spec, testing_support::PaperModel(), "m.json"); },
                ThrowsMessage<InputError>(HasSubstr(c.field)));
  }
  TuneOptions options;
  options.threads = -2;
  EXPECT_THAT([&] { Tune(good, testing_support::PaperModel(), "m.json", options); },
              ThrowsMessage<InputError>(HasSubstr("TuneOptions::threads")));
  EXPECT_THAT([&] { RunBatch({}, BatchOptions{-1}); },
              ThrowsMessage<InputError>(HasSubstr("BatchOptions::threads")));
}

}  // namespace
}  // namespace piezotune
