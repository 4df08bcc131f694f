// Tuner optimality through the evaluation log (TuneColumn's `on_point`): the column's
// result is the best feasible point the optimiser evaluated, never a later or a worse
// one, it is no worse than the start point, and it clears thresholds that do not come
// from the tuner: the error of doing nothing, Table 2's gains in the same setting and the
// paper's own 10 Hz target.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <vector>

#include "piezotune/tuning/tuner.hpp"
#include "small_spec.hpp"

namespace piezotune {
namespace {

using testing_support::PaperModel;
using testing_support::SmallSpecJson;

// The small spec's set (nominal plant and 3 draws of the +-10 % box, 50 nm quantisation,
// 20 nm noise, no delay) on the paper's 50 um, 10 Hz sine over 0.3 s (the error window
// is its last 2 periods), with data/paper_spec.json's variant and optimiser budget.
TuningSpec TenHertzSpec() {
  nlohmann::json j = SmallSpecJson();
  j["references"] = nlohmann::json::parse(R"([
    {"name": "10Hz", "reference": "sine:amplitude=5e-05,frequency=10,duration=0.3",
     "requirements": {"max_error_percent": 2}}])");
  j["variant"] = nlohmann::json::parse(R"({"control_law": "lyapunov", "nominal_term": "reference",
    "hysteresis_feedforward": true, "observer_model": "paper", "discretization": "implicit", "substeps": 1})");
  j["algorithm"] =
      nlohmann::json::parse(R"({"global": "isres", "global_evaluations": 300, "population": 40,
    "local": "cobyla", "local_evaluations": 150, "local_step": 0.3, "xtol": 1e-3})");
  return SpecFromJson(j, "ten_hertz_spec.json");
}

struct Logged {
  std::vector<double> x;
  Evaluation evaluation;
};

struct Column {
  TuningSpec spec = TenHertzSpec();
  GainSpace space{spec.bounds};
  ScenarioFactory factory{spec, PaperModel(), "m.json"};
  ColumnObjective objective{
      factory.Robust(spec.columns[0].reference, spec.variant, space.ToGains(space.center())),
      {},
      spec.columns[0].objective,
      ColumnConstraints{spec.u_range, {}},
      0.0,
      0};
};

ColumnOutcome TuneLogged(const Column& s, std::uint64_t seed, std::vector<Logged>& log,
                         const std::vector<double>* start = nullptr) {
  return TuneColumn(s.objective, s.space, s.spec.algorithm, seed, nullptr, {}, start,
                    [&](const std::vector<double>& x, const Evaluation& e) {
                      log.push_back({x, e});
                    });
}

TEST(TunerOptimalityTest, ResultIsTheBestFeasiblePointEvaluated) {
  const Column s;
  std::vector<Logged> log;
  const ColumnOutcome out = TuneLogged(s, 11, log);
  ASSERT_EQ(static_cast<int>(log.size()), out.evaluations);
  ASSERT_TRUE(out.feasible);
  double best = std::numeric_limits<double>::infinity();
  int feasible = 0;
  for (const Logged& l : log) {
    if (!l.evaluation.feasible) continue;
    ++feasible;
    EXPECT_LE(out.best.cost, l.evaluation.cost);
    best = std::min(best, l.evaluation.cost);
  }
  ASSERT_GE(feasible, 2) << "too few feasible points for the comparison to mean anything";
  EXPECT_EQ(out.best.cost, best);
  // The returned gains are that point: evaluating them again gives the same cost.
  const Evaluation again = s.objective.Evaluate(out.gains);
  EXPECT_TRUE(again.feasible);
  EXPECT_EQ(again.cost, out.best.cost);
  // And the log holds a spread: the best is not every point's cost.
  double worst = 0.0;
  for (const Logged& l : log)
    if (l.evaluation.feasible) worst = std::max(worst, l.evaluation.cost);
  EXPECT_GT(worst, best);
}

TEST(TunerOptimalityTest, ResultIsNoWorseThanItsStartPoint) {
  const Column s;
  std::vector<Logged> first;
  TuneLogged(s, 11, first);
  // A mediocre feasible point of that run: the median feasible cost.
  std::vector<Logged> feasible;
  for (const Logged& l : first)
    if (l.evaluation.feasible) feasible.push_back(l);
  ASSERT_GE(feasible.size(), 3u);
  std::sort(feasible.begin(), feasible.end(),
            [](const Logged& a, const Logged& b) { return a.evaluation.cost < b.evaluation.cost; });
  const Logged& start = feasible[feasible.size() / 2];
  const Evaluation at_start = s.objective.Evaluate(s.space.ToGains(start.x));
  ASSERT_TRUE(at_start.feasible);

  std::vector<Logged> log;
  const ColumnOutcome out = TuneLogged(s, 12, log, &start.x);
  ASSERT_FALSE(log.empty());
  EXPECT_EQ(log.front().x, start.x) << "the start is evaluated first";
  EXPECT_EQ(log.front().evaluation.cost, at_start.cost);
  EXPECT_TRUE(out.feasible);
  EXPECT_LE(out.best.cost, at_start.cost);
  for (const Logged& l : log) {
    if (l.evaluation.feasible) {
      EXPECT_LE(out.best.cost, l.evaluation.cost);
    }
  }
}

TEST(TunerOptimalityTest, TunedCostIsBelowThresholdsThatDoNotComeFromTheTuner) {
  const Column s;
  std::vector<Logged> log;
  const ColumnOutcome out = TuneLogged(s, 11, log);
  ASSERT_TRUE(out.feasible);
  // The cost is the worst-case steady-state error in % of the amplitude (error weight 1).
  EXPECT_EQ(out.best.cost, out.best.metrics.worst_error_percent);
  // Doing nothing (x = 0) is a 100 % error.
  EXPECT_LT(out.best.cost, 100.0);
  // Table 2's 10 Hz column (the paper's gains) in this setting.
  const Evaluation table2 = s.objective.Evaluate(GainSet{2.0e3, 9e5, 3.0e3, 3.0e3, 0.3});
  EXPECT_LT(out.best.cost, table2.cost);
  // The paper's 10 Hz target, the spec's requirement (data/paper_spec.json: <= 2 %).
  EXPECT_LE(out.best.cost, 2.0);
  EXPECT_LE(out.best.metrics.max_abs_u_cmd, s.spec.u_range.max);
}

}  // namespace
}  // namespace piezotune
