#pragma once
// Internal to identify: which unknowns the records cannot tell (grey_box.hpp,
// "Identifiability"), from the sandwich covariance of the fit.

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "piezotune/internal/identification/output_error_fit.hpp"
#include "piezotune/io/csv.hpp"
#include "piezotune/model/plant_parameters.hpp"

namespace piezotune::identification {

struct Flag {
  int unknown;
  std::string note;
};

// "a, b, dp": names joined for messages.
std::string Join(const std::vector<std::string>& names, const char* separator = ", ");

// SI scale of each unknown for the relative standard error test.
std::vector<double> UnknownScales(const PlantParameters& p, std::span<const Record> records);
// Degrees-of-freedom correction N / (N - p) of the score covariance.
double DofFactor(std::size_t n, std::size_t p);
// One pass of the identifiability test over `set` (unknown indices); the flagged
// unknowns, in the order found.
std::vector<Flag> FindUnidentifiable(OutputErrorFit& fit, std::vector<int> set,
                                     const std::vector<double>& scales);
// a and b when the model's resonance is above the Nyquist frequency of every record.
std::vector<Flag> UnresolvedResonance(const PlantParameters& p, std::span<const Record> records,
                                      const std::vector<bool>& free);

}  // namespace piezotune::identification
