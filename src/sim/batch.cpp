#include "piezotune/sim/batch.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace piezotune {

std::vector<ScenarioResult> RunBatch(const std::vector<Scenario>& scenarios,
                                     const BatchOptions& options) {
  std::vector<ScenarioResult> results(scenarios.size());
  const int threads = options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, scenarios.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                        for (std::size_t i = range.begin(); i != range.end(); ++i)
                          results[i] = SimulateScenario(scenarios[i]);
                      });
  });
  return results;
}

}  // namespace piezotune
