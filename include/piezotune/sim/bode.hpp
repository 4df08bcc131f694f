#pragma once
// A frequency response as people read it: magnitude in dB and phase in degrees, unwrapped
// along the frequencies. One definition for the measured FRF (identification/frf.hpp) and the
// loop's sensitivity (tuning/sensitivity.hpp). A non-finite point (a diverged run) reads NaN
// and leaves the unwrapping where it was.

#include <cmath>
#include <complex>
#include <numbers>
#include <span>
#include <vector>

namespace piezotune {

inline double Db(double magnitude) { return 20.0 * std::log10(magnitude); }

inline std::vector<double> MagnitudeDb(std::span<const std::complex<double>> response) {
  std::vector<double> m;
  m.reserve(response.size());
  for (const std::complex<double>& h : response) m.push_back(Db(std::abs(h)));
  return m;
}

inline std::vector<double> UnwrappedPhaseDeg(std::span<const std::complex<double>> response) {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  std::vector<double> phase;
  phase.reserve(response.size());
  bool started = false;
  double previous = 0.0;
  for (const std::complex<double>& h : response) {
    double p = std::arg(h);
    if (std::isfinite(p)) {
      if (started) p = previous + std::remainder(p - previous, kTwoPi);
      previous = p;
      started = true;
    }
    phase.push_back(p * 180.0 / std::numbers::pi);
  }
  return phase;
}

}  // namespace piezotune
