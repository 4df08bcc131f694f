#pragma once
// A reference no controller can track: the feasibility bound of the plant (sim/feasibility.hpp),
// the voltage the exact inverse of the plant needs for it, leaves the amplifier's range U.
// `piezotune spec` refuses to write such a reference and `tune` refuses to search for it
// (docs/workflow.md, "Write spec.json").

#include <string_view>
#include <vector>

#include "piezotune/sim/feasibility.hpp"
#include "piezotune/tuning/scenario_set.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune {

// A needed / U ratio within this factor of a power of 1000 (k >= 1) suggests a length unit
// that slipped (nm for um, um for mm), in the model's records or in the reference.
inline constexpr double kUnitSlipFactor = 5.0;

// Throws InputError unless `bound` (of `reference`, on `plant`) fits in `range`:
//   "<where>: sine:amplitude=5e-05,frequency=10 (peak 50 um) needs 8860.21 V on the nominal
//    plant, more than U = 10 V: no controller can track it; 886 times U, near 1000: is a
//    length unit wrong (nm, um, mm)?"
void RequireReachable(const Signal& reference, const FeasibilityBound& bound,
                      const VoltageRange& range, std::string_view where, std::string_view plant);

// Before a tune, for each column "<spec file>: /references/<c> (<name>)": the nominal plant
// (the model's own) needs no more than U, and with "infeasible": "exclude" some plant of the
// robust set is left to tune on. `feasibility[c]` is column c's, as the tune computed it
// (ScenarioFactory::Feasibility), so no bound is computed twice.
void RequireReachableColumns(const TuningSpec& spec, const ScenarioFactory& factory,
                             const std::vector<ReferenceFeasibility>& feasibility);

}  // namespace piezotune
