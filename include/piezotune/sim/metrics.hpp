#pragma once
// Metrics of one run (docs/design.md "Scenarios and metrics"), all on the true deflection x, not on
// y.

#include <cstdint>
#include <limits>
#include <vector>

namespace piezotune {

inline constexpr double kNotMeasured = std::numeric_limits<double>::quiet_NaN();

struct ScenarioMetrics {
  // Steady state: last 2 periods of a periodic reference, else the last 20% of the run.
  double max_error = kNotMeasured;          // max |x - xd| [m]
  double max_error_percent = kNotMeasured;  // of the reference scale [%]
  double rms_error = kNotMeasured;          // [m]
  double rms_error_percent = kNotMeasured;  // [%]
  double max_abs_u_cmd = 0.0;               // before saturation [V]
  double max_abs_u_applied = 0.0;           // after saturation [V]
  double min_u_cmd = 0.0;                   // signed extremes of u_cmd, before saturation [V]
  double max_u_cmd = 0.0;
  double saturated_fraction = 0.0;  // samples with u_cmd outside the range U [-]
  // Observer health. The velocity estimate is compared with the mean velocity over the
  // sample, (x_{k+1} - x_k)/Ts, not with the sampled x'(t_k): the plant rings at its
  // resonance (2.39 kHz for the paper's plant, just below the 2.5 kHz Nyquist rate at
  // Ts = 0.2 ms) on every zero-order-hold step, and that ringing at the sampling
  // instants is not something a sampled observer can or should estimate.
  // First t after which |x1_hat - x| <= 1% of the reference scale and
  // |x2_hat - x_dot_mean| <= 2% of the peak reference rate hold for the rest of the run
  // [s]; +inf when never, NaN when the reference has no peak rate.
  double observer_convergence_time = kNotMeasured;
  // RMS over the steady-state window of x1_hat - x, in % of the reference scale, and of
  // x2_hat - x_dot_mean, in % of the peak reference rate (NaN without a peak rate).
  double observer_position_rms_percent = kNotMeasured;  // [%]
  double observer_velocity_rms_percent = kNotMeasured;  // [%]
  // Step references: 10-90% rise, 2% settling, overshoot, final error.
  double rise_time = kNotMeasured;          // [s]
  double settling_time = kNotMeasured;      // [s], +inf if not settled at the end
  double overshoot_percent = kNotMeasured;  // [%]
  double final_error = kNotMeasured;        // x - height at the end [m]
  // Sine references: least-squares fundamental of x over the steady-state window.
  double fundamental_gain = kNotMeasured;   // |X1| / amplitude [-]
  double fundamental_phase = kNotMeasured;  // [rad], lag negative
};

struct ScenarioResult {
  ScenarioMetrics metrics;
  bool diverged = false;     // a non-finite or runaway state: the run is infeasible
  std::int64_t samples = 0;  // samples simulated (less than planned if diverged)
  std::uint64_t seed = 0;    // the scenario's seed, which reproduces it
};

// Closed-loop bandwidth from a harmonic sweep: the first frequency where the gain
// falls below -3 dB (1/sqrt(2)), interpolated linearly in log frequency and dB
// between the bracketing points. +inf if never below, the first frequency if already
// below there; NaN if any gain is not finite.
double BandwidthFromSweep(const std::vector<double>& frequencies, const std::vector<double>& gains);

}  // namespace piezotune
