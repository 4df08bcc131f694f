#include "piezotune/sim/metrics.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "piezotune/error.hpp"

namespace piezotune {

double BandwidthFromSweep(const std::vector<double>& frequencies,
                          const std::vector<double>& gains) {
  if (frequencies.size() != gains.size() || frequencies.empty())
    throw InputError("BandwidthFromSweep: frequencies and gains must match, non-empty");
  const double threshold_db = -3.0;  // half power, 20*log10(1/sqrt(2)) = -3.01 dB
  auto db = [](double g) { return 20.0 * std::log10(g); };
  for (double g : gains)
    if (!std::isfinite(g)) return std::numeric_limits<double>::quiet_NaN();
  if (db(gains[0]) < threshold_db) return frequencies[0];
  for (std::size_t i = 1; i < gains.size(); ++i) {
    if (db(gains[i]) < threshold_db) {
      const double d0 = db(gains[i - 1]), d1 = db(gains[i]);
      const double l0 = std::log10(frequencies[i - 1]), l1 = std::log10(frequencies[i]);
      const double u = (threshold_db - d0) / (d1 - d0);
      return std::pow(10.0, l0 + u * (l1 - l0));
    }
  }
  return std::numeric_limits<double>::infinity();
}

}  // namespace piezotune
