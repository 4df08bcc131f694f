#include "piezotune/sim/batch.hpp"

#include "piezotune/sim/parallel.hpp"

namespace piezotune {

std::vector<ScenarioResult> RunBatch(const std::vector<Scenario>& scenarios,
                                     const BatchOptions& options) {
  std::vector<ScenarioResult> results(scenarios.size());
  // The scenario owns its state and seed, and writes only results[i].
  ParallelFor(scenarios.size(), options.threads,
              [&](std::size_t i) { results[i] = SimulateScenario(scenarios[i]); });
  return results;
}

}  // namespace piezotune
