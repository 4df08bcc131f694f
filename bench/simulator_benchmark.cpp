// Closed-loop simulator throughput: controller samples per second for the
// paper variant at euler N = 1 and N = 20 on one thread, and a batch of 64 scenarios
// on 1 and 2 threads. Targets on the 2-core reference machine: >= 10 M samples/s per
// core at N = 1, >= 3 M at N = 20, >= 1.8x from 1 to 2 threads.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "piezotune/sim/batch.hpp"
#include "piezotune/sim/random.hpp"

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
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ClosedLoopSingleThread)
    ->ArgName("substeps")
    ->Arg(1)
    ->Arg(20)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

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
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Batch64)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// The robust set in SIMD lanes. A batch of `size` scenarios that share the
// 10 Hz reference and the variant, with plants drawn in a +-10 % box, delays 0 and 1 and
// their own noise seeds, run on one thread through SimulateScenario one by one (lanes
// off) and through the lane path. Variant 0: the tuned variant of data/paper_spec.json
// (lyapunov, n = reference, hysteresis feedforward, implicit N = 1, aligned d_c = 0.5);
// variant 1: the paper's euler N = 20. Targets at size >= 64: >= 30 M samples/s tuned,
// >= 8 M/s euler N = 20. The lane counter says how wide the lanes ran. Measured (2-core
// AVX-512 machine, shared, CPU-time rates): tuned 6.7 M/s scalar -> 19.5-20 M/s lanes
// (2.9-3.0x); euler N = 20 3.1 -> 13.3 M/s (4.2x), while the lanes called glibc per lane
// (exp, log1p, tanh, Box-Muller noise) to stay bit-identical to the scalar loop. With the
// loop's own functions on the batches (piezotune/model/portable_math.hpp), on an
// AVX2-only machine in one run against the glibc build: tuned 8.9-9.1 -> 12.6-13.5 M/s,
// euler N = 20 5.8-6.1 -> 8.5-8.8 M/s, scalar 4.7 -> 4.3-4.4 M/s. With the shorter
// chains (docs/speed.md), same machine kind, two rounds against 34e7a23 in one run:
// tuned 11.9-16.0 -> 20.7-28.9 M/s, euler N = 20 7.6-8.8 -> 8.1-9.9 M/s, scalar tuned
// 3.1-3.7 -> 3.7-5.3 M/s (the machine's speed drifts by a third between runs). With AVX2
// as two batches of 4 in one group (include/piezotune/internal/sim/lanes_twin.hpp) and the plant's
// state in registers, same machine kind, two rounds against 56e8b5f in one run: tuned 22.6-30.4 ->
// 34.4-40.7 M/s at 64 and 1024 (29.8-43.6 over five runs), euler N = 20 8.7-10.2 ->
// 14.3-16.5 M/s, scalar tuned 4.4-5.9 M/s.
std::vector<Scenario> RobustBatch(int size, bool tuned) {
  Random random(12);
  std::vector<Scenario> batch;
  for (int i = 0; i < size; ++i) {
    Scenario s = PaperScenario(tuned ? 1 : 20);
    s.duration = 0.5;  // 2500 samples
    if (tuned) {
      s.variant = {ControlLawForm::kLyapunov,
                   NominalTerm::kReference,
                   true,
                   ObserverModel::kPaper,
                   ObserverDiscretization::kImplicit,
                   1,
                   DelayCompensation::kAligned,
                   0.5};
    }
    for (double* p : {&s.plant.a, &s.plant.b, &s.plant.dp, &s.plant.A, &s.plant.B, &s.plant.C})
      *p *= 0.9 + 0.2 * random.Uniform();
    s.measurement.delay = i % 2;
    s.seed = Random::Derive(12, static_cast<std::uint64_t>(i));
    batch.push_back(s);
  }
  return batch;
}

void BM_RobustBatch(benchmark::State& state) {
  const int size = static_cast<int>(state.range(0));
  const bool tuned = state.range(1) == 0;
  const bool lanes = state.range(2) == 1;
  const auto batch = RobustBatch(size, tuned);
  const BatchOptions options{1, lanes ? LaneIsa::kAuto : LaneIsa::kScalar};
  std::int64_t samples = 0;
  for (auto _ : state) {
    const auto results = RunBatch(batch, options);
    for (const auto& r : results) samples += r.samples;
    benchmark::DoNotOptimize(results.data());
  }
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
  state.counters["lanes"] = lanes ? LaneWidth() : 1;
  state.SetLabel(std::string(tuned ? "tuned implicit N=1" : "euler N=20") +
                 (lanes ? ", lanes " + ToString(ResolveLaneIsa(LaneIsa::kAuto)) : ", scalar"));
}
BENCHMARK(BM_RobustBatch)
    ->ArgNames({"size", "variant", "lanes"})
    ->ArgsProduct({{1, 8, 64, 1024}, {0, 1}, {0, 1}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace piezotune

BENCHMARK_MAIN();
