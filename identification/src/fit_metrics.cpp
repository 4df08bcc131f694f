#include "piezotune/identification/fit_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "piezotune/error.hpp"

namespace piezotune::identification {

FitMetrics ComputeFit(std::span<const double> y, std::span<const double> y_hat, std::size_t first) {
  if (y.size() != y_hat.size())
    throw InputError("ComputeFit: y has " + std::to_string(y.size()) + " samples, y_hat " +
                     std::to_string(y_hat.size()));
  if (first >= y.size()) throw InputError("ComputeFit: empty range");
  const std::size_t n = y.size() - first;
  double mean = 0.0;
  for (std::size_t k = first; k < y.size(); ++k) mean += y[k];
  mean /= static_cast<double>(n);
  double error_squares = 0.0, spread_squares = 0.0, max_error = 0.0;
  for (std::size_t k = first; k < y.size(); ++k) {
    const double e = y[k] - y_hat[k];
    error_squares += e * e;
    spread_squares += (y[k] - mean) * (y[k] - mean);
    max_error = std::max(max_error, std::abs(e));
  }
  FitMetrics m;
  m.samples = n;
  m.rmse = std::sqrt(error_squares / static_cast<double>(n));
  m.max_error = max_error;
  m.fit_percent = spread_squares > 0.0
                      ? 100.0 * (1.0 - std::sqrt(error_squares / spread_squares))
                      : (error_squares == 0.0 ? 100.0 : std::numeric_limits<double>::quiet_NaN());
  return m;
}

}  // namespace piezotune::identification
