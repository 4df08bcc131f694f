#include "piezotune/tuning/tuner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <numeric>
#include <optional>
#include <sstream>

#include <nlopt.hpp>

#include "piezotune/io/gain_table.hpp"
#include "piezotune/error.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/cluster.hpp"
#include "piezotune/sim/parallel.hpp"
#include "piezotune/sim/random.hpp"
#include "piezotune/tuning/worst_case.hpp"

namespace piezotune {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint64_t kOptimizerStream = 0x4e4c4f5054ULL;  // "NLOPT": per-column RNG seeds
// MLSL's own local searches (inside AUGLAG): a few evaluations each, so the global
// budget goes to exploring, not to polishing; the polish stage comes after.
constexpr int kMlslLocalEvaluations = 20;

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point start) {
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

// The state of one column's search: a one-point cache (NLopt asks for the objective
// and then the constraint at the same x), the best points seen, the stage budget.
class Search {
 public:
  Search(const ColumnObjective& objective, const GainSpace& space, StopFlags stop,
         const EvaluationCallback& callback, const EvaluationObserver& observer)
      : objective_(objective), space_(space), stop_(stop), callback_(callback), observer_(observer) {}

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

  bool has_feasible() const { return has_feasible_; }
  const Evaluation& best() const { return has_feasible_ ? best_feasible_ : least_violating_; }
  const std::vector<double>& best_x() const { return has_feasible_ ? best_feasible_x_ : least_violating_x_; }
  bool has_any() const { return evaluations_ > 0; }
  int evaluations() const { return evaluations_; }
  double batch_seconds() const { return batch_seconds_; }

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
      last_ = objective_.Evaluate(space_.ToGains(last_x_));
      has_last_ = true;
    } catch (...) {
      has_last_ = false;
      error_ = std::current_exception();
      stop_reason_ = "error";
      throw nlopt::forced_stop();
    }
    ++stage_evaluations_;
    ++evaluations_;
    batch_seconds_ += last_.batch_seconds;
    if (observer_) observer_(last_x_, last_);
    if (last_.feasible && (!has_feasible_ || last_.cost < best_feasible_.cost)) {
      has_feasible_ = true;
      best_feasible_ = last_;
      best_feasible_x_ = last_x_;
    }
    if (least_violating_x_.empty() || last_.violation < least_violating_.violation ||
        (last_.violation == least_violating_.violation && last_.cost < least_violating_.cost)) {
      least_violating_ = last_;
      least_violating_x_ = last_x_;
    }
    if (callback_) callback_(evaluations_, best(), has_feasible_);
    return last_;
  }

  const ColumnObjective& objective_;
  const GainSpace& space_;
  StopFlags stop_;
  const EvaluationCallback& callback_;
  const EvaluationObserver& observer_;
  bool has_last_ = false;
  std::vector<double> last_x_;
  Evaluation last_;
  int stage_budget_ = 0, stage_evaluations_ = 0, evaluations_ = 0;
  std::string stop_reason_;
  std::exception_ptr error_;
  bool has_feasible_ = false;
  Evaluation best_feasible_, least_violating_;
  std::vector<double> best_feasible_x_, least_violating_x_;
  double batch_seconds_ = 0.0;
};

std::string ResultName(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "success";
    case nlopt::STOPVAL_REACHED: return "stopval reached";
    case nlopt::FTOL_REACHED: return "ftol reached";
    case nlopt::XTOL_REACHED: return "xtol reached";
    case nlopt::MAXEVAL_REACHED: return "budget";
    case nlopt::MAXTIME_REACHED: return "maxtime reached";
    default: return "nlopt result " + std::to_string(static_cast<int>(r));
  }
}

// Runs one configured optimiser from x; fills the stage report.
void RunStage(nlopt::opt& opt, Search& search, std::vector<double> x, int budget,
              StageReport& report) {
  search.BeginStage(budget);
  opt.set_min_objective(&Search::Cost, &search);
  opt.add_inequality_constraint(&Search::Violation, &search, 0.0);
  // NLopt counts calls, the search counts new evaluations: a stage's first call may be
  // the cached start point, so NLopt gets one more and the search enforces `budget`.
  opt.set_maxeval(budget + 1);
  double value = 0.0;
  try {
    report.termination = ResultName(opt.optimize(x, value));
  } catch (const nlopt::forced_stop&) {
    report.termination = search.stop_reason().empty() ? "forced stop" : search.stop_reason();
  } catch (const nlopt::roundoff_limited&) {
    report.termination = "roundoff limited";
  }
  report.evaluations = search.stage_evaluations();
  if (search.error()) std::rethrow_exception(search.error());
}

void SetBounds(nlopt::opt& opt, const GainSpace& space) {
  opt.set_lower_bounds(space.lower());
  opt.set_upper_bounds(space.upper());
}

void GlobalStage(const GainSpace& space, const AlgorithmSpec& a, const std::vector<double>& x0,
                 int budget, Search& search, StageReport& report) {
  const unsigned n = static_cast<unsigned>(space.dimension());
  report.algorithm = ToString(a.global);
  if (a.global == GlobalAlgorithm::kNone || budget <= 0) {
    report.termination = "skipped";
    return;
  }
  if (a.global == GlobalAlgorithm::kIsres || a.global == GlobalAlgorithm::kOrigDirectL) {
    nlopt::opt opt(a.global == GlobalAlgorithm::kIsres ? nlopt::GN_ISRES : nlopt::GN_ORIG_DIRECT_L, n);
    SetBounds(opt, space);
    if (a.population > 0 && a.global == GlobalAlgorithm::kIsres)
      opt.set_population(static_cast<unsigned>(a.population));
    RunStage(opt, search, x0, budget, report);
    return;
  }
  // No native nonlinear constraints: an augmented Lagrangian around the global method.
  nlopt::algorithm inner_algorithm = nlopt::GN_DIRECT_L;
  if (a.global == GlobalAlgorithm::kCrs2) inner_algorithm = nlopt::GN_CRS2_LM;
  if (a.global == GlobalAlgorithm::kMlslLds) inner_algorithm = nlopt::G_MLSL_LDS;
  nlopt::opt inner(inner_algorithm, n);
  SetBounds(inner, space);
  inner.set_maxeval(budget + 1);
  if (a.population > 0 && a.global == GlobalAlgorithm::kCrs2)
    inner.set_population(static_cast<unsigned>(a.population));
  if (a.global == GlobalAlgorithm::kMlslLds) {
    nlopt::opt local(nlopt::LN_BOBYQA, n);
    local.set_xtol_abs(std::max(a.xtol, 1e-2));
    local.set_maxeval(kMlslLocalEvaluations);
    inner.set_local_optimizer(local);
  }
  nlopt::opt outer(nlopt::AUGLAG, n);
  SetBounds(outer, space);
  outer.set_local_optimizer(inner);
  report.algorithm = "auglag(" + report.algorithm + ")";
  RunStage(outer, search, x0, budget, report);
}

void LocalStage(const GainSpace& space, const AlgorithmSpec& a, Search& search,
                std::vector<double> start, StageReport& report) {
  const unsigned n = static_cast<unsigned>(space.dimension());
  report.algorithm = ToString(a.local);
  if (a.local == LocalAlgorithm::kNone || a.local_evaluations == 0) {
    report.termination = "skipped";
    return;
  }
  const std::vector<double> step(n, a.local_step);
  const std::vector<double> xtol(n, a.xtol);
  if (a.local == LocalAlgorithm::kCobyla) {
    nlopt::opt opt(nlopt::LN_COBYLA, n);
    SetBounds(opt, space);
    opt.set_initial_step(step);
    opt.set_xtol_abs(xtol);
    RunStage(opt, search, start, a.local_evaluations, report);
    return;
  }
  nlopt::algorithm inner_algorithm = nlopt::LN_BOBYQA;
  if (a.local == LocalAlgorithm::kSbplx) inner_algorithm = nlopt::LN_SBPLX;
  if (a.local == LocalAlgorithm::kNelderMead) inner_algorithm = nlopt::LN_NELDERMEAD;
  nlopt::opt inner(inner_algorithm, n);
  SetBounds(inner, space);
  inner.set_initial_step(step);
  inner.set_xtol_abs(xtol);
  inner.set_maxeval(a.local_evaluations + 1);
  nlopt::opt outer(nlopt::AUGLAG, n);
  SetBounds(outer, space);
  outer.set_xtol_abs(xtol);
  outer.set_local_optimizer(inner);
  report.algorithm = "auglag(" + report.algorithm + ")";
  RunStage(outer, search, start, a.local_evaluations, report);
}

ColumnOutcome TuneColumnImpl(const ColumnObjective& objective, const GainSpace& space,
                             const AlgorithmSpec& algorithm, std::uint64_t seed, StopFlags stop,
                             const EvaluationCallback& on_evaluation,
                             const std::vector<double>* start, const EvaluationObserver& on_point) {
  const auto started = Clock::now();
  // NLopt's RNG is thread-local: seeding here makes this column's stochastic stages
  // reproducible whatever else runs on other threads.
  nlopt::srand(static_cast<unsigned long>(seed));
  Search search(objective, space, stop, on_evaluation, on_point);
  ColumnOutcome out;
  const std::vector<double> x0 = start ? *start : space.center();
  int global_budget = algorithm.global == GlobalAlgorithm::kNone ? 0 : algorithm.global_evaluations;
  int start_evaluations = 0;
  double start_cost = kInf;
  if (start && !stop.requested()) {
    search.EvaluateOutside(x0);  // counted in the global stage's budget
    start_evaluations = search.evaluations();
    if (start_evaluations > 0) start_cost = search.best().cost;
    global_budget = std::max(global_budget - start_evaluations, 0);
  }
  GlobalStage(space, algorithm, x0, global_budget, search, out.global);
  out.global.evaluations += start_evaluations;
  const std::vector<double> polish_start = search.has_any() ? search.best_x() : space.center();
  if (stop.requested()) {
    out.local.algorithm = ToString(algorithm.local);
    out.local.termination = "interrupted";
  } else if (!start || polish_start == x0 || !(start_cost < search.best().cost)) {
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
    out.local.termination = first.termination + "; " + (second.termination.empty() ? "interrupted" : second.termination);
  }
  out.interrupted = stop.requested();
  out.evaluations = search.evaluations();
  out.feasible = search.has_feasible();
  if (search.has_any()) {
    out.x = search.best_x();
    out.best = search.best();
  } else {
    out.x = space.center();
  }
  out.gains = space.ToGains(out.x);
  out.seconds = Since(started);
  out.batch_seconds = search.batch_seconds();
  out.samples = static_cast<std::int64_t>(out.evaluations) * objective.samples_per_evaluation();
  return out;
}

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

ColumnOutcome TuneColumn(const ColumnObjective& objective, const GainSpace& space,
                         const AlgorithmSpec& algorithm, std::uint64_t seed,
                         const std::atomic<bool>* stop,
                         const std::function<void(int, const Evaluation&, bool)>& on_evaluation,
                         const std::vector<double>* start, const EvaluationObserver& on_point) {
  return TuneColumnImpl(objective, space, algorithm, seed, StopFlags{stop, nullptr}, on_evaluation, start,
                        on_point);
}

namespace {

// One column of one variant: the robust set, the active set, and the worst-case rounds.
struct Task {
  std::size_t variant = 0, column = 0;
  Variant run_variant;  // the column's own variant, else the searched one
  ColumnConstraints constraints;
  std::vector<std::size_t> whole;   // plants of the robust set this column runs
  std::vector<std::size_t> active;  // the first active set (indices into plants())
  std::vector<Scenario> sweep;      // nominal sweep when the objective weighs bandwidth
  std::int64_t planned = 0;         // samples if the whole budget is used
};

// The first active set: the nominal plant (if in the set) and the `count` others with
// the highest feasibility bound; every plant when there is no analysis.
std::vector<std::size_t> FirstActiveSet(const ReferenceFeasibility& f, const AnalysisSpec& analysis,
                                        bool has_nominal) {
  if (analysis.rounds == 0) return f.included;
  std::vector<std::size_t> rest, out;
  for (const std::size_t p : f.included) {
    if (has_nominal && p == 0) out.push_back(p);
    else rest.push_back(p);
  }
  std::stable_sort(rest.begin(), rest.end(), [&](std::size_t a, std::size_t b) { return f.excess[a] > f.excess[b]; });
  rest.resize(std::min<std::size_t>(rest.size(), static_cast<std::size_t>(analysis.initial_plants)));
  out.insert(out.end(), rest.begin(), rest.end());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

void TuneOptions::Validate() const {
  detail::Require(threads >= 0 && threads <= 4096, "TuneOptions::threads", threads,
          "0 <= threads <= 4096 (0: all hardware threads)");
}

TuneResult Tune(const TuningSpec& spec, const ModelFile& model, const std::string& model_file,
                const TuneOptions& options) {
  spec.Validate();
  options.Validate();
  const auto start = Clock::now();
  const ScenarioFactory factory(spec, model, model_file, options.threads);
  const GainSpace space(spec.bounds);
  const std::vector<Variant> variants = spec.variants_to_search();
  const GainSet probe_gains = space.ToGains(space.center());
  TuneResult result;

  // Plants no controller can track under U: refused, or excluded from the column's runs.
  std::vector<ReferenceFeasibility> feasibility;
  for (const SpecColumn& column : spec.columns) {
    feasibility.push_back(factory.Feasibility(column.reference));
    for (const std::size_t p : feasibility.back().infeasible) {
      const FeasibilityBound& b = feasibility.back().bounds[p];
      result.infeasible.push_back({{factory.plants()[p].label, b.peak_voltage, b.min_voltage, b.max_voltage}, column.name});
    }
  }
  if (spec.infeasible == InfeasiblePolicy::kError && !result.infeasible.empty()) {
    result.refused = true;
    result.complete = false;
    result.wall_seconds = Since(start);
    return result;
  }

  // Start points: the baseline's column of the same name, or the centre.
  std::vector<std::optional<std::vector<double>>> starts(spec.columns.size());
  if (spec.start == StartPoint::kBaseline) {
    const GainTable baseline = ReadGainTable(spec.baseline->file);
    for (std::size_t c = 0; c < spec.columns.size(); ++c)
      for (const GainColumn& b : baseline.columns)
        if (b.name == spec.columns[c].name) starts[c] = space.FromGains(b.gains);
  }

  std::vector<Task> tasks;
  const AlgorithmSpec& algorithm = spec.algorithm;
  const int budget = (algorithm.global == GlobalAlgorithm::kNone ? 0 : algorithm.global_evaluations) +
                     (algorithm.local == LocalAlgorithm::kNone ? 0 : algorithm.local_evaluations);
  const bool has_nominal = spec.robustness.include_nominal;
  AlgorithmSpec polish = algorithm;  // the retune after the active set grows
  polish.global = GlobalAlgorithm::kNone;
  for (std::size_t v = 0; v < variants.size(); ++v) {
    for (std::size_t c = 0; c < spec.columns.size(); ++c) {
      const SpecColumn& column = spec.columns[c];
      Task t;
      t.variant = v;
      t.column = c;
      t.run_variant = column.variant ? *column.variant : variants[v];
      t.constraints.u_range = spec.u_range;
      if (column.reference.kind == SignalKind::kStep) t.constraints.max_overshoot_percent = column.requirements.max_overshoot_percent;
      t.whole = feasibility[c].included;
      t.active = FirstActiveSet(feasibility[c], spec.analysis, has_nominal);
      if (column.objective.weights.bandwidth > 0.0)
        t.sweep = factory.Sweep(spec.sweep, false, t.run_variant, probe_gains);
      const std::vector<Scenario> whole = factory.Robust(column.reference, t.run_variant, probe_gains, t.whole);
      for (const std::vector<Scenario>* set : {&whole, static_cast<const std::vector<Scenario>*>(&t.sweep)})
        for (const Scenario& s : *set) {
          try {
            s.Validate();
          } catch (const std::invalid_argument& e) {
            throw InputError(spec.file + ": /references/" + std::to_string(c) + ": " + e.what());
          }
        }
      const std::int64_t whole_samples = CountSamples(whole);
      const std::int64_t per_plant = whole.empty() ? 0 : whole_samples / static_cast<std::int64_t>(t.whole.size());
      const std::int64_t active = per_plant * static_cast<std::int64_t>(t.active.size()) + CountSamples(t.sweep);
      t.planned = budget * active + spec.analysis.rounds * (whole_samples + spec.analysis.search_evaluations * per_plant +
                                                            algorithm.local_evaluations * (active + per_plant));
      tasks.push_back(std::move(t));
    }
  }
  // Longest first: the pool then ends together.
  std::vector<std::size_t> order(tasks.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return tasks[a].planned > tasks[b].planned; });

  result.variants.resize(variants.size());
  for (std::size_t v = 0; v < variants.size(); ++v) {
    result.variants[v].variant = variants[v];
    result.variants[v].columns.resize(spec.columns.size());
  }

  // Progress, serialised.
  std::mutex progress_mutex;
  TuneProgress progress;
  for (const Task& t : tasks) progress.work_total += t.planned;
  struct Best {
    double cost = kInf;
    bool feasible = false, seen = false;
  };
  std::vector<Best> best_per_column(spec.columns.size());
  auto report = [&](const Task& task, std::int64_t samples, const Evaluation* best, bool feasible) {
    std::lock_guard<std::mutex> lock(progress_mutex);
    progress.work_done = std::min(progress.work_done + samples, progress.work_total);
    if (best) {
      ++progress.evaluations;
      Best& b = best_per_column[task.column];
      if (!b.seen || (feasible && (!b.feasible || best->cost < b.cost)) || (!b.feasible && !feasible && best->cost < b.cost)) {
        b.cost = best->cost;
        b.feasible = feasible;
        b.seen = true;
      }
    }
    if (!options.progress) return;
    std::string detail;
    for (std::size_t c = 0; c < spec.columns.size(); ++c) {
      if (!detail.empty()) detail += " | ";
      const Best& bc = best_per_column[c];
      detail += spec.columns[c].name + " " + (bc.seen ? ShortNumber(bc.cost) + (bc.feasible ? "" : "*") : "-");
    }
    progress.detail = detail;
    options.progress(progress);
  };

  std::atomic<bool> abort{false};
  const StopFlags stop{options.stop, &abort};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  // One column optimisation per index (longest first), each on one thread of the pool;
  // its evaluations run their batches on TBB as well (RunBatch nests in ParallelFor). On
  // several MPI ranks the columns run one after the other, since every rank must reach
  // RunBatch's collectives in the same order; each batch is split across the ranks
  // instead (sim/cluster.hpp), on the threads of each.
  const int column_threads = cluster::Size() > 1 ? 1 : options.threads;
  ParallelFor(order.size(), column_threads, [&](std::size_t k) {
    if (abort) return;
    const Task& task = tasks[order[k]];
    const SpecColumn& column = spec.columns[task.column];
    try {
      // Per column, not per variant: a variant tuned inside a search gets the same
      // gains as when it is the spec's only variant.
      const std::uint64_t seed = Random::Derive(Random::Derive(spec.seed, kOptimizerStream), task.column);
      std::vector<Scenario> active = factory.Robust(column.reference, task.run_variant, probe_gains, task.active);
      auto tune_on = [&](const std::vector<Scenario>& set, const AlgorithmSpec& a, const std::vector<double>* x0) {
        const ColumnObjective objective(set, task.sweep, column.objective, task.constraints,
                                        column.requirements.min_bandwidth.value_or(0.0), options.threads);
        const std::int64_t samples = objective.samples_per_evaluation();
        return TuneColumnImpl(objective, space, a, seed, stop,
                              [&](int, const Evaluation& best, bool feasible) { report(task, samples, &best, feasible); },
                              x0, {});
      };
      ColumnOutcome outcome = tune_on(active, algorithm, starts[task.column] ? &*starts[task.column] : nullptr);
      // Then the worst-case rounds: analyse the whole set and the box at the gains, grow
      // the active set by the worst plant if it is significantly worse, polish again.
      WorstCaseRounds(spec, factory, column, task.run_variant, task.constraints, task.whole, task.active,
                      std::move(active),
                      [&](const std::vector<Scenario>& set, const std::vector<double>& x) {
                        return tune_on(set, polish, &x);
                      },
                      [&] { return stop.requested(); },
                      [&](std::int64_t samples) { report(task, samples, nullptr, false); }, options.threads, outcome);
      outcome.interrupted = outcome.interrupted || stop.requested();
      outcome.name = column.name;
      result.variants[task.variant].columns[task.column] = std::move(outcome);
    } catch (...) {
      std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
      abort = true;
    }
  });
  if (failure) std::rethrow_exception(failure);

  result.complete = !(options.stop && options.stop->load());
  const auto assess_start = Clock::now();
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
      v.assessments.push_back(AssessColumn(spec, factory, spec.columns[c], o.gains, run_variant, options.threads));
      v.score = std::max(v.score, v.assessments.back().score());
    }
    if (v.assessments.size() != spec.columns.size()) v.score = kInf;
  }
  result.assessment_seconds = Since(assess_start);
  for (std::size_t v = 1; v < result.variants.size(); ++v)
    if (Better(result.variants[v], result.variants[result.winner])) result.winner = static_cast<int>(v);
  result.feasible = result.variants[result.winner].feasible;
  result.wall_seconds = Since(start);
  return result;
}

}  // namespace piezotune
