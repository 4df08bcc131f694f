// Closed-loop simulator throughput (issue 2): controller samples per second for the
// paper variant at euler N = 1 and N = 20 on one thread, and a batch of 64 scenarios
// on 1 and 2 threads. Targets on the 2-core reference machine: >= 10 M samples/s per
// core at N = 1, >= 3 M at N = 20, >= 1.8x from 1 to 2 threads.
#include <benchmark/benchmark.h>

#include "piezotune/sim/batch.hpp"

namespace piezotune {
namespace {

Scenario PaperScenario(int substeps, double frequency = 10.0) {
  Scenario s;
  s.reference = ParseSignal("sine:amplitude=50e-6,frequency=" + std::to_string(frequency), "bench");
  s.duration = 1.0;
  s.sample_time = 2e-4;
  s.variant.substeps = substeps;
  s.gains = {2.0e3, 9e5, 3.0e3, 3.0e3, 0.3};  // Table 2, 10 Hz
  s.measurement = {50e-9, 20e-9, 0};
  return s;
}

void BM_ClosedLoopSingleThread(benchmark::State& state) {
  Scenario s = PaperScenario(static_cast<int>(state.range(0)));
  s.duration = 5.0;  // 25000 samples
  std::int64_t samples = 0;
  for (auto _ : state) {
    const ScenarioResult r = SimulateScenario(s);
    benchmark::DoNotOptimize(r.metrics.max_error);
    samples += r.samples;
  }
  state.counters["samples_per_s"] = benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ClosedLoopSingleThread)->ArgName("substeps")->Arg(1)->Arg(20)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_Batch64(benchmark::State& state) {
  std::vector<Scenario> batch;
  for (int i = 0; i < 64; ++i) {
    Scenario s = PaperScenario(20, 1.0 + i);
    s.seed = static_cast<std::uint64_t>(i + 1);
    batch.push_back(s);
  }
  const int threads = static_cast<int>(state.range(0));
  std::int64_t samples = 0;
  for (auto _ : state) {
    const auto results = RunBatch(batch, {threads});
    for (const auto& r : results) samples += r.samples;
    benchmark::DoNotOptimize(results.data());
  }
  state.counters["samples_per_s"] = benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Batch64)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace piezotune

BENCHMARK_MAIN();
