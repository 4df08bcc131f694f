// Identification speed. Targets on the 2-core reference machine:
//  - joint 6-parameter output-error fit (a, b, dp, A, B, C) on 200k samples <= 10 s,
//  - the same with the chirp's input linear between samples (--intersample foh),
//  - ARMAX(2,2,2,1) on 50k samples <= 1 s.
// The whole pipeline is timed: start, fit, identifiability, covariance and the scores.
#include <benchmark/benchmark.h>

#include <cmath>
#include <iterator>
#include <vector>

#include "piezotune/identification/armax.hpp"
#include "piezotune/identification/grey_box.hpp"
#include "piezotune/identification/record_model.hpp"
#include "piezotune/sim/measurement.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune::identification {
namespace {

// A record as `piezotune generate` makes it, with the paper's sensor.
Record Generate(const std::string& experiment, double sample_time, double duration,
                std::uint64_t seed) {
  Trace trace;
  SimulateScenario(OpenLoopScenario(PlantParameters{}, ParseSignal(experiment, "bench"),
                                    sample_time, duration, {50e-9, 20e-9, 0}, seed),
                   &trace);
  return RecordFromTrace(trace, experiment, sample_time);
}

// The record of `experiment` with its input linear between samples, as `piezotune
// generate --intersample foh` makes it: the plant at rest at the first input, the same sensor.
Record GenerateFoh(const std::string& experiment, double sample_time, double duration,
                   std::uint64_t seed) {
  Record r = Generate(experiment, sample_time, duration, seed);
  const PlantParameters truth;
  std::vector<double> x;
  x.reserve(r.size());
  ModelDeflection(PlantCoefficients<double>::FromParameters(truth), sample_time, Intersample::kFoh,
                  r.u, 0.0, std::back_inserter(x));
  Sensor sensor({50e-9, 20e-9, 0}, seed);
  for (std::size_t k = 0; k < r.size(); ++k) r.y[k] = sensor.Measure(x[k]);
  r.intersample = Intersample::kFoh;
  return r;
}

// 200k samples at 100 kHz: a +-10 V chirp from 0.5 Hz to 3 kHz drives the hysteresis
// through full loops and the dynamics through the 2.39 kHz resonance.
const Record& JointRecord() {
  static const Record r = Generate("chirp:amplitude=10,from=0.5,to=3000,duration=2", 1e-5, 2.0, 1);
  return r;
}

void ReportErrors(benchmark::State& state, const IdentificationResult& r) {
  const PlantParameters truth;
  auto relative = [](double x, double y) { return std::abs(x / y - 1.0); };
  state.counters["samples"] = static_cast<double>(r.num_residuals);
  state.counters["estimated"] = r.num_estimated;
  state.counters["ceres_iterations"] = r.solver.iterations;
  state.counters["max_rel_error"] =
      std::max({relative(r.parameters.a, truth.a), relative(r.parameters.b, truth.b),
                relative(r.parameters.dp, truth.dp), relative(r.parameters.A, truth.A),
                relative(r.parameters.B, truth.B), relative(r.parameters.C, truth.C)});
}

// From a start 5-30% off every parameter (as from a --model of a similar actuator).
void BM_JointFit200kFromPerturbedModel(benchmark::State& state) {
  const Record& record = JointRecord();
  PlantParameters start;
  start.a *= 1.05;
  start.b *= 1.3;
  start.dp *= 0.9;
  start.A *= 1.1;
  start.B *= 0.85;
  start.C *= 1.3;
  IdentificationOptions o;
  o.initial = start;
  o.fixed = {"offset", "h0"};  // exactly the six plant parameters
  IdentificationResult r;
  for (auto _ : state) {
    r = Identify(std::span<const Record>(&record, 1), {}, o);
    double a = r.parameters.a;  // a copy: DoNotOptimize on a member double clobbers it with GCC 12
    benchmark::DoNotOptimize(a);
  }
  ReportErrors(state, r);
}
BENCHMARK(BM_JointFit200kFromPerturbedModel)->Unit(benchmark::kMillisecond)->UseRealTime();

// The automatic start: ARMAX(2,2,2,1) on a 20 ms step record for a, b, then the
// hysteresis grid; 2000 + 198000 samples, the chirp 2% shorter so the total is 200k.
// Argument 1: the chirp's input linear between samples (foh, as from a function
// generator) beside the held (zoh) step, in one joint fit: the FOH step's ramp terms.
void BM_JointFit200kAutomaticStart(benchmark::State& state) {
  const bool foh = state.range(0) == 1;
  static const std::vector<Record> zoh_records = {
      Generate("step:height=5,time=0.002", 1e-5, 0.02, 3),
      Generate("chirp:amplitude=10,from=0.5,to=3000,duration=1.98", 1e-5, 1.98, 4)};
  static const std::vector<Record> foh_records = {
      zoh_records[0],
      GenerateFoh("chirp:amplitude=10,from=0.5,to=3000,duration=1.98", 1e-5, 1.98, 4)};
  const std::vector<Record>& records = foh ? foh_records : zoh_records;
  state.SetLabel(foh ? "step zoh, chirp foh" : "zoh");
  IdentificationOptions o;
  o.fixed = {"offset", "h0"};
  IdentificationResult r;
  for (auto _ : state) {
    r = Identify(records, {}, o);
    double a = r.parameters.a;  // a copy: DoNotOptimize on a member double clobbers it with GCC 12
    benchmark::DoNotOptimize(a);
  }
  ReportErrors(state, r);
}
BENCHMARK(BM_JointFit200kAutomaticStart)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// 50k samples at 100 kHz: a 5 V step at 2 ms, 0.5 s long.
void BM_Armax50k(benchmark::State& state) {
  static const Record record = Generate("step:height=5,time=0.002", 1e-5, 0.5, 2);
  ArmaxResult r;
  for (auto _ : state) {
    r = FitArmax(std::span<const Record>(&record, 1), ArmaxOrders{2, 2, 2, 1});
    double a = r.continuous.a;  // a copy: DoNotOptimize on a member double clobbers it with GCC 12
    benchmark::DoNotOptimize(a);
  }
  const PlantParameters truth;
  state.counters["samples"] = static_cast<double>(record.size());
  state.counters["rel_error_a"] = std::abs(r.continuous.a / truth.a - 1.0);
  state.counters["rel_error_b"] = std::abs(r.continuous.b / truth.b - 1.0);
  state.counters["ceres_iterations"] = r.iterations;
}
BENCHMARK(BM_Armax50k)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace piezotune::identification

BENCHMARK_MAIN();
