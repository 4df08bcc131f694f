// FirstFailure (tuning/margins.hpp), the margins' bracketing search, against brute force:
// monotone predicates at every transition point and stride, the ends (all pass, fails at
// 0), each index asked at most once and only within [0, n), and a predicate that passes
// again beyond its first failure.
#include <gtest/gtest.h>

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "piezotune/tuning/margins.hpp"

namespace piezotune {
namespace {

// A predicate over [0, n) from a verdict per index that throws if an index is asked
// twice or lies outside [0, n) (so a search that loops or overruns stops the test).
class Probe {
 public:
  explicit Probe(std::vector<bool> verdicts)
      : verdicts_(std::move(verdicts)), asked_(verdicts_.size(), false) {}
  std::function<bool(int)> passes() {
    return [this](int i) {
      if (i < 0 || i >= static_cast<int>(verdicts_.size()))
        throw std::logic_error("asked index " + std::to_string(i) + " outside the grid");
      if (asked_[i]) throw std::logic_error("asked index " + std::to_string(i) + " twice");
      asked_[i] = true;
      ++asks_;
      return verdicts_[i];
    };
  }
  int asks() const { return asks_; }

 private:
  std::vector<bool> verdicts_;
  std::vector<bool> asked_;
  int asks_ = 0;
};

int BruteForce(const std::vector<bool>& verdicts) {
  for (std::size_t i = 0; i < verdicts.size(); ++i)
    if (!verdicts[i]) return static_cast<int>(i);
  return static_cast<int>(verdicts.size());
}

TEST(FirstFailureTest, MonotonePredicatesEqualBruteForceAtEveryTransitionAndStride) {
  for (int n = 1; n <= 45; ++n)
    for (int stride = 1; stride <= 12; ++stride)
      for (int f = 0; f <= n; ++f) {
        std::vector<bool> verdicts(n);
        for (int i = 0; i < n; ++i) verdicts[i] = i < f;
        Probe probe(verdicts);
        const std::string where = "n " + std::to_string(n) + ", stride " + std::to_string(stride) +
                                  ", first failure " + std::to_string(f);
        EXPECT_EQ(FirstFailure(n, stride, probe.passes()), f) << where;
        EXPECT_LE(probe.asks(), n) << where;
      }
}

TEST(FirstFailureTest, AllPassingGivesNAndFailingAtZeroGivesZeroAfterOneQuestion) {
  Probe all(std::vector<bool>(201, true));
  EXPECT_EQ(FirstFailure(201, 10, all.passes()), 201);
  EXPECT_EQ(all.asks(), 21);  // 0, 10, ..., 200: the last index is a probe too
  Probe none(std::vector<bool>(201, false));
  EXPECT_EQ(FirstFailure(201, 10, none.passes()), 0);
  EXPECT_EQ(none.asks(), 1);
  EXPECT_EQ(FirstFailure(0, 10, [](int) -> bool { throw std::logic_error("asked"); }), 0);
}

TEST(FirstFailureTest, TheLastIndexIsProbedWhenTheStrideOverrunsIt) {
  // n - 1 = 24 is not a multiple of the stride: the scan probes 0, 10, 20 and then 24.
  Probe all(std::vector<bool>(25, true));
  EXPECT_EQ(FirstFailure(25, 10, all.passes()), 25);
  EXPECT_EQ(all.asks(), 4);
  std::vector<bool> verdicts(25, true);
  verdicts[24] = false;
  Probe last(verdicts);
  EXPECT_EQ(FirstFailure(25, 10, last.passes()), 24);
}

TEST(FirstFailureTest, PassingAgainBeyondTheFirstFailureStillGivesTheFirstFailure) {
  // Fails on [f, g) and passes again from g: a failing stretch at least a stride long
  // holds a probe, and the bisection below that probe sees only the first transition.
  for (int stride : {1, 4, 10})
    for (int f = 1; f < 60; ++f)
      for (int g = f + stride; g <= 70; ++g) {
        std::vector<bool> verdicts(71, true);
        for (int i = f; i < g; ++i) verdicts[i] = false;
        Probe probe(verdicts);
        EXPECT_EQ(FirstFailure(71, stride, probe.passes()), f)
            << "stride " << stride << ", fails on [" << f << ", " << g << ")";
      }
  // Stride 1 (the delay's grid) is exact for any pattern: it scans every point in order.
  std::vector<bool> pattern = {true, true, false, true, false, false, true, true};
  Probe probe(pattern);
  EXPECT_EQ(FirstFailure(8, 1, probe.passes()), BruteForce(pattern));
  EXPECT_EQ(probe.asks(), 3);
}

}  // namespace
}  // namespace piezotune
