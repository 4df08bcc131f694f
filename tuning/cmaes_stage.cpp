#include <Eigen/Core>
#include <algorithm>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "piezotune/internal/tuning/cmaes.hpp"
#include "piezotune/internal/tuning/search.hpp"
#include "piezotune/sim/random.hpp"

namespace piezotune::internal {

namespace {

constexpr std::uint64_t kCmaesStream = 0x434d414553ULL;  // "CMAES": each instance's draws
constexpr std::uint64_t kRestartStream = 0x49504f50ULL;  // "IPOP": each instance's restart points
constexpr double kCmaesInitialStep = 0.1;  // CMA-ES sigma0, of the log-gain box's width per axis
constexpr double kDesignShare =
    0.25;  // of the CMA-ES stage's budget: the first, space-filling batch
constexpr double kDesignSeparation = 0.15;  // between two starts' means (cube units, Euclidean)
constexpr std::size_t kDesignBatch = 128;   // design points per batch (a stop is seen between two)
constexpr int kCmaesMaxPopulation = 256;    // IPOP doubles lambda up to this

// The design's evaluations, in batches of at most kDesignBatch points so that a stop
// request is seen within one; fewer than the design's points when stopped.
std::vector<Evaluation> EvaluateDesign(const std::vector<std::vector<double>>& design,
                                       StopFlags stop, ColumnEvaluations& column) {
  std::vector<Evaluation> out;
  for (std::size_t begin = 0; begin < design.size() && !stop.requested(); begin += kDesignBatch) {
    const auto first = design.begin() + static_cast<std::ptrdiff_t>(begin);
    const std::vector<Evaluation> e = column.Evaluate(
        {first,
         first + static_cast<std::ptrdiff_t>(std::min(kDesignBatch, design.size() - begin))});
    out.insert(out.end(), e.begin(), e.end());
  }
  return out;
}

// The log-gain box as the unit cube CMA-ES works in.
struct Cube {
  explicit Cube(const GainSpace& box)
      : space(box), n(static_cast<std::size_t>(box.dimension())), width(n) {
    for (std::size_t d = 0; d < n; ++d)
      widest = std::max(widest, width[d] = space.upper()[d] - space.lower()[d]);
  }
  Eigen::VectorXd To(const std::vector<double>& x) const {
    Eigen::VectorXd u(static_cast<Eigen::Index>(n));
    for (std::size_t d = 0; d < n; ++d)
      u[static_cast<Eigen::Index>(d)] = std::clamp((x[d] - space.lower()[d]) / width[d], 0.0, 1.0);
    return u;
  }
  std::vector<double> From(const Eigen::VectorXd& u) const {
    std::vector<double> x(n);
    for (std::size_t d = 0; d < n; ++d)
      x[d] = space.lower()[d] + width[d] * u[static_cast<Eigen::Index>(d)];
    return x;
  }
  const GainSpace& space;
  std::size_t n;
  std::vector<double> width;
  double widest = 0.0;
};

// Where the instances start and restart: the design's best points that lie at least
// kDesignSeparation from every mean so far, best first, then uniform points.
class StartPoints {
 public:
  StartPoints(const Cube& cube, const std::vector<std::vector<double>>& design,
              const std::vector<Evaluation>& evaluations)
      : cube_(cube), design_(design) {
    for (const int i : RankPoints(evaluations, 0, design.size()))
      order_.push_back(static_cast<std::size_t>(i));
  }
  // The next mean; `from_design`: the design point it is, if it is one.
  Eigen::VectorXd Next(Random& uniform, std::optional<std::size_t>& from_design) {
    for (; next_ < order_.size(); ++next_) {
      const Eigen::VectorXd u = cube_.To(design_[order_[next_]]);
      if (std::all_of(means_.begin(), means_.end(), [&](const Eigen::VectorXd& m) {
            return (m - u).norm() >= kDesignSeparation;
          })) {
        from_design = order_[next_++];
        means_.push_back(u);
        return u;
      }
    }
    from_design.reset();
    Eigen::VectorXd mean(static_cast<Eigen::Index>(cube_.n));
    for (std::size_t d = 0; d < cube_.n; ++d)
      mean[static_cast<Eigen::Index>(d)] = uniform.Uniform();
    means_.push_back(mean);
    return mean;
  }

 private:
  const Cube& cube_;
  const std::vector<std::vector<double>>& design_;
  std::vector<std::size_t> order_;
  std::size_t next_ = 0;
  std::vector<Eigen::VectorXd> means_;  // every start's mean so far (cube)
};

struct Instance {
  std::unique_ptr<internal::CmaEs> es;
  BestPoint best;
  int restarts = 0;
  Random restart_points;
};

std::vector<Instance> StartInstances(const AlgorithmSpec& algorithm, std::uint64_t seed,
                                     StartPoints& starts,
                                     const std::vector<std::vector<double>>& design,
                                     const std::vector<Evaluation>& design_evaluations) {
  std::vector<Instance> instances;
  for (std::size_t k = 0; k < static_cast<std::size_t>(algorithm.starts); ++k) {
    Instance i{nullptr, {}, 0, Random(Random::Derive(Random::Derive(seed, kRestartStream), k))};
    std::optional<std::size_t> from_design;
    const Eigen::VectorXd mean = starts.Next(i.restart_points, from_design);
    if (from_design) i.best.Add(design[*from_design], design_evaluations[*from_design]);
    i.es = std::make_unique<internal::CmaEs>(mean, kCmaesInitialStep, algorithm.population,
                                             Random::Derive(Random::Derive(seed, kCmaesStream), k));
    instances.push_back(std::move(i));
  }
  return instances;
}

// One generation of every instance whose whole generation fits in the budget, as one
// batch; each converged instance restarts (IPOP: the next start, twice the population).
// Returns false when no instance fits.
bool Generation(std::vector<Instance>& instances, const Cube& cube, StartPoints& starts,
                double tolerance, std::uint64_t seed, int budget, int& used, int& restarts,
                ColumnEvaluations& column) {
  std::vector<std::vector<double>> points;
  std::vector<std::size_t> owner_begin;  // per instance: where its generation starts (or npos)
  for (Instance& i : instances) {
    const int lambda = i.es->lambda();
    if (used + static_cast<int>(points.size()) + lambda > budget) {
      owner_begin.push_back(std::string::npos);
      continue;
    }
    owner_begin.push_back(points.size());
    for (const Eigen::VectorXd& u : i.es->Ask()) points.push_back(cube.From(u));
  }
  if (points.empty()) return false;
  const std::vector<Evaluation> e = column.Evaluate(points);
  used += static_cast<int>(points.size());
  for (std::size_t k = 0; k < instances.size(); ++k) {
    if (owner_begin[k] == std::string::npos) continue;
    Instance& i = instances[k];
    const auto lambda = static_cast<std::size_t>(i.es->lambda());
    for (std::size_t j = 0; j < lambda; ++j)
      i.best.Add(points[owner_begin[k] + j], e[owner_begin[k] + j]);
    i.es->Tell(RankPoints(e, owner_begin[k], lambda));
    if (!i.es->Converged(tolerance)) continue;
    std::optional<std::size_t> from_design;
    const Eigen::VectorXd mean = starts.Next(i.restart_points, from_design);
    const int next_lambda = std::min(2 * i.es->lambda(), kCmaesMaxPopulation);
    ++i.restarts;
    ++restarts;
    i.es = std::make_unique<internal::CmaEs>(
        mean, kCmaesInitialStep, next_lambda,
        Random::Derive(Random::Derive(Random::Derive(seed, kCmaesStream), k),
                       static_cast<std::uint64_t>(i.restarts)));
  }
  return true;
}

}  // namespace

// The CMA-ES stage: a space-filling design, then `starts` instances from its best distinct
// points, each restarted with twice its population when it converges (IPOP), all in
// lockstep: a generation of every instance is one batch. A generation runs only if all of
// it fits in the budget. Each instance's best over its runs is its start's result.
std::vector<BestPoint> CmaesStage(const GainSpace& space, const AlgorithmSpec& algorithm,
                                  std::uint64_t seed, const std::vector<double>* start,
                                  StopFlags stop, ColumnEvaluations& column, StageReport& report) {
  const Cube cube(space);
  const double tolerance = std::max(algorithm.xtol, 1e-12) / cube.widest;
  const int budget = algorithm.global_evaluations;
  const int batches_before = column.batches();
  report.algorithm = "cmaes(" + std::to_string(algorithm.starts) + " starts, ipop)";
  // A space-filling design first: a Latin hypercube (the baseline first) of kDesignShare of
  // the budget. The instances start at its best points that lie at least
  // kDesignSeparation apart, and restart at the next such points (then at uniform ones).
  const int design_size =
      std::min(budget, std::max(algorithm.starts, static_cast<int>(kDesignShare * budget)));
  const std::vector<std::vector<double>> design = LatinHypercube(space, design_size, seed, start);
  const std::vector<Evaluation> design_evaluations = EvaluateDesign(design, stop, column);
  if (design_evaluations.size() <
      design.size()) {  // stopped: the design's points so far are the result
    report.evaluations = static_cast<int>(design_evaluations.size());
    report.batches = column.batches() - batches_before;
    report.termination = "interrupted";
    BestPoint found;
    for (std::size_t i = 0; i < design_evaluations.size(); ++i)
      found.Add(design[i], design_evaluations[i]);
    return {found};
  }
  StartPoints starts(cube, design, design_evaluations);
  std::vector<Instance> instances =
      StartInstances(algorithm, seed, starts, design, design_evaluations);
  int used = design_size, restarts = 0;
  report.termination = "budget";
  for (;;) {
    if (stop.requested()) {
      report.termination = "interrupted";
      break;
    }
    if (!Generation(instances, cube, starts, tolerance, seed, budget, used, restarts, column))
      break;
  }
  report.evaluations = used;
  report.batches = column.batches() - batches_before;
  report.termination += ", " + std::to_string(restarts) + " restart" + (restarts == 1 ? "" : "s");
  std::vector<BestPoint> out;
  for (const Instance& i : instances) out.push_back(i.best);
  return out;
}

}  // namespace piezotune::internal
