// Speed of tuning: the whole data/paper_spec.json tuned end to end (target:
// <= 120 s wall on the 2-core machine), with evaluations per second and the share of
// the optimisers' thread time spent inside RunBatch; and one objective evaluation per
// column of that spec (the unit the budget is made of).
//
//   build-tune/bench/tuning_benchmark --benchmark_filter=TunePaperSpec
#include <benchmark/benchmark.h>

#include <string>

#include "piezotune/io/model_file.hpp"
#include "piezotune/tuning/scenario_set.hpp"
#include "piezotune/tuning/spec_file.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune {
namespace {

std::string Data(const std::string& name) {
  return std::string(PIEZOTUNE_SOURCE_DIR) + "/data/" + name;
}

void TuneSpec(benchmark::State& state, const std::string& spec_name) {
  const ModelFile model = ReadModelFile(Data("paper_model.json"));
  const TuningSpec spec = ReadSpecFile(Data(spec_name));
  TuneOptions options;
  options.threads = static_cast<int>(state.range(0));
  TuneResult result;
  for (auto _ : state) {
    result = Tune(spec, model, Data("paper_model.json"), options);
    benchmark::DoNotOptimize(result.evaluations);
  }
  state.counters["wall_s"] = result.wall_seconds;
  state.counters["assessment_s"] = result.assessment_seconds;
  state.counters["evaluations"] = result.evaluations;
  state.counters["evaluations_per_s"] = result.evaluations / result.wall_seconds;
  state.counters["Msamples_per_s"] =
      1e-6 * static_cast<double>(result.samples) / result.wall_seconds;
  state.counters["runbatch_share"] = result.batch_seconds / result.column_seconds;
  state.counters["feasible"] = result.feasible ? 1 : 0;
  for (const ColumnOutcome& c : result.variants[static_cast<std::size_t>(result.winner)].columns)
    state.counters["evaluations_" + c.name] = c.evaluations;
  int met = 0;
  for (const ColumnAssessment& a :
       result.variants[static_cast<std::size_t>(result.winner)].assessments)
    met += a.meets ? 1 : 0;
  state.counters["columns_meeting_requirements"] = met;
}

void BM_TunePaperSpec(benchmark::State& state) { TuneSpec(state, "paper_spec.json"); }
BENCHMARK(BM_TunePaperSpec)->Arg(0)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

void BM_TunePaperSimulationSpec(benchmark::State& state) {
  TuneSpec(state, "paper_spec_simulation.json");
}
BENCHMARK(BM_TunePaperSimulationSpec)
    ->Arg(0)
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

// One objective evaluation (one RunBatch call over the robust set) per column.
void BM_ObjectiveEvaluation(benchmark::State& state) {
  const ModelFile model = ReadModelFile(Data("paper_model.json"));
  const TuningSpec spec = ReadSpecFile(Data("paper_spec.json"));
  const SpecColumn& column = spec.columns.at(static_cast<std::size_t>(state.range(0)));
  const ScenarioFactory factory(spec, model, "paper_model.json");
  const GainSet gains{5e3, 1e8, 5e3, 5e3, 0.3};
  const ColumnObjective objective(factory.Robust(column.reference, spec.variant, gains), {},
                                  column.objective, ColumnConstraints{spec.u_range, {}}, 0.0, 0);
  for (auto _ : state) benchmark::DoNotOptimize(objective.Evaluate(gains).cost);
  state.SetLabel(column.name);
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(objective.samples_per_evaluation()),
                         benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_ObjectiveEvaluation)->DenseRange(0, 3)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace piezotune

BENCHMARK_MAIN();
