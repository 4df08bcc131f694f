#include "piezotune/sim/batch.hpp"

#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/parallel.hpp"

namespace piezotune {

inline constexpr int kMaxThreads = 4096;  // a sanity bound

void BatchOptions::Validate() const {
  detail::Require(threads >= 0 && threads <= kMaxThreads, "BatchOptions::threads", threads,
          "0 <= threads <= 4096 (0: all hardware threads)");
}

std::vector<ScenarioResult> RunBatch(const std::vector<Scenario>& scenarios,
                                     const BatchOptions& options) {
  options.Validate();
  std::vector<ScenarioResult> results(scenarios.size());
  // The scenario owns its state and seed, and writes only results[i].
  ParallelFor(scenarios.size(), options.threads,
              [&](std::size_t i) { results[i] = SimulateScenario(scenarios[i]); });
  return results;
}

}  // namespace piezotune
