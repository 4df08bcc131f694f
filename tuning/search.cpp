#include "piezotune/internal/tuning/search.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <string>
#include <vector>

#include "piezotune/error.hpp"
#include "piezotune/sim/random.hpp"

namespace piezotune {

namespace internal {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint64_t kPolishStream = 0x504f4c495348ULL;  // "POLISH": the polishes' NLopt RNGs

// The searches' best points, best first (Deb's order; equals keep their order), each once.
std::vector<std::vector<double>> StartsOf(const std::vector<BestPoint>& found) {
  std::vector<const BestPoint*> ranked;
  for (const BestPoint& b : found)
    if (b.has_any()) ranked.push_back(&b);
  std::stable_sort(ranked.begin(), ranked.end(), [](const BestPoint* a, const BestPoint* b) {
    return RanksBefore(a->best(), b->best());
  });
  std::vector<std::vector<double>> out;
  for (const BestPoint* b : ranked)
    if (std::find(out.begin(), out.end(), b->best_x()) == out.end()) out.push_back(b->best_x());
  return out;
}

// Each search's best feasible cost (+inf: none), in search order.
std::vector<double> CostsOf(const std::vector<BestPoint>& found) {
  std::vector<double> costs;
  for (const BestPoint& p : found) costs.push_back(p.has_feasible() ? p.best().cost : kInf);
  return costs;
}

// The polish: a local search from each start, in lockstep, local_evaluations each. The
// column's candidates are the polished points, best first; its agreement is theirs.
void PolishCandidates(const GainSpace& space, const AlgorithmSpec& algorithm,
                      const std::vector<std::vector<double>>& starts,
                      const std::vector<double>& found_costs, std::uint64_t seed, StopFlags stop,
                      ColumnEvaluations& column, ColumnOutcome& out) {
  out.local.algorithm = ToString(algorithm.local);
  if (stop.requested() || starts.empty()) {
    out.local.termination = "interrupted";
    return;
  }
  if (algorithm.local == LocalAlgorithm::kNone || algorithm.local_evaluations == 0) {
    out.local.termination = "skipped";
    out.candidates = starts;
    out.agreement = AgreementOfStarts(found_costs);
    return;
  }
  const std::vector<BestPoint> polished =
      LocalSearchesInLockstep(space, algorithm, starts, algorithm.local_evaluations,
                              Random::Derive(seed, kPolishStream), stop, column, out.local);
  out.agreement = AgreementOfStarts(CostsOf(polished));
  out.candidates = StartsOf(polished);
}

// The objective on decision vectors; with a journal (a tune with a checkpoint), a recorded
// batch is replayed (it must be asked for the same points) and a new one is recorded.
DecisionBatchEvaluator ObjectiveOnPoints(const ColumnObjective& objective, const GainSpace& space,
                                         TaskJournal* journal) {
  return [&objective, &space, journal](const std::vector<std::vector<double>>& points) {
    const std::uint64_t hash = journal ? PointsHash(points) : 0;
    if (journal && journal->replay && journal->next < journal->replay->size()) {
      const RecordedBatch& recorded = (*journal->replay)[journal->next++];
      if (recorded.points_hash != hash || recorded.evaluations.size() != points.size())
        throw InputError(journal->checkpoint->path().string() + ": batch " +
                         std::to_string(journal->next) + " of task " +
                         std::to_string(journal->task) +
                         " was recorded for other points than this run asks for (the checkpoint "
                         "does not fit this "
                         "run); remove it to start over");
      return recorded.evaluations;
    }
    std::vector<GainSet> gains;
    gains.reserve(points.size());
    for (const std::vector<double>& x : points) gains.push_back(space.ToGains(x));
    std::vector<Evaluation> out = objective.EvaluateMany(gains);
    if (journal) journal->checkpoint->Record(journal->task, {hash, out});
    return out;
  };
}

}  // namespace

// `start`: the global stage's first point (the legacy stages: also the polish's rival);
// `starts` (with no multistart or CMA-ES stage): polish from each of these, in lockstep.
ColumnOutcome SearchImpl(const DecisionBatchEvaluator& evaluate, const GainSpace& space,
                         const AlgorithmSpec& algorithm, std::uint64_t seed, StopFlags stop,
                         const EvaluationCallback& on_evaluation, const std::vector<double>* start,
                         const EvaluationObserver& on_point,
                         const std::vector<std::vector<double>>& starts) {
  const auto started = Clock::now();
  // NLopt's RNG is thread-local: seeding here makes this column's stochastic stages
  // reproducible whatever else runs on other threads.
  nlopt::srand(static_cast<unsigned long>(seed));
  ColumnEvaluations column(evaluate, on_evaluation, on_point);
  ColumnOutcome out;
  const std::vector<double> x0 = start ? *start : space.center();
  if (Batched(algorithm.global)) {
    // The global stage's per-start bests, each polished (in lockstep); their agreement.
    std::vector<BestPoint> found;
    if (!stop.requested())
      found = algorithm.global == GlobalAlgorithm::kCmaes
                  ? CmaesStage(space, algorithm, seed, start, stop, column, out.global)
                  : MultistartStage(space, algorithm, seed, start, stop, column, out.global);
    PolishCandidates(space, algorithm, StartsOf(found), CostsOf(found), seed, stop, column, out);
  } else if (!starts.empty()) {
    PolishCandidates(space, algorithm, starts, {}, seed, stop, column, out);
  } else {
    Search search(column.Single(), stop);
    int global_budget =
        algorithm.global == GlobalAlgorithm::kNone ? 0 : algorithm.global_evaluations;
    int start_evaluations = 0;
    double start_cost = kInf;
    if (start && !stop.requested()) {
      search.EvaluateOutside(x0);  // counted in the global stage's budget
      start_evaluations = column.best().count();
      if (start_evaluations > 0) start_cost = column.best().best().cost;
      global_budget = std::max(global_budget - start_evaluations, 0);
    }
    GlobalStage(space, algorithm, x0, global_budget, search, out.global);
    out.global.evaluations += start_evaluations;
    const std::vector<double> polish_start =
        column.best().has_any() ? column.best().best_x() : space.center();
    if (stop.requested()) {
      out.local.algorithm = ToString(algorithm.local);
      out.local.termination = "interrupted";
    } else if (!start || polish_start == x0 || !(start_cost < column.best().best().cost)) {
      LocalStage(space, algorithm, search, polish_start, out.local);
    } else {
      // The start has a lower cost than the best point kept (which is feasible), so it is
      // infeasible yet promising: the global stage ranks any feasible point above it. Two
      // polishes, half the budget each: from the global stage's best and from the start.
      AlgorithmSpec half = algorithm;
      half.local_evaluations = algorithm.local_evaluations / 2;
      StageReport first, second;
      LocalStage(space, half, search, polish_start, first);
      half.local_evaluations = algorithm.local_evaluations - first.evaluations;
      if (!stop.requested()) LocalStage(space, half, search, x0, second);
      out.local.algorithm = first.algorithm + " from the global best, then from the start";
      out.local.evaluations = first.evaluations + second.evaluations;
      out.local.termination = first.termination + "; " +
                              (second.termination.empty() ? "interrupted" : second.termination);
    }
  }
  out.interrupted = stop.requested();
  out.evaluations = column.best().count();
  out.batches = column.batches();
  out.feasible = column.best().has_feasible();
  if (column.best().has_any()) {
    out.x = column.best().best_x();
    out.best = column.best().best();
  } else {
    out.x = space.center();
  }
  out.gains = space.ToGains(out.x);
  out.seconds = Since(started);
  out.batch_seconds = column.batch_seconds();
  return out;
}

ColumnOutcome TuneColumnImpl(const ColumnObjective& objective, const GainSpace& space,
                             const AlgorithmSpec& algorithm, std::uint64_t seed, StopFlags stop,
                             const EvaluationCallback& on_evaluation,
                             const std::vector<double>* start, const EvaluationObserver& on_point,
                             const std::vector<std::vector<double>>& starts, TaskJournal* journal) {
  ColumnOutcome out = SearchImpl(ObjectiveOnPoints(objective, space, journal), space, algorithm,
                                 seed, stop, on_evaluation, start, on_point, starts);
  out.samples = static_cast<std::int64_t>(out.evaluations) * objective.samples_per_evaluation();
  return out;
}

}  // namespace internal

std::string SearchAgreement::warning() const {
  if (!warn()) return "";
  return "fewer than " + std::to_string(kMinAgreeingStarts) +
         " starts agree: the optimum may not be the global one";
}

SearchAgreement AgreementOfStarts(std::vector<double> costs) {
  SearchAgreement a;
  a.starts = static_cast<int>(costs.size());
  a.costs = std::move(costs);
  if (a.costs.empty()) return a;
  const double best = *std::min_element(a.costs.begin(), a.costs.end());
  for (const double c : a.costs) {
    if (!std::isfinite(c)) continue;
    ++a.feasible;
    if (c <= best * (1.0 + kAgreementTolerance)) ++a.agreeing;
    a.best_cost = std::min(a.best_cost, c);
    a.worst_cost = a.feasible == 1 ? c : std::max(a.worst_cost, c);
  }
  return a;
}

ColumnOutcome TuneColumn(const ColumnObjective& objective, const GainSpace& space,
                         const AlgorithmSpec& algorithm, std::uint64_t seed,
                         const std::atomic<bool>* stop,
                         const std::function<void(int, const Evaluation&, bool)>& on_evaluation,
                         const std::vector<double>* start, const EvaluationObserver& on_point) {
  return internal::TuneColumnImpl(objective, space, algorithm, seed,
                                  internal::StopFlags{stop, nullptr}, on_evaluation, start,
                                  on_point);
}

ColumnOutcome SearchGains(const DecisionBatchEvaluator& evaluate, const GainSpace& space,
                          const AlgorithmSpec& algorithm, std::uint64_t seed,
                          const std::atomic<bool>* stop, const std::vector<double>* start) {
  return internal::SearchImpl(evaluate, space, algorithm, seed, internal::StopFlags{stop, nullptr},
                              {}, start, {});
}

}  // namespace piezotune
