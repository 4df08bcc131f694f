#pragma once
// Internal to identify: the start of the output-error fit (grey_box.hpp, "Start").

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "piezotune/identification/armax.hpp"
#include "piezotune/identification/grey_box.hpp"
#include "piezotune/io/csv.hpp"

namespace piezotune::identification {

struct Start {
  PlantParameters plant;
  std::vector<RecordState> states;
  std::string description;
  std::optional<ArmaxResult> armax;
};

// Standard deviation of y about its mean [y's unit].
double Spread(const std::vector<double>& y);

// The automatic start (grey_box.hpp): the seed paper's dynamics or the ARMAX fit's, the
// hysteresis and offsets by variable projection on a (B, C) grid, creep a decade apart.
Start AutomaticStart(std::span<const Record> records, const IdentificationOptions& o,
                     const std::vector<bool>& free);
// The output offset that fits `record` best with the plant, h0 and the delay of `state`
// held (its offset ignored): the mean of y - x over the scored samples [m], exact, as the
// output is linear in it.
double LeastSquaresOffset(const PlantParameters& parameters, RecordState state,
                          const Record& record);

// The start from --model, offsets from the free run (LeastSquaresOffset, delay 0, h0 0).
Start GivenStart(std::span<const Record> records, const PlantParameters& initial,
                 const std::vector<bool>& free);

}  // namespace piezotune::identification
