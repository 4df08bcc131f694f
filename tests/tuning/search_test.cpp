// The column search on functions of the decision vector with a known optimum
// (SearchGains), and its lockstep machinery: the batched search finds a narrow global
// basin beside a wide decoy from every seed, where the serial ISRES + COBYLA search does
// not; a batched search's result does not depend on the thread count; the agreement
// count is that of its starts; the lockstep runner returns the searches' own answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "piezotune/internal/tuning/lockstep.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune {
namespace {

// The default bounds' decision space: log10 of beta, alpha, lambda1, lambda2, gamma.
const GainSpace& Space() {
  static const GainSpace space{GainBounds{}};
  return space;
}

double CubeDistanceSquared(const std::vector<double>& x,
                           const std::vector<double>& centre_in_cube) {
  double sum = 0.0;
  for (std::size_t d = 0; d < x.size(); ++d) {
    const double u = (x[d] - Space().lower()[d]) / (Space().upper()[d] - Space().lower()[d]);
    sum += (u - centre_in_cube[d]) * (u - centre_in_cube[d]);
  }
  return sum;
}

// Two basins: a wide, shallow decoy around kDecoyCentre whose floor is kDecoyFloor, and a
// steep global funnel around kGlobalCentre (floor 0). The funnel is lower than the decoy
// within about 0.3 (cube units) of its centre: some 1 % of the cube's volume, so a
// search that samples a few hundred points of the box sees it, and one that follows its
// first few dozen samples downhill mostly ends in the decoy.
const std::vector<double> kDecoyCentre{0.3, 0.35, 0.3, 0.25, 0.4};
const std::vector<double> kGlobalCentre{0.8, 0.75, 0.85, 0.8, 0.7};
constexpr double kDecoyFloor = 1.0;
constexpr double kDecoyCurvature = 0.5;  // per squared cube unit
constexpr double kGlobalCurvature = 12.0;

double TwoBasins(const std::vector<double>& x) {
  return std::min(kDecoyFloor + kDecoyCurvature * CubeDistanceSquared(x, kDecoyCentre),
                  kGlobalCurvature * CubeDistanceSquared(x, kGlobalCentre));
}

DecisionBatchEvaluator Unconstrained(double (*f)(const std::vector<double>&),
                                     std::atomic<int>* batches = nullptr) {
  return [f, batches](const std::vector<std::vector<double>>& points) {
    if (batches) ++*batches;
    std::vector<Evaluation> out;
    for (const std::vector<double>& x : points) {
      Evaluation e;
      e.cost = f(x);
      e.violation = -1.0;
      e.feasible = true;
      out.push_back(e);
    }
    return out;
  };
}

// The global basin's floor is 0 and the decoy's is kDecoyFloor: a result below half the
// decoy's floor lies in the global basin.
constexpr double kInGlobalBasin = 0.5 * kDecoyFloor;
constexpr int kSeeds = 10;

AlgorithmSpec Batched() { return AlgorithmSpec{}; }  // the default: CMA-ES, 8 starts, in lockstep

AlgorithmSpec SerialIsres() {  // the search of data/paper_spec.json before the batched ones
  AlgorithmSpec a;
  a.global = GlobalAlgorithm::kIsres;
  a.global_evaluations = 300;
  a.population = 40;
  a.local = LocalAlgorithm::kCobyla;
  a.local_evaluations = 150;
  return a;
}

TEST(SearchTest, BatchedSearchFindsTheGlobalBasinFromEverySeed) {
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const ColumnOutcome out =
        SearchGains(Unconstrained(TwoBasins), Space(), Batched(), static_cast<std::uint64_t>(seed));
    EXPECT_LT(out.best.cost, kInGlobalBasin) << "seed " << seed;
    EXPECT_LT(CubeDistanceSquared(out.x, kGlobalCentre), 1e-4) << "seed " << seed;
  }
}

TEST(SearchTest, SerialIsresAndCobylaEndInTheDecoyFromSomeSeed) {
  int decoy = 0;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const ColumnOutcome out = SearchGains(Unconstrained(TwoBasins), Space(), SerialIsres(),
                                          static_cast<std::uint64_t>(seed));
    if (out.best.cost >= kInGlobalBasin) ++decoy;
  }
  EXPECT_GE(decoy, 1) << "the serial search found the global basin from all " << kSeeds << " seeds";
}

// Each batch holds a whole generation of every instance: far fewer batches than points,
// and the same result as ever.
TEST(SearchTest, CmaesEvaluatesAGenerationOfEveryStartPerBatch) {
  std::atomic<int> batches{0};
  const ColumnOutcome out = SearchGains(Unconstrained(TwoBasins), Space(), Batched(), 3);
  const ColumnOutcome counted =
      SearchGains(Unconstrained(TwoBasins, &batches), Space(), Batched(), 3);
  EXPECT_EQ(out.x, counted.x);
  EXPECT_LE(out.global.evaluations, Batched().global_evaluations)
      << "a generation runs only if all of it fits";
  // The design in batches of 128, then a generation of at least 8 points of every start in each.
  EXPECT_LE(out.global.batches, Batched().global_evaluations / (Batched().starts * 8) + 1);
  EXPECT_EQ(out.evaluations, out.global.evaluations + out.local.evaluations);
  EXPECT_EQ(batches.load(), out.batches);
  EXPECT_LT(out.batches, out.evaluations / 3);
}

// Agreement: a start agrees when its polished best is within 1 % of the best start's.
TEST(SearchTest, AgreementCountsTheStartsThatReachTheBest) {
  const ColumnOutcome out = SearchGains(Unconstrained(TwoBasins), Space(), Batched(), 5);
  const SearchAgreement& a = out.agreement;
  ASSERT_EQ(a.starts, Batched().starts);
  ASSERT_EQ(static_cast<int>(a.costs.size()), a.starts);
  int agreeing = 0;
  for (const double c : a.costs)
    if (c <= a.best_cost * (1.0 + kAgreementTolerance)) ++agreeing;
  EXPECT_EQ(a.agreeing, agreeing);
  EXPECT_GE(a.agreeing, 1);
  EXPECT_EQ(a.feasible, a.starts);
  EXPECT_EQ(a.best_cost, *std::min_element(a.costs.begin(), a.costs.end()));
  EXPECT_EQ(a.worst_cost, *std::max_element(a.costs.begin(), a.costs.end()));
  EXPECT_LE(out.best.cost, a.best_cost);
  EXPECT_EQ(a.warn(), a.agreeing < kMinAgreeingStarts);
}

// A decoy-only function (one basin): every start agrees.
double OneBasin(const std::vector<double>& x) {
  return kDecoyFloor + kDecoyCurvature * CubeDistanceSquared(x, kDecoyCentre);
}

TEST(SearchTest, EveryStartAgreesOnASingleBasin) {
  AlgorithmSpec multistart;
  multistart.global = GlobalAlgorithm::kMultistart;
  multistart.starts = 8;
  for (const AlgorithmSpec& a : {Batched(), multistart}) {
    SCOPED_TRACE(ToString(a.global));
    const ColumnOutcome out = SearchGains(Unconstrained(OneBasin), Space(), a, 2);
    EXPECT_EQ(out.agreement.starts, a.starts);
    EXPECT_EQ(out.agreement.agreeing, out.agreement.starts);
    EXPECT_FALSE(out.agreement.warn());
    EXPECT_NEAR(out.best.cost, kDecoyFloor, 1e-6);
  }
}

// Feasibility first: the constrained minimum of the decoy beside an infeasible half-space.
TEST(SearchTest, TheBestPointIsFeasibleWhenSomeAre) {
  const DecisionBatchEvaluator evaluate = [](const std::vector<std::vector<double>>& points) {
    std::vector<Evaluation> out;
    for (const std::vector<double>& x : points) {
      Evaluation e;
      e.cost = OneBasin(x);
      // Feasible where log10(beta) >= 4 (the decoy's centre, 1.8, is not).
      e.violation = 4.0 - x[0];
      e.feasible = e.violation <= 0.0;
      out.push_back(e);
    }
    return out;
  };
  const ColumnOutcome out = SearchGains(evaluate, Space(), Batched(), 4);
  ASSERT_TRUE(out.feasible);
  EXPECT_NEAR(out.x[0], 4.0, 1e-2);
}

// The count itself: a start agrees when its cost is within 1 % of the best start's (the
// bound included), a start with no feasible point never does.
TEST(SearchTest, AgreementOfStartsCountsWithinOnePercentOfTheBest) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double best = 2.0, edge = best * (1.0 + kAgreementTolerance);
  const SearchAgreement a =
      AgreementOfStarts({2.5, edge, best, kInf, std::nextafter(edge, kInf), 2.01});
  EXPECT_EQ(a.starts, 6);
  EXPECT_EQ(a.feasible, 5);
  EXPECT_EQ(a.agreeing, 3);  // best, 2.01 and the edge
  EXPECT_EQ(a.best_cost, best);
  EXPECT_EQ(a.worst_cost, 2.5);
  EXPECT_FALSE(a.warn());
  EXPECT_TRUE(AgreementOfStarts({1.0, 3.0}).warn());
  EXPECT_EQ(AgreementOfStarts({kInf, kInf}).feasible, 0);
}

// The baseline is a start: a global basin too small for any sampling to see, at the
// baseline's point, is found from it.
double NeedleAt(const std::vector<double>& x) {
  return std::min(OneBasin(x), 1000.0 * CubeDistanceSquared(x, kGlobalCentre));
}

TEST(SearchTest, TheBaselineIsAStart) {
  std::vector<double> baseline(kGlobalCentre.size());
  for (std::size_t d = 0; d < baseline.size(); ++d)
    baseline[d] = Space().lower()[d] + kGlobalCentre[d] * (Space().upper()[d] - Space().lower()[d]);
  const ColumnOutcome from_baseline =
      SearchGains(Unconstrained(NeedleAt), Space(), Batched(), 1, nullptr, &baseline);
  EXPECT_LT(from_baseline.best.cost, 1e-6);
  const ColumnOutcome without = SearchGains(Unconstrained(NeedleAt), Space(), Batched(), 1);
  EXPECT_GT(without.best.cost, kInGlobalBasin)
      << "the needle is found without the baseline: the test proves nothing";
}

// IPOP: an instance that converges starts again (here on a single basin, with a loose
// tolerance, several times), and the restarts are counted.
TEST(SearchTest, ConvergedInstancesRestart) {
  AlgorithmSpec a = Batched();
  a.starts = 2;
  a.global_evaluations = 3000;
  a.xtol = 0.05;
  const ColumnOutcome out = SearchGains(Unconstrained(OneBasin), Space(), a, 6);
  const std::string& t = out.global.termination;
  ASSERT_NE(t.find(" restart"), std::string::npos) << t;
  EXPECT_GE(std::stoi(t.substr(t.find(", ") + 2)), 2) << t;
  // Within xtol = 0.05 (log10) of the floor on each of 5 axes at least 6 decades wide:
  // kDecoyCurvature * 5 * (0.05 / 6)^2 = 1.7e-4.
  EXPECT_NEAR(out.best.cost, kDecoyFloor, 1.7e-4);
}

// Each start's recorded best is a point and its own cost: with no polish, the candidates
// are the starts' bests, and each one's cost is one of the agreement's.
TEST(SearchTest, EachStartsBestIsItsOwnPointsCost) {
  AlgorithmSpec a = Batched();
  a.local = LocalAlgorithm::kNone;
  const ColumnOutcome out = SearchGains(Unconstrained(TwoBasins), Space(), a, 4);
  ASSERT_EQ(out.local.termination, "skipped");
  ASSERT_EQ(out.agreement.starts, a.starts);
  ASSERT_FALSE(out.candidates.empty());
  std::vector<double> recomputed, recorded = out.agreement.costs;
  for (const std::vector<double>& x : out.candidates) recomputed.push_back(TwoBasins(x));
  std::sort(recorded.begin(), recorded.end());
  recorded.erase(std::unique(recorded.begin(), recorded.end()), recorded.end());
  std::sort(recomputed.begin(), recomputed.end());
  EXPECT_EQ(recomputed, recorded);
  EXPECT_EQ(recomputed.front(), out.best.cost);
}

// The lockstep runner: every search gets its own answers, every batch holds one point of
// each search still running, and an evaluator's error reaches the caller.
TEST(LockstepTest, EachSearchGetsItsOwnAnswersInBatchesOfTheWaiting) {
  constexpr std::size_t kSearches = 5;
  std::vector<std::vector<double>> answers(kSearches);
  std::vector<std::size_t> batch_sizes;
  internal::RunInLockstep(
      kSearches,
      [&](std::size_t k, const internal::PointEvaluator& evaluate) {
        for (std::size_t step = 0; step <= k; ++step)  // search k asks k + 1 times
          answers[k].push_back(evaluate({static_cast<double>(k), static_cast<double>(step)}).cost);
      },
      [&](const std::vector<std::vector<double>>& points) {
        batch_sizes.push_back(points.size());
        std::vector<Evaluation> out(points.size());
        for (std::size_t i = 0; i < points.size(); ++i)
          out[i].cost = 100.0 * points[i][0] + points[i][1];
        return out;
      });
  for (std::size_t k = 0; k < kSearches; ++k) {
    ASSERT_EQ(answers[k].size(), k + 1);
    for (std::size_t step = 0; step <= k; ++step) EXPECT_EQ(answers[k][step], 100.0 * k + step);
  }
  EXPECT_EQ(batch_sizes, (std::vector<std::size_t>{5, 4, 3, 2, 1}));
}

TEST(LockstepTest, AnEvaluatorErrorEndsEverySearchAndIsRethrown) {
  std::atomic<int> aborted{0};
  EXPECT_THROW(internal::RunInLockstep(
                   3,
                   [&](std::size_t, const internal::PointEvaluator& evaluate) {
                     try {
                       evaluate({0.0});
                     } catch (const internal::LockstepAborted&) {
                       ++aborted;
                       throw;
                     }
                   },
                   [](const std::vector<std::vector<double>>&) -> std::vector<Evaluation> {
                     throw std::runtime_error("simulator failed");
                   }),
               std::runtime_error);
  EXPECT_EQ(aborted.load(), 3);
}

}  // namespace
}  // namespace piezotune
