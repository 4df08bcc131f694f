// Batch = individual: every scenario of a noisy batch, run by RunBatch on either path
// (SIMD lanes or one at a time) and thread count, gives exactly what the same scenario
// gives run alone through SimulateScenario, and that in turn is what its own trace says.
// Scenarios that differ only in their seed must see different noise, so a batch that
// reused one scenario's seed (or state) for another cannot pass.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "piezotune/sim/batch.hpp"
#include "piezotune/sim/random.hpp"
#include "result_difference.hpp"

namespace piezotune {
namespace {

using testing_support::BitIdentical;
using testing_support::Difference;

// A robust-set-like batch (one reference, Ts, length and variant, so it runs in lanes):
// plants, delays and seeds vary, with 20 nm noise on every scenario. Scenario 2i + 1 is
// scenario 2i with another seed only. 13 scenarios: full and partial lane groups.
std::vector<Scenario> NoisyRobustBatch(const std::string& reference) {
  Random random(2026);
  std::vector<Scenario> batch;
  for (int i = 0; i < 13; ++i) {
    Scenario s;
    if (i % 2 == 1) {
      s = batch.back();
      s.seed = Random::Derive(500, static_cast<std::uint64_t>(i));
      batch.push_back(s);
      continue;
    }
    s.reference = ParseSignal(reference, "test");
    s.duration = 0.1;
    s.plant.a *= 0.9 + 0.2 * random.Uniform();
    s.plant.dp *= 0.9 + 0.2 * random.Uniform();
    s.plant.A *= 0.9 + 0.2 * random.Uniform();
    s.gains = {2e3, 9e5, 3e3, 3e3, 0.3};
    s.variant.discretization = ObserverDiscretization::kImplicit;
    s.variant.substeps = 1;
    s.variant.hysteresis_feedforward = true;
    s.measurement = {50e-9, 20e-9, i % 3 == 0 ? 1 : 0};
    s.seed = Random::Derive(400, static_cast<std::uint64_t>(i));
    batch.push_back(s);
  }
  return batch;
}

void ExpectBatchEqualsAlone(const std::string& reference) {
  const std::vector<Scenario> batch = NoisyRobustBatch(reference);
  std::vector<ScenarioResult> alone;
  std::vector<Trace> traces(batch.size());
  for (std::size_t i = 0; i < batch.size(); ++i) {
    alone.push_back(SimulateScenario(batch[i], &traces[i]));
    ASSERT_FALSE(alone[i].diverged) << i;
    // A trace is not just a side output: the run's metrics are those of its samples.
    const std::int64_t n = batch[i].num_samples();
    ASSERT_EQ(traces[i].size(), static_cast<std::size_t>(n));
    double max_u = 0.0;
    for (double u : traces[i].u_cmd) max_u = std::max(max_u, std::abs(u));
    EXPECT_EQ(alone[i].metrics.max_abs_u_cmd, max_u) << i;
    EXPECT_TRUE(Difference(SimulateScenario(batch[i]), alone[i]).empty())
        << "a trace changed the run " << i;
  }
  // Pairs that differ only in seed see different noise, so their y and metrics differ.
  for (std::size_t i = 0; i + 1 < batch.size(); i += 2) {
    EXPECT_NE(traces[i].y, traces[i + 1].y) << i;
    EXPECT_EQ(traces[i].xd, traces[i + 1].xd) << i;
    EXPECT_FALSE(BitIdentical(alone[i].metrics.rms_error, alone[i + 1].metrics.rms_error)) << i;
  }
  for (LaneIsa isa : {LaneIsa::kAuto, LaneIsa::kScalar}) {
    for (int threads : {1, 2}) {
      BatchOptions options;
      options.threads = threads;
      options.lanes = isa;
      const std::vector<ScenarioResult> results = RunBatch(batch, options);
      ASSERT_EQ(results.size(), batch.size());
      for (std::size_t i = 0; i < batch.size(); ++i)
        EXPECT_EQ(Difference(results[i], alone[i]), "")
            << reference << ", scenario " << i << ", lanes "
            << (isa == LaneIsa::kAuto ? "auto" : "scalar") << ", threads " << threads;
    }
  }
}

TEST(BatchEqualsAloneTest, NoisySineBatchEqualsEachScenarioRunAlone) {
  ExpectBatchEqualsAlone("sine:amplitude=50e-6,frequency=30");
}

TEST(BatchEqualsAloneTest, NoisyStepBatchEqualsEachScenarioRunAlone) {
  ExpectBatchEqualsAlone("step:height=50e-6");
}

// The same scenario twice in a batch gives the same result twice: no state leaks
// between the scenarios of a group or a thread.
TEST(BatchEqualsAloneTest, RepeatedScenarioGivesRepeatedResult) {
  std::vector<Scenario> batch = NoisyRobustBatch("sine:amplitude=50e-6,frequency=10");
  batch.push_back(batch[0]);
  batch.insert(batch.begin() + 3, batch[0]);
  const std::vector<ScenarioResult> results = RunBatch(batch);
  EXPECT_EQ(Difference(results.back(), results[0]), "");
  EXPECT_EQ(Difference(results[3], results[0]), "");
}

}  // namespace
}  // namespace piezotune
