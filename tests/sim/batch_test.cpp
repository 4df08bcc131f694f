#include "piezotune/sim/batch.hpp"

#include <gtest/gtest.h>

#include <cstring>

#include "piezotune/sim/random.hpp"

namespace piezotune {
namespace {

bool BitIdentical(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

std::vector<Scenario> RandomBatch(int n) {
  Random random(7);
  std::vector<Scenario> batch;
  for (int i = 0; i < n; ++i) {
    Scenario s;
    s.reference = ParseSignal(
        "sine:amplitude=50e-6,frequency=" + std::to_string(5 + 40 * random.Uniform()), "t");
    s.duration = 0.1 + 0.2 * random.Uniform();  // uneven lengths, so threads steal work
    s.plant.a *= 0.9 + 0.2 * random.Uniform();
    s.plant.A *= 0.9 + 0.2 * random.Uniform();
    s.gains = {2e3, 9e5, 3e3, 3e3, 0.3};
    s.measurement = {50e-9, 20e-9, 0};
    s.seed = Random::Derive(99, i);
    batch.push_back(s);
  }
  return batch;
}

TEST(BatchTest, IdenticalResultsOnOneAndTwoThreadsAndCarrySeeds) {
  const auto batch = RandomBatch(24);
  const auto one = RunBatch(batch, {1});
  const auto two = RunBatch(batch, {2});
  ASSERT_EQ(one.size(), batch.size());
  for (std::size_t i = 0; i < batch.size(); ++i) {
    EXPECT_EQ(one[i].seed, batch[i].seed);
    EXPECT_EQ(one[i].samples, two[i].samples);
    EXPECT_TRUE(BitIdentical(one[i].metrics.max_error, two[i].metrics.max_error)) << i;
    EXPECT_TRUE(BitIdentical(one[i].metrics.rms_error, two[i].metrics.rms_error)) << i;
    EXPECT_TRUE(BitIdentical(one[i].metrics.max_abs_u_cmd, two[i].metrics.max_abs_u_cmd)) << i;
    EXPECT_TRUE(BitIdentical(one[i].metrics.fundamental_gain, two[i].metrics.fundamental_gain))
        << i;
  }
  // And the batch equals the scenarios run one by one.
  EXPECT_TRUE(BitIdentical(SimulateScenario(batch[5]).metrics.max_error, two[5].metrics.max_error));
}

}  // namespace
}  // namespace piezotune
