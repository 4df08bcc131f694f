#pragma once
// The lane path of the batch runner: W scenarios advanced in lockstep, one per SIMD lane
// (structure of arrays, xsimd, instruction set chosen at run time: AVX-512 W = 8, AVX2
// W = 8 as two batches of 4, SSE2 W = 2). It computes the same equations as
// SimulateScenario in the same order with the same functions per lane (exp, log1p, tanh,
// the sensor's Box-Muller; piezotune/model/portable_math.hpp), so
// every lane's result is bit-identical to SimulateScenario of its scenario, whatever the
// width, the lane it lands in and the other lanes of its group.
//
// Lanes of one group share the sample time, run length, variant, reference (evaluated
// once per sample for the group) and the number of creep elements; plants, models,
// gains, sensors (quantisation, noise, delay) and seeds differ per lane. Open-loop runs
// and traces are not laned (RunBatch runs them through SimulateScenario).

#include <string>

#include "piezotune/sim/scenario.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune {

enum class LaneIsa { kAuto, kScalar, kSse2, kAvx2, kAvx512 };

// The instruction set kAuto resolves to on this machine (best available), and its name.
LaneIsa ResolveLaneIsa(LaneIsa isa);
std::string ToString(LaneIsa isa);
// kAuto is the best set, or the environment variable PIEZOTUNE_LANES (scalar, sse2,
// avx2, avx512; never above the best): a switch to compare whole runs with and without.
// Lanes per group: 8 (AVX-512, AVX2), 2 (SSE2); kScalar: 1, no lanes.
int LaneWidth(LaneIsa isa = LaneIsa::kAuto);

// Whether a (valid) scenario can run in a lane, and whether two can share a group.
bool Laneable(const Scenario& s);
bool SameLaneGroup(const Scenario& a, const Scenario& b);

// Runs count <= LaneWidth(isa) scenarios, all Laneable and pairwise SameLaneGroup, in one
// lockstep group; results[i] is bit-identical to SimulateScenario(*scenarios[i]).
// Throws std::invalid_argument if a scenario is invalid or the group is not compatible.
void SimulateLanes(const Scenario* const* scenarios, int count, ScenarioResult* results,
                   LaneIsa isa = LaneIsa::kAuto);

}  // namespace piezotune
