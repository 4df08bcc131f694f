#pragma once
// Shared by the tests that hold two runs of one scenario to be the same (lanes against the
// scalar loop, a batch against each scenario alone): every field of the results, bit for bit.
#include <cstring>
#include <string>
#include <utility>

#include "piezotune/sim/simulator.hpp"

namespace piezotune::testing_support {

inline bool BitIdentical(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

// Compares every field; returns "" or the first difference.
inline std::string Difference(const ScenarioResult& lane, const ScenarioResult& scalar) {
  if (lane.diverged != scalar.diverged) return "diverged";
  if (lane.samples != scalar.samples) return "samples " + std::to_string(lane.samples) + " vs " + std::to_string(scalar.samples);
  if (lane.seed != scalar.seed) return "seed";
  const ScenarioMetrics& a = lane.metrics;
  const ScenarioMetrics& b = scalar.metrics;
  const std::pair<const char*, std::pair<double, double>> fields[] = {
      {"max_error", {a.max_error, b.max_error}},
      {"max_error_percent", {a.max_error_percent, b.max_error_percent}},
      {"rms_error", {a.rms_error, b.rms_error}},
      {"rms_error_percent", {a.rms_error_percent, b.rms_error_percent}},
      {"max_abs_u_cmd", {a.max_abs_u_cmd, b.max_abs_u_cmd}},
      {"max_abs_u_applied", {a.max_abs_u_applied, b.max_abs_u_applied}},
      {"saturated_fraction", {a.saturated_fraction, b.saturated_fraction}},
      {"observer_convergence_time", {a.observer_convergence_time, b.observer_convergence_time}},
      {"observer_position_rms_percent", {a.observer_position_rms_percent, b.observer_position_rms_percent}},
      {"observer_velocity_rms_percent", {a.observer_velocity_rms_percent, b.observer_velocity_rms_percent}},
      {"rise_time", {a.rise_time, b.rise_time}},
      {"settling_time", {a.settling_time, b.settling_time}},
      {"overshoot_percent", {a.overshoot_percent, b.overshoot_percent}},
      {"final_error", {a.final_error, b.final_error}},
      {"fundamental_gain", {a.fundamental_gain, b.fundamental_gain}},
      {"fundamental_phase", {a.fundamental_phase, b.fundamental_phase}},
  };
  for (const auto& [name, values] : fields)
    if (!BitIdentical(values.first, values.second))
      return std::string(name) + " " + std::to_string(values.first) + " vs " + std::to_string(values.second);
  return "";
}

}  // namespace piezotune::testing_support
