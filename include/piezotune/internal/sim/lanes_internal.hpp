#pragma once
// Internal: what RunBatch needs of the lane path beyond include/piezotune/sim/lanes.hpp.
#include <vector>

#include "piezotune/sim/lanes.hpp"

namespace piezotune::internal {

// The reference of a group tabulated (lanes_group.hpp, kReferenceRow), with the very
// calls the kernel would make; empty when the run is too long to tabulate.
std::vector<double> ReferenceTable(const Scenario& s);

// SimulateLanes with an optional table from ReferenceTable(*scenarios[0]) (or empty).
void SimulateLanes(const Scenario* const* scenarios, int count, ScenarioResult* results,
                   LaneIsa isa, const std::vector<double>& table);

}  // namespace piezotune::internal
