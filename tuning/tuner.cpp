#include "piezotune/tuning/tuner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <memory>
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
#include "piezotune/tuning/checkpoint.hpp"
#include "piezotune/tuning/worst_case.hpp"
#include "cmaes.hpp"
#include "lockstep.hpp"

namespace piezotune {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint64_t kOptimizerStream = 0x4e4c4f5054ULL;  // "NLOPT": per-column RNG seeds
// MLSL's own local searches (inside AUGLAG): a few evaluations each, so the global
// budget goes to exploring, not to polishing; the polish stage comes after.
constexpr int kMlslLocalEvaluations = 20;
constexpr std::uint64_t kStartStream = 0x5354415254ULL;  // "START": the multistart's hypercube
constexpr std::uint64_t kCmaesStream = 0x434d414553ULL;  // "CMAES": each instance's draws
constexpr std::uint64_t kRestartStream = 0x49504f50ULL;  // "IPOP": each instance's restart points
constexpr std::uint64_t kPolishStream = 0x504f4c495348ULL;  // "POLISH": the polishes' NLopt RNGs
constexpr double kCmaesInitialStep = 0.1;  // CMA-ES sigma0, of the log-gain box's width per axis
constexpr double kDesignShare = 0.25;      // of the CMA-ES stage's budget: the first, space-filling batch
constexpr double kDesignSeparation = 0.15;  // between two starts' means (cube units, Euclidean)
constexpr std::size_t kDesignBatch = 128;   // design points per batch (a stop is seen between two)
constexpr int kCmaesMaxPopulation = 256;   // IPOP doubles lambda up to this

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
  const std::vector<double>& best_x() const { return has_feasible_ ? best_feasible_x_ : least_violating_x_; }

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
    if (out.size() != points.size()) throw std::logic_error("ColumnEvaluations: the evaluator's answer count");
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
  Search(internal::PointEvaluator evaluate, StopFlags stop) : evaluate_(std::move(evaluate)), stop_(stop) {}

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

// Deb's rules: a feasible point before an infeasible one; feasible points by cost,
// infeasible ones by violation.
bool RanksBefore(const Evaluation& x, const Evaluation& y) {
  if (x.feasible != y.feasible) return x.feasible;
  return x.feasible ? x.cost < y.cost : x.violation < y.violation;
}

// The points e[begin, begin + count) in Deb's order (equals keep their order).
std::vector<int> RankPoints(const std::vector<Evaluation>& e, std::size_t begin, std::size_t count) {
  std::vector<int> order(count);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return RanksBefore(e[begin + static_cast<std::size_t>(a)], e[begin + static_cast<std::size_t>(b)]);
  });
  return order;
}

// The global stages whose rounds are batches of many points (and whose polish runs from
// several candidates in lockstep).
bool Batched(GlobalAlgorithm g) { return g == GlobalAlgorithm::kMultistart || g == GlobalAlgorithm::kCmaes; }

// `count` points of the log-gain box: the given start (the baseline) first, then a Latin
// hypercube (each dimension cut into as many strata as points, one point in each, at a
// uniform place), drawn from the column's seed.
std::vector<std::vector<double>> LatinHypercube(const GainSpace& space, int count, std::uint64_t seed,
                                                  const std::vector<double>* start) {
  std::vector<std::vector<double>> out;
  if (start) out.push_back(*start);
  const std::size_t cube = static_cast<std::size_t>(count) - out.size();
  if (cube == 0) return out;
  Random random(Random::Derive(seed, kStartStream));
  const std::size_t n = static_cast<std::size_t>(space.dimension());
  std::vector<std::vector<double>> points(cube, std::vector<double>(n));
  std::vector<std::size_t> strata(cube);
  for (std::size_t d = 0; d < n; ++d) {
    std::iota(strata.begin(), strata.end(), 0);
    for (std::size_t i = cube - 1; i > 0; --i) {  // Fisher-Yates
      const auto j = static_cast<std::size_t>(random.Uniform() * static_cast<double>(i + 1));
      std::swap(strata[i], strata[std::min(j, i)]);
    }
    const double lo = space.lower()[d], width = space.upper()[d] - lo;
    for (std::size_t k = 0; k < cube; ++k)
      points[k][d] = lo + width * (static_cast<double>(strata[k]) + random.Uniform()) / static_cast<double>(cube);
  }
  out.insert(out.end(), points.begin(), points.end());
  return out;
}

// One local search (the local algorithm, `budget` evaluations each) from each start, all
// in lockstep: each round of theirs is one batch of every waiting search's point. Returns
// each search's best, in start order; `report` gets the summed evaluations and the count
// of each termination.
std::vector<BestPoint> LocalSearchesInLockstep(const GainSpace& space, const AlgorithmSpec& algorithm,
                                               const std::vector<std::vector<double>>& starts, int budget,
                                               std::uint64_t seed, StopFlags stop, ColumnEvaluations& column,
                                               StageReport& report) {
  AlgorithmSpec each = algorithm;
  each.local = algorithm.local == LocalAlgorithm::kNone ? LocalAlgorithm::kCobyla : algorithm.local;
  each.local_evaluations = std::max(budget, 1);
  std::vector<std::unique_ptr<Search>> searches(starts.size());
  std::vector<StageReport> reports(starts.size());
  const int batches_before = column.batches();
  internal::RunInLockstep(
      starts.size(),
      [&](std::size_t k, const internal::PointEvaluator& evaluate) {
        nlopt::srand(static_cast<unsigned long>(Random::Derive(seed, k)));  // this thread's NLopt RNG
        searches[k] = std::make_unique<Search>(evaluate, stop);
        LocalStage(space, each, *searches[k], starts[k], reports[k]);
      },
      column.Batch());
  report.algorithm = ToString(each.local) + " from " + std::to_string(starts.size()) + " start" +
                     (starts.size() == 1 ? "" : "s") + " in lockstep";
  report.batches += column.batches() - batches_before;
  std::map<std::string, int> terminations;
  for (const StageReport& r : reports) {
    report.evaluations += r.evaluations;
    ++terminations[r.termination.empty() ? "interrupted" : r.termination];
  }
  report.termination.clear();
  for (const auto& [reason, n] : terminations)
    report.termination += (report.termination.empty() ? "" : ", ") + std::to_string(n) + " " + reason;
  std::vector<BestPoint> out;
  for (const std::unique_ptr<Search>& search : searches) out.push_back(search ? search->points() : BestPoint{});
  return out;
}

// The multistart stage: a local search from each of the multistart's points, with
// global_evaluations / starts evaluations each.
std::vector<BestPoint> MultistartStage(const GainSpace& space, const AlgorithmSpec& algorithm, std::uint64_t seed,
                                       const std::vector<double>* start, StopFlags stop, ColumnEvaluations& column,
                                       StageReport& report) {
  const std::vector<std::vector<double>> starts = LatinHypercube(space, algorithm.starts, seed, start);
  std::vector<BestPoint> out = LocalSearchesInLockstep(space, algorithm, starts, algorithm.global_evaluations / algorithm.starts,
                                                       seed, stop, column, report);
  report.algorithm = "multistart(" + report.algorithm + ")";
  return out;
}

// The design's evaluations, in batches of at most kDesignBatch points so that a stop
// request is seen within one; fewer than the design's points when stopped.
std::vector<Evaluation> EvaluateDesign(const std::vector<std::vector<double>>& design, StopFlags stop,
                                       ColumnEvaluations& column) {
  std::vector<Evaluation> out;
  for (std::size_t begin = 0; begin < design.size() && !stop.requested(); begin += kDesignBatch) {
    const auto first = design.begin() + static_cast<std::ptrdiff_t>(begin);
    const std::vector<Evaluation> e =
        column.Evaluate({first, first + static_cast<std::ptrdiff_t>(std::min(kDesignBatch, design.size() - begin))});
    out.insert(out.end(), e.begin(), e.end());
  }
  return out;
}

// The CMA-ES stage: a space-filling design, then `starts` instances from its best distinct
// points, each restarted with twice its population when it converges (IPOP), all in
// lockstep: a generation of every instance is one batch. A generation runs only if all of
// it fits in the budget. Each instance's best over its runs is its start's result.
std::vector<BestPoint> CmaesStage(const GainSpace& space, const AlgorithmSpec& algorithm, std::uint64_t seed,
                                   const std::vector<double>* start, StopFlags stop, ColumnEvaluations& column,
                                   StageReport& report) {
  const std::size_t n = static_cast<std::size_t>(space.dimension());
  std::vector<double> width(n);
  double widest = 0.0;
  for (std::size_t d = 0; d < n; ++d) widest = std::max(widest, width[d] = space.upper()[d] - space.lower()[d]);
  auto to_cube = [&](const std::vector<double>& x) {
    Eigen::VectorXd u(static_cast<Eigen::Index>(n));
    for (std::size_t d = 0; d < n; ++d) u[static_cast<Eigen::Index>(d)] = std::clamp((x[d] - space.lower()[d]) / width[d], 0.0, 1.0);
    return u;
  };
  auto from_cube = [&](const Eigen::VectorXd& u) {
    std::vector<double> x(n);
    for (std::size_t d = 0; d < n; ++d) x[d] = space.lower()[d] + width[d] * u[static_cast<Eigen::Index>(d)];
    return x;
  };
  const double tolerance = std::max(algorithm.xtol, 1e-12) / widest;
  struct Instance {
    std::unique_ptr<internal::CmaEs> es;
    BestPoint best;
    int restarts = 0;
    Random restart_points;
  };
  const int budget = algorithm.global_evaluations;
  const int batches_before = column.batches();
  // A space-filling design first: a Latin hypercube (the baseline first) of kDesignShare of
  // the budget. The instances start at its best points that lie at least
  // kDesignSeparation apart, and restart at the next such points (then at uniform ones).
  const auto starts = static_cast<std::size_t>(algorithm.starts);
  const int design_size = std::min(budget, std::max(algorithm.starts, static_cast<int>(kDesignShare * budget)));
  const std::vector<std::vector<double>> design = LatinHypercube(space, design_size, seed, start);
  const std::vector<Evaluation> design_evaluations = EvaluateDesign(design, stop, column);
  if (design_evaluations.size() < design.size()) {  // stopped: the design's points so far are the result
    report.algorithm = "cmaes(" + std::to_string(starts) + " starts, ipop)";
    report.evaluations = static_cast<int>(design_evaluations.size());
    report.batches = column.batches() - batches_before;
    report.termination = "interrupted";
    BestPoint found;
    for (std::size_t i = 0; i < design_evaluations.size(); ++i) found.Add(design[i], design_evaluations[i]);
    return {found};
  }
  int used = design_size, restarts = 0;
  std::vector<Eigen::VectorXd> means;  // every start's mean so far (cube)
  std::vector<std::size_t> design_order;
  for (const int i : RankPoints(design_evaluations, 0, design.size())) design_order.push_back(static_cast<std::size_t>(i));
  std::size_t next_design = 0;
  auto next_start = [&](Random& uniform, Eigen::VectorXd& mean, std::optional<std::size_t>& from_design) {
    for (; next_design < design_order.size(); ++next_design) {
      const Eigen::VectorXd u = to_cube(design[design_order[next_design]]);
      if (std::all_of(means.begin(), means.end(),
                      [&](const Eigen::VectorXd& m) { return (m - u).norm() >= kDesignSeparation; })) {
        from_design = design_order[next_design++];
        mean = u;
        means.push_back(mean);
        return;
      }
    }
    from_design.reset();
    mean.resize(static_cast<Eigen::Index>(n));
    for (std::size_t d = 0; d < n; ++d) mean[static_cast<Eigen::Index>(d)] = uniform.Uniform();
    means.push_back(mean);
  };
  std::vector<Instance> instances;
  for (std::size_t k = 0; k < starts; ++k) {
    Instance i{nullptr, {}, 0, Random(Random::Derive(Random::Derive(seed, kRestartStream), k))};
    Eigen::VectorXd mean;
    std::optional<std::size_t> from_design;
    next_start(i.restart_points, mean, from_design);
    if (from_design) i.best.Add(design[*from_design], design_evaluations[*from_design]);
    i.es = std::make_unique<internal::CmaEs>(mean, kCmaesInitialStep, algorithm.population,
                                              Random::Derive(Random::Derive(seed, kCmaesStream), k));
    instances.push_back(std::move(i));
  }
  report.termination = "budget";
  for (;;) {
    if (stop.requested()) {
      report.termination = "interrupted";
      break;
    }
    std::vector<std::vector<double>> points;
    std::vector<std::size_t> owner_begin;  // per instance: where its generation starts (or npos)
    for (Instance& i : instances) {
      const int lambda = i.es->lambda();
      if (used + static_cast<int>(points.size()) + lambda > budget) {
        owner_begin.push_back(std::string::npos);
        continue;
      }
      owner_begin.push_back(points.size());
      for (const Eigen::VectorXd& u : i.es->Ask()) points.push_back(from_cube(u));
    }
    if (points.empty()) break;
    const std::vector<Evaluation> e = column.Evaluate(points);
    used += static_cast<int>(points.size());
    for (std::size_t k = 0; k < instances.size(); ++k) {
      if (owner_begin[k] == std::string::npos) continue;
      Instance& i = instances[k];
      const auto lambda = static_cast<std::size_t>(i.es->lambda());
      for (std::size_t j = 0; j < lambda; ++j) i.best.Add(points[owner_begin[k] + j], e[owner_begin[k] + j]);
      i.es->Tell(RankPoints(e, owner_begin[k], lambda));
      if (!i.es->Converged(tolerance)) continue;
      // IPOP: again from the next start, with twice the population.
      Eigen::VectorXd mean;
      std::optional<std::size_t> from_design;
      next_start(i.restart_points, mean, from_design);
      const int next_lambda = std::min(2 * i.es->lambda(), kCmaesMaxPopulation);
      ++i.restarts;
      ++restarts;
      i.es = std::make_unique<internal::CmaEs>(
          mean, kCmaesInitialStep, next_lambda,
          Random::Derive(Random::Derive(Random::Derive(seed, kCmaesStream), k), static_cast<std::uint64_t>(i.restarts)));
    }
  }
  report.algorithm = "cmaes(" + std::to_string(instances.size()) + " starts, ipop)";
  report.evaluations = used;
  report.batches = column.batches() - batches_before;
  report.termination += ", " + std::to_string(restarts) + " restart" + (restarts == 1 ? "" : "s");
  std::vector<BestPoint> out;
  for (const Instance& i : instances) out.push_back(i.best);
  return out;
}

// The searches' best points, best first (Deb's order; equals keep their order), each once.
std::vector<std::vector<double>> StartsOf(const std::vector<BestPoint>& found) {
  std::vector<const BestPoint*> ranked;
  for (const BestPoint& b : found)
    if (b.has_any()) ranked.push_back(&b);
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const BestPoint* a, const BestPoint* b) { return RanksBefore(a->best(), b->best()); });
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
                      const std::vector<std::vector<double>>& starts, const std::vector<double>& found_costs,
                      std::uint64_t seed, StopFlags stop, ColumnEvaluations& column, ColumnOutcome& out) {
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
  const std::vector<BestPoint> polished = LocalSearchesInLockstep(
      space, algorithm, starts, algorithm.local_evaluations, Random::Derive(seed, kPolishStream), stop, column, out.local);
  out.agreement = AgreementOfStarts(CostsOf(polished));
  out.candidates = StartsOf(polished);
}

// `start`: the global stage's first point (the legacy stages: also the polish's rival);
// `starts` (with no multistart or CMA-ES stage): polish from each of these, in lockstep.
ColumnOutcome SearchImpl(const DecisionBatchEvaluator& evaluate, const GainSpace& space,
                         const AlgorithmSpec& algorithm, std::uint64_t seed, StopFlags stop,
                         const EvaluationCallback& on_evaluation, const std::vector<double>* start,
                         const EvaluationObserver& on_point, const std::vector<std::vector<double>>& starts = {}) {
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
    int global_budget = algorithm.global == GlobalAlgorithm::kNone ? 0 : algorithm.global_evaluations;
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
    const std::vector<double> polish_start = column.best().has_any() ? column.best().best_x() : space.center();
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
      out.local.termination = first.termination + "; " + (second.termination.empty() ? "interrupted" : second.termination);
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

// A column task's part of the checkpoint: the batches to replay, and where to record.
struct TaskJournal {
  TuneCheckpoint* checkpoint = nullptr;
  std::size_t task = 0;
  const std::vector<RecordedBatch>* replay = nullptr;
  std::size_t next = 0;  // the next batch to replay
};

// The objective on decision vectors; with a journal (a tune with a checkpoint), a recorded
// batch is replayed (it must be asked for the same points) and a new one is recorded.
DecisionBatchEvaluator ObjectiveOnPoints(const ColumnObjective& objective, const GainSpace& space,
                                         TaskJournal* journal) {
  return [&objective, &space, journal](const std::vector<std::vector<double>>& points) {
    const std::uint64_t hash = journal ? PointsHash(points) : 0;
    if (journal && journal->replay && journal->next < journal->replay->size()) {
      const RecordedBatch& recorded = (*journal->replay)[journal->next++];
      if (recorded.points_hash != hash || recorded.evaluations.size() != points.size())
        throw InputError(journal->checkpoint->path().string() + ": batch " + std::to_string(journal->next) +
                         " of task " + std::to_string(journal->task) +
                         " was recorded for other points than this run asks for (the checkpoint does not fit this "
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

ColumnOutcome TuneColumnImpl(const ColumnObjective& objective, const GainSpace& space,
                             const AlgorithmSpec& algorithm, std::uint64_t seed, StopFlags stop,
                             const EvaluationCallback& on_evaluation, const std::vector<double>* start,
                             const EvaluationObserver& on_point, const std::vector<std::vector<double>>& starts = {},
                             TaskJournal* journal = nullptr) {
  ColumnOutcome out = SearchImpl(ObjectiveOnPoints(objective, space, journal), space, algorithm, seed, stop,
                                 on_evaluation, start, on_point, starts);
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

std::string SearchAgreement::warning() const {
  if (!warn()) return "";
  return "fewer than " + std::to_string(kMinAgreeingStarts) + " starts agree: the optimum may not be the global one";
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
  return TuneColumnImpl(objective, space, algorithm, seed, StopFlags{stop, nullptr}, on_evaluation, start,
                        on_point);
}

ColumnOutcome SearchGains(const DecisionBatchEvaluator& evaluate, const GainSpace& space,
                          const AlgorithmSpec& algorithm, std::uint64_t seed, const std::atomic<bool>* stop,
                          const std::vector<double>* start) {
  return SearchImpl(evaluate, space, algorithm, seed, StopFlags{stop, nullptr}, {}, start, {});
}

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
  std::vector<std::optional<GainSet>> starts(spec.columns.size());
  if (spec.start == StartPoint::kBaseline) {
    const GainTable baseline = ReadGainTable(spec.baseline->file);
    for (std::size_t c = 0; c < spec.columns.size(); ++c)
      for (const GainColumn& b : baseline.columns)
        if (b.name == spec.columns[c].name) starts[c] = b.gains;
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
      const Variant& run_variant = column.variant ? *column.variant : variants[v];
      Task t(GainSpace(spec.bounds, run_variant.harmonics));
      t.variant = v;
      t.column = c;
      t.run_variant = run_variant;
      t.probe = t.space.ToGains(t.space.center());
      if (starts[c]) t.start = t.space.FromGains(*starts[c]);
      t.constraints.u_range = spec.u_range;
      if (column.reference.kind == SignalKind::kStep) t.constraints.max_overshoot_percent = column.requirements.max_overshoot_percent;
      t.whole = feasibility[c].included;
      t.active = FirstActiveSet(feasibility[c], spec.analysis, has_nominal);
      if (column.objective.weights.bandwidth > 0.0)
        t.sweep = factory.Sweep(spec.sweep, false, t.run_variant, t.probe);
      const std::vector<Scenario> whole = factory.Robust(column.reference, t.run_variant, t.probe, t.whole);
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
      const GainSpace& space = task.space;
      std::vector<Scenario> active = factory.Robust(column.reference, task.run_variant, task.probe, task.active);
      const std::size_t task_index = task.variant * spec.columns.size() + task.column;
      TaskJournal journal{options.checkpoint, task_index, nullptr, 0};
      if (options.checkpoint && task_index < options.checkpoint->recorded().size())
        journal.replay = &options.checkpoint->recorded()[task_index];
      TaskJournal* const journal_if_any = options.checkpoint ? &journal : nullptr;
      auto tune_on = [&](const std::vector<Scenario>& set, const AlgorithmSpec& a, const std::vector<double>* x0,
                         const std::vector<std::vector<double>>& candidates) {
        const ColumnObjective objective(set, task.sweep, column.objective, task.constraints,
                                        column.requirements.min_bandwidth.value_or(0.0), options.threads);
        const std::int64_t samples = objective.samples_per_evaluation();
        return TuneColumnImpl(objective, space, a, seed, stop,
                              [&](int, const Evaluation& best, bool feasible) { report(task, samples, &best, feasible); },
                              x0, {}, candidates, journal_if_any);
      };
      ColumnOutcome outcome = tune_on(active, algorithm, task.start ? &*task.start : nullptr, {});
      // Then the worst-case rounds: analyse the whole set and the box at the gains, grow
      // the active set by the worst plant if it is significantly worse, polish again.
      WorstCaseRounds(spec, factory, column, task.run_variant, task.constraints, task.whole, task.active,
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
