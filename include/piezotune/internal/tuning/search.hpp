#pragma once
// The tuner's search (internal to the tuning library): a column's evaluations, NLopt's view
// of them, and the stages the tuner chains. tuner.cpp runs them per column; the stages
// live in search_stages.cpp (NLopt, the multistart and the lockstep polish), cmaes_stage.cpp
// and search.cpp (the stages chained, a column's outcome).

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <exception>
#include <functional>
#include <nlopt.hpp>
#include <string>
#include <vector>

#include "piezotune/internal/tuning/lockstep.hpp"
#include "piezotune/tuning/checkpoint.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune::internal {

using Clock = std::chrono::steady_clock;
inline double Since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

struct StopFlags {
  const std::atomic<bool>* user = nullptr;
  const std::atomic<bool>* internal = nullptr;
  bool requested() const {
    return (user && user->load(std::memory_order_relaxed)) ||
           (internal && internal->load(std::memory_order_relaxed));
  }
};

using EvaluationCallback = std::function<void(int, const Evaluation&, bool)>;

// The best of a stream of evaluated points: the lowest-cost feasible one, else the least
// violating (ties: the lower cost); the first of equals stays.
class BestPoint {
 public:
  void Add(const std::vector<double>& x, const Evaluation& e) {
    ++count_;
    if (e.feasible && (!has_feasible_ || e.cost < best_feasible_.cost)) {
      has_feasible_ = true;
      best_feasible_ = e;
      best_feasible_x_ = x;
    }
    if (least_violating_x_.empty() || e.violation < least_violating_.violation ||
        (e.violation == least_violating_.violation && e.cost < least_violating_.cost)) {
      least_violating_ = e;
      least_violating_x_ = x;
    }
  }
  bool has_feasible() const { return has_feasible_; }
  bool has_any() const { return count_ > 0; }
  int count() const { return count_; }
  const Evaluation& best() const { return has_feasible_ ? best_feasible_ : least_violating_; }
  const std::vector<double>& best_x() const {
    return has_feasible_ ? best_feasible_x_ : least_violating_x_;
  }

 private:
  int count_ = 0;
  bool has_feasible_ = false;
  Evaluation best_feasible_, least_violating_;
  std::vector<double> best_feasible_x_, least_violating_x_;
};

// A column's evaluations: every point of every search goes through Evaluate (a batch of
// points, one RunBatch), which keeps the column's best, its counts and calls the
// callbacks, in batch order.
class ColumnEvaluations {
 public:
  ColumnEvaluations(const DecisionBatchEvaluator& evaluate, const EvaluationCallback& callback,
                    const EvaluationObserver& observer)
      : evaluate_(evaluate), callback_(callback), observer_(observer) {}

  std::vector<Evaluation> Evaluate(const std::vector<std::vector<double>>& points) {
    std::vector<Evaluation> out = evaluate_(points);
    if (out.size() != points.size())
      throw std::logic_error("ColumnEvaluations: the evaluator's answer count");
    ++batches_;
    for (std::size_t i = 0; i < points.size(); ++i) {
      batch_seconds_ += out[i].batch_seconds;
      best_.Add(points[i], out[i]);
      if (observer_) observer_(points[i], out[i]);
      if (callback_) callback_(best_.count(), best_.best(), best_.has_feasible());
    }
    return out;
  }
  // One point at a time (the serial stages).
  internal::PointEvaluator Single() {
    return [this](const std::vector<double>& x) { return Evaluate({x}).front(); };
  }
  internal::BatchEvaluator Batch() {
    return [this](const std::vector<std::vector<double>>& points) { return Evaluate(points); };
  }
  const BestPoint& best() const { return best_; }
  double batch_seconds() const { return batch_seconds_; }
  int batches() const { return batches_; }

 private:
  const DecisionBatchEvaluator& evaluate_;
  const EvaluationCallback& callback_;
  const EvaluationObserver& observer_;
  BestPoint best_;
  double batch_seconds_ = 0.0;
  int batches_ = 0;
};

// One search's view of the evaluations, for NLopt: a one-point cache (NLopt asks for the
// objective and then the constraint at the same x), the stage budget, the stop flags,
// and the best point of this search.
class Search {
 public:
  Search(internal::PointEvaluator evaluate, StopFlags stop)
      : evaluate_(std::move(evaluate)), stop_(stop) {}

  void BeginStage(int budget) {
    stage_budget_ = budget;
    stage_evaluations_ = 0;
    stop_reason_.clear();
  }
  int stage_evaluations() const { return stage_evaluations_; }
  const std::string& stop_reason() const { return stop_reason_; }
  std::exception_ptr error() const { return error_; }

  // Thunks for NLopt's C-style callbacks. Throwing nlopt::forced_stop from a callback
  // makes NLopt's C++ wrapper stop the run gracefully.
  static double Cost(unsigned n, const double* x, double* gradient, void* data) {
    (void)gradient;
    return static_cast<Search*>(data)->At(n, x).cost;
  }
  static double Violation(unsigned n, const double* x, double* gradient, void* data) {
    (void)gradient;
    return static_cast<Search*>(data)->At(n, x).violation;
  }

  // Evaluates one point outside any NLopt run (the start point) as a stage of its own.
  void EvaluateOutside(const std::vector<double>& x) {
    BeginStage(1);
    try {
      At(static_cast<unsigned>(x.size()), x.data());
    } catch (const nlopt::forced_stop&) {
      if (error_) std::rethrow_exception(error_);
    }
  }

  const BestPoint& points() const { return points_; }

 private:
  const Evaluation& At(unsigned n, const double* x) {
    if (has_last_ && std::equal(x, x + n, last_x_.begin())) return last_;
    if (stop_.requested()) {
      stop_reason_ = "interrupted";
      throw nlopt::forced_stop();
    }
    if (stage_evaluations_ >= stage_budget_) {
      stop_reason_ = "budget";
      throw nlopt::forced_stop();
    }
    try {
      last_x_.assign(x, x + n);
      last_ = evaluate_(last_x_);
      has_last_ = true;
    } catch (...) {
      has_last_ = false;
      error_ = std::current_exception();
      stop_reason_ = "error";
      throw nlopt::forced_stop();
    }
    ++stage_evaluations_;
    points_.Add(last_x_, last_);
    return last_;
  }

  internal::PointEvaluator evaluate_;
  StopFlags stop_;
  bool has_last_ = false;
  std::vector<double> last_x_;
  Evaluation last_;
  int stage_budget_ = 0, stage_evaluations_ = 0;
  std::string stop_reason_;
  std::exception_ptr error_;
  BestPoint points_;
};

// Deb's rules (feasible first, then by cost or by violation), and a batch's points so ranked.
bool RanksBefore(const Evaluation& x, const Evaluation& y);
std::vector<int> RankPoints(const std::vector<Evaluation>& e, std::size_t begin, std::size_t count);
// The global stages whose rounds are batches of many points (multistart, cmaes).
bool Batched(GlobalAlgorithm g);
std::vector<std::vector<double>> LatinHypercube(const GainSpace& space, int count,
                                                std::uint64_t seed,
                                                const std::vector<double>* start);

// The serial NLopt stages of one search.
void GlobalStage(const GainSpace& space, const AlgorithmSpec& a, const std::vector<double>& x0,
                 int budget, Search& search, StageReport& report);
void LocalStage(const GainSpace& space, const AlgorithmSpec& a, Search& search,
                std::vector<double> start, StageReport& report);

// The batched stages: each search's best, in start order.
std::vector<BestPoint> LocalSearchesInLockstep(const GainSpace& space,
                                               const AlgorithmSpec& algorithm,
                                               const std::vector<std::vector<double>>& starts,
                                               int budget, std::uint64_t seed, StopFlags stop,
                                               ColumnEvaluations& column, StageReport& report);
std::vector<BestPoint> MultistartStage(const GainSpace& space, const AlgorithmSpec& algorithm,
                                       std::uint64_t seed, const std::vector<double>* start,
                                       StopFlags stop, ColumnEvaluations& column,
                                       StageReport& report);
std::vector<BestPoint> CmaesStage(const GainSpace& space, const AlgorithmSpec& algorithm,
                                  std::uint64_t seed, const std::vector<double>* start,
                                  StopFlags stop, ColumnEvaluations& column, StageReport& report);

// A column task's part of the checkpoint: the batches to replay, and where to record.
struct TaskJournal {
  TuneCheckpoint* checkpoint = nullptr;
  std::size_t task = 0;
  const std::vector<RecordedBatch>* replay = nullptr;
  std::size_t next = 0;  // the next batch to replay
};

// One column's search: the stages of `algorithm` over `evaluate` (search.cpp).
ColumnOutcome SearchImpl(const DecisionBatchEvaluator& evaluate, const GainSpace& space,
                         const AlgorithmSpec& algorithm, std::uint64_t seed, StopFlags stop,
                         const EvaluationCallback& on_evaluation, const std::vector<double>* start,
                         const EvaluationObserver& on_point,
                         const std::vector<std::vector<double>>& starts = {});
// The same over a column objective, with the column's checkpoint journal when there is one.
ColumnOutcome TuneColumnImpl(const ColumnObjective& objective, const GainSpace& space,
                             const AlgorithmSpec& algorithm, std::uint64_t seed, StopFlags stop,
                             const EvaluationCallback& on_evaluation,
                             const std::vector<double>* start, const EvaluationObserver& on_point,
                             const std::vector<std::vector<double>>& starts = {},
                             TaskJournal* journal = nullptr);

}  // namespace piezotune::internal
