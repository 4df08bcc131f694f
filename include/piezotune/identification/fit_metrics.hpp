#pragma once
// How well a model output explains a measured output (docs/design.md, "Identification"):
//   fit % = 100 * (1 - ||y - y_hat|| / ||y - mean(y)||)      (100: perfect, 0: no better
//                                                            than the mean, may be < 0;
//                                                            NaN for a constant y)
//   RMSE  = ||y - y_hat|| / sqrt(N),   max error = max |y - y_hat|   [unit of y]
// Free-run simulation and one-step prediction are scored with the same formulas and
// always reported separately.

#include <cstddef>
#include <span>

namespace piezotune::identification {

struct FitMetrics {
  double fit_percent = 0.0;  // [%]
  double rmse = 0.0;         // [m]
  double max_error = 0.0;    // [m]
  std::size_t samples = 0;
};

// Scores y_hat against y over [first, y.size()); both of the same length.
// Throws InputError on a length mismatch or an empty range.
FitMetrics ComputeFit(std::span<const double> y, std::span<const double> y_hat,
                      std::size_t first = 0);

}  // namespace piezotune::identification
