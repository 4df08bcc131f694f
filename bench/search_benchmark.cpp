// The column search before and after batching, in one run: the 30 Hz column of
// data/paper_spec.json on its first active set (the nominal plant and the 3 plants with
// the highest feasibility bound, at delays 0 and 1), searched by the serial ISRES + COBYLA
// of the spec before (one point per RunBatch) and by the spec's batched CMA-ES with its
// lockstep polish (a generation of every start per RunBatch). Prints evaluations per
// second, points per batch and the batch fill: the runs of each RunBatch over the lane
// slots its groups offer (groups of LaneWidth() runs), and over the slots of all workers
// (threads: a batch of fewer groups than workers leaves some idle).
//
//   build/bench/search_benchmark                # both, on all hardware threads
//   build/bench/search_benchmark --benchmark_filter=Search/.*/threads:1
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <thread>

#include "piezotune/io/model_file.hpp"
#include "piezotune/sim/lanes.hpp"
#include "piezotune/tuning/scenario_set.hpp"
#include "piezotune/tuning/spec_file.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune {
namespace {

std::string Data(const std::string& name) {
  return std::string(PIEZOTUNE_SOURCE_DIR) + "/data/" + name;
}

AlgorithmSpec Before() {
  AlgorithmSpec a;
  a.global = GlobalAlgorithm::kIsres;
  a.global_evaluations = 300;
  a.population = 40;
  a.local = LocalAlgorithm::kCobyla;
  a.local_evaluations = 150;
  return a;
}

void BM_Search(benchmark::State& state) {
  const bool batched = state.range(0) == 1;
  const int threads = static_cast<int>(state.range(1));
  const ModelFile model = ReadModelFile(Data("paper_model.json"));
  const TuningSpec spec = ReadSpecFile(Data("paper_spec.json"));
  const SpecColumn& column = spec.column("30Hz");
  const ScenarioFactory factory(spec, model, Data("paper_model.json"), threads);
  const GainSpace space(spec.bounds);
  const ReferenceFeasibility f = factory.Feasibility(column.reference);
  std::vector<std::size_t> plants{0};  // nominal, then the hardest three
  std::vector<std::size_t> rest(f.included.begin() + 1, f.included.end());
  std::stable_sort(rest.begin(), rest.end(),
                   [&](std::size_t a, std::size_t b) { return f.excess[a] > f.excess[b]; });
  plants.insert(plants.end(), rest.begin(), rest.begin() + 3);
  const ColumnObjective objective(
      factory.Robust(column.reference, spec.variant, space.ToGains(space.center()), plants), {},
      column.objective, ColumnConstraints{spec.u_range, {}}, 0.0, threads);
  const auto runs_per_point = static_cast<double>(objective.robust().size());
  const int width = LaneWidth();
  const int workers =
      threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  double runs = 0.0, lane_slots = 0.0, worker_slots = 0.0, batches = 0.0;
  const DecisionBatchEvaluator evaluate = [&](const std::vector<std::vector<double>>& points) {
    std::vector<GainSet> gains;
    for (const std::vector<double>& x : points) gains.push_back(space.ToGains(x));
    const double n = runs_per_point * static_cast<double>(points.size());
    const double groups = std::ceil(n / width);
    runs += n;
    lane_slots += groups * width;
    worker_slots += std::ceil(groups / workers) * workers * width;
    ++batches;
    return objective.EvaluateMany(gains);
  };
  ColumnOutcome out;
  const AlgorithmSpec algorithm = batched ? spec.algorithm : Before();
  for (auto _ : state) {
    runs = lane_slots = worker_slots = batches = 0.0;
    out = SearchGains(evaluate, space, algorithm, 1);
  }
  char cost[32];
  std::snprintf(cost, sizeof cost, "%.4g", out.best.cost);
  state.SetLabel(std::string(batched ? "after: " : "before: ") + out.global.algorithm + " + " +
                 out.local.algorithm + ", best cost " + cost +
                 (out.feasible ? "" : " (infeasible)"));
  state.counters["evaluations"] = out.evaluations;
  state.counters["evaluations_per_s"] =
      benchmark::Counter(out.evaluations, benchmark::Counter::kIsRate);
  state.counters["points_per_batch"] = out.evaluations / batches;
  state.counters["lane_fill"] = runs / lane_slots;
  state.counters["worker_fill"] = runs / worker_slots;
}
BENCHMARK(BM_Search)
    ->ArgNames({"batched", "threads"})
    ->ArgsProduct({{0, 1}, {1, 0}})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

}  // namespace
}  // namespace piezotune

BENCHMARK_MAIN();
