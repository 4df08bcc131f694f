#pragma once
// Parallel batch of independent scenarios on TBB. Compatible closed-loop scenarios (same
// reference, Ts, length and variant: a robust set) run W at a time in SIMD lanes
// (sim/lanes.hpp), the rest one at a time through SimulateScenario. Each scenario has its
// own state and seed and writes only its own result slot; a lane's result is
// bit-identical to SimulateScenario's, so the results are bit-identical for any thread
// count, lane width and grouping.

#include <cstdint>
#include <vector>

#include "piezotune/sim/lanes.hpp"
#include "piezotune/sim/scenario.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune {

struct BatchOptions {
  int threads = 0;                 // 0: all hardware threads
  LaneIsa lanes = LaneIsa::kAuto;  // kScalar: every scenario through SimulateScenario

  // Throws InputError naming the field ("BatchOptions::threads = -1. ...").
  void Validate() const;
};

// The hash of every field of a scenario (VisitFields), which RunBatch's ranks compare
// before they split a batch: equal on two ranks only if they hold the same scenario.
std::uint64_t ScenarioFingerprint(const Scenario& scenario);

std::vector<ScenarioResult> RunBatch(const std::vector<Scenario>& scenarios,
                                     const BatchOptions& options = {});

}  // namespace piezotune
