#include <algorithm>
#include <map>
#include <memory>
#include <nlopt.hpp>
#include <numeric>
#include <string>
#include <vector>

#include "piezotune/internal/tuning/search.hpp"
#include "piezotune/sim/random.hpp"

namespace piezotune::internal {

namespace {

// MLSL's own local searches (inside AUGLAG): a few evaluations each, so the global
// budget goes to exploring, not to polishing; the polish stage comes after.
constexpr int kMlslLocalEvaluations = 20;
constexpr std::uint64_t kStartStream = 0x5354415254ULL;  // "START": the multistart's hypercube

std::string ResultName(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS:
      return "success";
    case nlopt::STOPVAL_REACHED:
      return "stopval reached";
    case nlopt::FTOL_REACHED:
      return "ftol reached";
    case nlopt::XTOL_REACHED:
      return "xtol reached";
    case nlopt::MAXEVAL_REACHED:
      return "budget";
    case nlopt::MAXTIME_REACHED:
      return "maxtime reached";
    default:
      return "nlopt result " + std::to_string(static_cast<int>(r));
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

}  // namespace

void GlobalStage(const GainSpace& space, const AlgorithmSpec& a, const std::vector<double>& x0,
                 int budget, Search& search, StageReport& report) {
  const unsigned n = static_cast<unsigned>(space.dimension());
  report.algorithm = ToString(a.global);
  if (a.global == GlobalAlgorithm::kNone || budget <= 0) {
    report.termination = "skipped";
    return;
  }
  if (a.global == GlobalAlgorithm::kIsres || a.global == GlobalAlgorithm::kOrigDirectL) {
    nlopt::opt opt(a.global == GlobalAlgorithm::kIsres ? nlopt::GN_ISRES : nlopt::GN_ORIG_DIRECT_L,
                   n);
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
std::vector<int> RankPoints(const std::vector<Evaluation>& e, std::size_t begin,
                            std::size_t count) {
  std::vector<int> order(count);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return RanksBefore(e[begin + static_cast<std::size_t>(a)],
                       e[begin + static_cast<std::size_t>(b)]);
  });
  return order;
}

// The global stages whose rounds are batches of many points (and whose polish runs from
// several candidates in lockstep).
bool Batched(GlobalAlgorithm g) {
  return g == GlobalAlgorithm::kMultistart || g == GlobalAlgorithm::kCmaes;
}

// `count` points of the log-gain box: the given start (the baseline) first, then a Latin
// hypercube (each dimension cut into as many strata as points, one point in each, at a
// uniform place), drawn from the column's seed.
std::vector<std::vector<double>> LatinHypercube(const GainSpace& space, int count,
                                                std::uint64_t seed,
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
      points[k][d] = lo + width * (static_cast<double>(strata[k]) + random.Uniform()) /
                              static_cast<double>(cube);
  }
  out.insert(out.end(), points.begin(), points.end());
  return out;
}

// One local search (the local algorithm, `budget` evaluations each) from each start, all
// in lockstep: each round of theirs is one batch of every waiting search's point. Returns
// each search's best, in start order; `report` gets the summed evaluations and the count
// of each termination.
std::vector<BestPoint> LocalSearchesInLockstep(const GainSpace& space,
                                               const AlgorithmSpec& algorithm,
                                               const std::vector<std::vector<double>>& starts,
                                               int budget, std::uint64_t seed, StopFlags stop,
                                               ColumnEvaluations& column, StageReport& report) {
  AlgorithmSpec each = algorithm;
  each.local = algorithm.local == LocalAlgorithm::kNone ? LocalAlgorithm::kCobyla : algorithm.local;
  each.local_evaluations = std::max(budget, 1);
  std::vector<std::unique_ptr<Search>> searches(starts.size());
  std::vector<StageReport> reports(starts.size());
  const int batches_before = column.batches();
  internal::RunInLockstep(
      starts.size(),
      [&](std::size_t k, const internal::PointEvaluator& evaluate) {
        nlopt::srand(
            static_cast<unsigned long>(Random::Derive(seed, k)));  // this thread's NLopt RNG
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
    report.termination +=
        (report.termination.empty() ? "" : ", ") + std::to_string(n) + " " + reason;
  std::vector<BestPoint> out;
  for (const std::unique_ptr<Search>& search : searches)
    out.push_back(search ? search->points() : BestPoint{});
  return out;
}

// The multistart stage: a local search from each of the multistart's points, with
// global_evaluations / starts evaluations each.
std::vector<BestPoint> MultistartStage(const GainSpace& space, const AlgorithmSpec& algorithm,
                                       std::uint64_t seed, const std::vector<double>* start,
                                       StopFlags stop, ColumnEvaluations& column,
                                       StageReport& report) {
  const std::vector<std::vector<double>> starts =
      LatinHypercube(space, algorithm.starts, seed, start);
  std::vector<BestPoint> out = LocalSearchesInLockstep(
      space, algorithm, starts, algorithm.global_evaluations / algorithm.starts, seed, stop, column,
      report);
  report.algorithm = "multistart(" + report.algorithm + ")";
  return out;
}

}  // namespace piezotune::internal
