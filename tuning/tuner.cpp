#include "piezotune/tuning/tuner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <numeric>
#include <optional>
#include <sstream>

#include "piezotune/error.hpp"
#include "piezotune/internal/tuning/margin_requirements.hpp"
#include "piezotune/internal/tuning/search.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/cluster.hpp"
#include "piezotune/sim/parallel.hpp"
#include "piezotune/sim/random.hpp"
#include "piezotune/tuning/checkpoint.hpp"
#include "piezotune/tuning/reachability.hpp"
#include "piezotune/tuning/worst_case.hpp"

namespace piezotune {

namespace {

using internal::Batched;
using internal::Clock;
using internal::Since;
using internal::StopFlags;
using internal::TaskJournal;
using internal::TuneColumnImpl;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint64_t kOptimizerStream = 0x4e4c4f5054ULL;  // "NLOPT": per-column RNG seeds

std::string ShortNumber(double v) {
  std::ostringstream s;
  s.precision(3);
  s << v;
  return s.str();
}

// Ranks variants: feasible in every column first, then more columns meeting their
// requirements, then the lower worst requirement ratio, then the lower total cost.
bool Better(const VariantOutcome& a, const VariantOutcome& b) {
  auto meets = [](const VariantOutcome& v) {
    return std::count_if(v.assessments.begin(), v.assessments.end(),
                         [](const ColumnAssessment& c) { return c.meets; });
  };
  auto cost = [](const VariantOutcome& v) {
    double total = 0.0;
    for (const ColumnOutcome& c : v.columns) total += c.best.cost;
    return total;
  };
  if (a.feasible != b.feasible) return a.feasible;
  if (meets(a) != meets(b)) return meets(a) > meets(b);
  if (a.score != b.score) return a.score < b.score;
  return cost(a) < cost(b);
}

}  // namespace

namespace {

// One column of one variant: the robust set, the active set, and the worst-case rounds.
struct Task {
  explicit Task(GainSpace column_space) : space(std::move(column_space)) {}
  std::size_t variant = 0, column = 0;
  Variant run_variant;  // the column's own variant, else the searched one
  ColumnConstraints constraints;
  std::vector<std::size_t> whole;   // plants of the robust set this column runs
  std::vector<std::size_t> active;  // the first active set (indices into plants())
  std::vector<Scenario> sweep;      // nominal sweep when the objective weighs bandwidth
  std::int64_t planned = 0;         // samples if the whole budget is used
  GainSpace space;                  // the column's decision vector (its variant's harmonics)
  GainSet probe;                    // the space's centre: the gains the scenarios are built with
  std::optional<std::vector<double>> start;  // the baseline's column, in the space
};

// The first active set: the nominal plant (if in the set) and the `count` others with
// the highest feasibility bound; every plant when there is no analysis.
std::vector<std::size_t> FirstActiveSet(const ReferenceFeasibility& f, const AnalysisSpec& analysis,
                                        bool has_nominal) {
  if (analysis.rounds == 0) return f.included;
  std::vector<std::size_t> rest, out;
  for (const std::size_t p : f.included) {
    if (has_nominal && p == 0)
      out.push_back(p);
    else
      rest.push_back(p);
  }
  std::stable_sort(rest.begin(), rest.end(),
                   [&](std::size_t a, std::size_t b) { return f.excess[a] > f.excess[b]; });
  rest.resize(
      std::min<std::size_t>(rest.size(), static_cast<std::size_t>(analysis.initial_plants)));
  out.insert(out.end(), rest.begin(), rest.end());
  std::sort(out.begin(), out.end());
  return out;
}

// Plants no controller can track under U, per column; each joins result.infeasible.
std::vector<ReferenceFeasibility> CheckFeasibility(const TuningSpec& spec,
                                                   const ScenarioFactory& factory,
                                                   TuneResult& result) {
  std::vector<ReferenceFeasibility> feasibility;
  for (const SpecColumn& column : spec.columns) {
    feasibility.push_back(factory.Feasibility(column.reference));
    for (const std::size_t p : feasibility.back().infeasible) {
      const FeasibilityBound& b = feasibility.back().bounds[p];
      result.infeasible.push_back(
          {{factory.plants()[p].label, b.peak_voltage, b.min_voltage, b.max_voltage}, column.name});
    }
  }
  return feasibility;
}

// Start points: the baseline's column of the same name, or none (the centre).
std::vector<std::optional<GainSet>> BaselineStarts(const TuningSpec& spec) {
  std::vector<std::optional<GainSet>> starts(spec.columns.size());
  if (spec.start != StartPoint::kBaseline) return starts;
  const GainTable baseline = ReadBaseline(spec);
  for (std::size_t c = 0; c < spec.columns.size(); ++c)
    for (const GainColumn& b : baseline.columns)
      if (b.name == spec.columns[c].name) starts[c] = b.gains;
  return starts;
}

// A scenario the spec builds that does not validate is the spec's column's fault.
void ValidateColumnRuns(const TuningSpec& spec, std::size_t c, const std::vector<Scenario>& runs) {
  for (const Scenario& s : runs) {
    try {
      s.Validate();
    } catch (const std::invalid_argument& e) {
      throw InputError(spec.file + ": /references/" + std::to_string(c) + ": " + e.what());
    }
  }
}

// Column c tuned for variant v (the column's own variant, if it has one).
Task MakeTask(const TuningSpec& spec, const ScenarioFactory& factory,
              const ReferenceFeasibility& feasibility, const std::optional<GainSet>& start,
              const Variant& variant, std::size_t v, std::size_t c) {
  const AlgorithmSpec& algorithm = spec.algorithm;
  const int budget = algorithm.column_budget();
  const SpecColumn& column = spec.columns[c];
  const Variant& run_variant = column.variant ? *column.variant : variant;
  Task t(GainSpace(spec.bounds, run_variant.harmonics));
  t.variant = v;
  t.column = c;
  t.run_variant = run_variant;
  t.probe = t.space.ToGains(t.space.center());
  if (start) t.start = t.space.FromGains(*start);
  t.constraints = ConstraintsOfColumn(spec, column);
  t.whole = feasibility.included;
  t.active = FirstActiveSet(feasibility, spec.analysis, spec.robustness.include_nominal);
  if (column.objective.weights.bandwidth > 0.0)
    t.sweep = factory.Sweep(spec.sweep, false, t.run_variant, t.probe);
  const std::vector<Scenario> whole =
      factory.Robust(column.reference, t.run_variant, t.probe, t.whole);
  ValidateColumnRuns(spec, c, whole);
  ValidateColumnRuns(spec, c, t.sweep);
  const std::int64_t whole_samples = CountSamples(whole);
  const std::int64_t per_plant =
      whole.empty() ? 0 : whole_samples / static_cast<std::int64_t>(t.whole.size());
  const std::int64_t active =
      per_plant * static_cast<std::int64_t>(t.active.size()) + CountSamples(t.sweep);
  t.planned = budget * active +
              spec.analysis.rounds * (whole_samples + spec.analysis.search_evaluations * per_plant +
                                      algorithm.local_evaluations * (active + per_plant));
  return t;
}

// Task indices, longest first: the pool then ends together.
std::vector<std::size_t> LongestFirst(const std::vector<Task>& tasks) {
  std::vector<std::size_t> order(tasks.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return tasks[a].planned > tasks[b].planned;
  });
  return order;
}

// The progress of every column, serialised: samples done, evaluations, each column's best.
class TuneProgressReport {
 public:
  TuneProgressReport(const TuningSpec& spec, const TuneOptions& options,
                     const std::vector<Task>& tasks)
      : spec_(spec), options_(options), best_per_column_(spec.columns.size()) {
    for (const Task& t : tasks) progress_.work_total += t.planned;
  }

  void operator()(const Task& task, std::int64_t samples, const Evaluation* best, bool feasible) {
    std::lock_guard<std::mutex> lock(mutex_);
    progress_.work_done = std::min(progress_.work_done + samples, progress_.work_total);
    if (best) {
      ++progress_.evaluations;
      Best& b = best_per_column_[task.column];
      if (!b.seen || (feasible && (!b.feasible || best->cost < b.cost)) ||
          (!b.feasible && !feasible && best->cost < b.cost)) {
        b.cost = best->cost;
        b.feasible = feasible;
        b.seen = true;
      }
    }
    if (!options_.progress) return;
    std::string detail;
    for (std::size_t c = 0; c < spec_.columns.size(); ++c) {
      if (!detail.empty()) detail += " | ";
      const Best& bc = best_per_column_[c];
      detail += spec_.columns[c].name + " " +
                (bc.seen ? ShortNumber(bc.cost) + (bc.feasible ? "" : "*") : "-");
    }
    progress_.detail = detail;
    options_.progress(progress_);
  }

 private:
  struct Best {
    double cost = kInf;
    bool feasible = false, seen = false;
  };
  const TuningSpec& spec_;
  const TuneOptions& options_;
  std::mutex mutex_;
  TuneProgress progress_;
  std::vector<Best> best_per_column_;
};

// One task: the search on its first active set, then the worst-case rounds.
ColumnOutcome RunTask(const Task& task, const TuningSpec& spec, const ScenarioFactory& factory,
                      const TuneOptions& options, StopFlags stop, TuneProgressReport& report) {
  const SpecColumn& column = spec.columns[task.column];
  const AlgorithmSpec& algorithm = spec.algorithm;
  AlgorithmSpec polish = algorithm;  // the retune after the active set grows
  polish.global = GlobalAlgorithm::kNone;
  // Per column, not per variant: a variant tuned inside a search gets the same
  // gains as when it is the spec's only variant.
  const std::uint64_t seed =
      Random::Derive(Random::Derive(spec.search_stream_seed(), kOptimizerStream), task.column);
  const GainSpace& space = task.space;
  std::vector<Scenario> active =
      factory.Robust(column.reference, task.run_variant, task.probe, task.active);
  const std::size_t task_index = task.variant * spec.columns.size() + task.column;
  TaskJournal journal{options.checkpoint, task_index, nullptr, 0};
  if (options.checkpoint && task_index < options.checkpoint->recorded().size())
    journal.replay = &options.checkpoint->recorded()[task_index];
  TaskJournal* const journal_if_any = options.checkpoint ? &journal : nullptr;
  auto tune_on = [&](const std::vector<Scenario>& set, const AlgorithmSpec& a,
                     const std::vector<double>* x0,
                     const std::vector<std::vector<double>>& candidates) {
    const ColumnObjective objective(set, task.sweep, column.objective, task.constraints,
                                    column.requirements.min_bandwidth.value_or(0.0),
                                    options.threads);
    const std::int64_t samples = objective.samples_per_evaluation();
    return TuneColumnImpl(
        objective, space, a, seed, stop,
        [&](int, const Evaluation& best, bool feasible) { report(task, samples, &best, feasible); },
        x0, {}, candidates, journal_if_any);
  };
  ColumnOutcome outcome = tune_on(active, algorithm, task.start ? &*task.start : nullptr, {});
  // Then the worst-case rounds: analyse the whole set and the box at the gains, grow
  // the active set by the worst plant if it is significantly worse, polish again.
  WorstCaseRounds(
      spec, factory, column, task.run_variant, task.constraints, task.whole, task.active,
      std::move(active),
      [&](const std::vector<Scenario>& set, const ColumnOutcome& current) {
        // A batched search polishes all its candidates again, in lockstep.
        if (Batched(algorithm.global)) return tune_on(set, polish, nullptr, current.candidates);
        return tune_on(set, polish, &current.x, {});
      },
      [&] { return stop.requested(); },
      [&](std::int64_t samples) { report(task, samples, nullptr, false); },
      [&](const std::vector<double>& x) { return space.ToGains(x); }, options.threads, outcome);
  outcome.interrupted = outcome.interrupted || stop.requested();
  outcome.name = column.name;
  return outcome;
}

// Every task, longest first, each on one thread of the pool; its evaluations run their
// batches on TBB as well (RunBatch nests in ParallelFor). On several MPI ranks the columns
// run one after the other, since every rank must reach RunBatch's collectives in the same
// order; each batch is split across the ranks instead (sim/cluster.hpp), on the threads
// of each. The first task to fail stops the others, and its exception is rethrown.
void RunTasks(const std::vector<Task>& tasks, const TuningSpec& spec,
              const ScenarioFactory& factory, const TuneOptions& options, TuneResult& result) {
  TuneProgressReport report(spec, options, tasks);
  const std::vector<std::size_t> order = LongestFirst(tasks);
  std::atomic<bool> abort{false};
  const StopFlags stop{options.stop, &abort};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  const int column_threads = cluster::Size() > 1 ? 1 : options.threads;
  ParallelFor(order.size(), column_threads, [&](std::size_t k) {
    if (abort) return;
    const Task& task = tasks[order[k]];
    try {
      result.variants[task.variant].columns[task.column] =
          RunTask(task, spec, factory, options, stop, report);
    } catch (...) {
      std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
      abort = true;
    }
  });
  if (failure) std::rethrow_exception(failure);
}

// Each variant's columns assessed over the whole robust set; its score is the worst.
void AssessVariants(const TuningSpec& spec, const ScenarioFactory& factory, int threads,
                    TuneResult& result) {
  for (VariantOutcome& v : result.variants) {
    v.feasible = true;
    v.score = 0.0;
    for (std::size_t c = 0; c < spec.columns.size(); ++c) {
      const ColumnOutcome& o = v.columns[c];
      v.feasible = v.feasible && o.feasible;
      result.evaluations += o.evaluations;
      result.samples += o.samples;
      result.batch_seconds += o.batch_seconds;
      result.column_seconds += o.seconds;
      if (o.evaluations == 0) continue;
      const Variant& run_variant = spec.columns[c].variant ? *spec.columns[c].variant : v.variant;
      v.assessments.push_back(
          AssessColumn(spec, factory, spec.columns[c], o.gains, run_variant, threads));
      v.score = std::max(v.score, v.assessments.back().score());
    }
    if (v.assessments.size() != spec.columns.size()) v.score = kInf;
  }
}

}  // namespace

void TuneOptions::Validate() const { RequireThreads(threads, "TuneOptions::threads"); }

TuneResult Tune(const TuningSpec& spec, const ModelFile& model, const std::string& model_file,
                const TuneOptions& options) {
  spec.Validate();
  options.Validate();
  const auto start = Clock::now();
  const ScenarioFactory factory(spec, model, model_file, options.threads);
  const std::vector<Variant> variants = spec.variants_to_search();
  TuneResult result;
  // Plants no controller can track under U: refused, or excluded from the column's runs.
  const std::vector<ReferenceFeasibility> feasibility = CheckFeasibility(spec, factory, result);
  RequireReachableColumns(spec, factory, feasibility);  // before any search: bad input
  if (spec.infeasible == InfeasiblePolicy::kError && !result.infeasible.empty()) {
    result.refused = true;
    result.complete = false;
    result.wall_seconds = Since(start);
    return result;
  }
  const std::vector<std::optional<GainSet>> starts = BaselineStarts(spec);
  std::vector<Task> tasks;
  for (std::size_t v = 0; v < variants.size(); ++v)
    for (std::size_t c = 0; c < spec.columns.size(); ++c)
      tasks.push_back(MakeTask(spec, factory, feasibility[c], starts[c], variants[v], v, c));
  result.variants.resize(variants.size());
  for (std::size_t v = 0; v < variants.size(); ++v) {
    result.variants[v].variant = variants[v];
    result.variants[v].columns.resize(spec.columns.size());
  }
  RunTasks(tasks, spec, factory, options, result);
  result.complete = !(options.stop && options.stop->load());
  const auto assess_start = Clock::now();
  AssessVariants(spec, factory, options.threads, result);
  result.assessment_seconds = Since(assess_start);
  for (std::size_t v = 1; v < result.variants.size(); ++v)
    if (Better(result.variants[v], result.variants[result.winner]))
      result.winner = static_cast<int>(v);
  result.feasible = result.variants[result.winner].feasible;
  if (result.complete)
    MarginsOfWinner({spec, model, model_file, factory, options.threads, options.stop},
                    options.margins, result);
  result.wall_seconds = Since(start);
  return result;
}

}  // namespace piezotune
