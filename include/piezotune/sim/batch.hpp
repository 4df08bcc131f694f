#pragma once
// Parallel batch of independent scenarios on TBB. Each scenario runs alone on one
// thread with its own state and seed, and writes only its own result slot, so the
// results are bit-identical for any thread count.

#include <vector>

#include "piezotune/sim/scenario.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune {

struct BatchOptions {
  int threads = 0;  // 0: all hardware threads

  // Throws InputError naming the field ("BatchOptions::threads = -1. ...").
  void Validate() const;
};

std::vector<ScenarioResult> RunBatch(const std::vector<Scenario>& scenarios,
                                     const BatchOptions& options = {});

}  // namespace piezotune
