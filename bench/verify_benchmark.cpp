// Speed of `verify` (the bundled paper spec verifies in under 10 s on this
// 2-core machine). One iteration = the whole VerifyGainTable call that `piezotune verify`
// makes: every gain-table column over the spec's robust set (reference, step test and
// sweep per plant), all threads.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "piezotune/report/verify.hpp"

namespace piezotune {
namespace {

void VerifyPaperSpec(benchmark::State& state, const char* gains) {
  const std::string root = PIEZOTUNE_SOURCE_DIR;
  const std::string spec_file = root + "/data/paper_spec.json";
  const std::string gains_file = root + "/" + gains;
  if (!std::filesystem::exists(spec_file) || !std::filesystem::exists(gains_file)) {
    state.SkipWithError("data/paper_spec.json or the gain table is not bundled");
    return;
  }
  const ModelFile model = ReadModelFile(root + "/data/paper_model.json");
  const GainTable table = ReadGainTable(gains_file);
  const TuningSpec spec = ReadSpecFile(spec_file);
  report::VerifyOptions options;
  options.progress.mode = ProgressMode::kSilent;
  options.threads = static_cast<int>(state.range(0));
  std::size_t runs = 0;
  for (auto _ : state) {
    const report::VerifyResult r =
        report::VerifyGainTable(model, "paper_model.json", table, spec, options);
    runs = r.scenarios;
    benchmark::DoNotOptimize(r.all_pass);
  }
  state.counters["runs"] = static_cast<double>(runs);
  state.counters["runs_per_s"] =
      benchmark::Counter(static_cast<double>(runs), benchmark::Counter::kIsIterationInvariantRate);
}

// The paper's Table 2 (fails; euler N = 20) and the table `tune` made for the spec
// (passes; implicit N = 1), each on all threads (0) and on one.
BENCHMARK_CAPTURE(VerifyPaperSpec, table2, "data/paper_table2.json")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();
BENCHMARK_CAPTURE(VerifyPaperSpec, tuned, "tests/report/data/paper_spec_tuned.json")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

}  // namespace
}  // namespace piezotune

BENCHMARK_MAIN();
