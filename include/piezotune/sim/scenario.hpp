#pragma once
// A scenario: everything one run needs (docs/design.md "Scenarios and metrics"): the simulated
// plant, the model the observer and controller believe, the reference, the sensor, Ts, gains,
// variant, duration and seed. A plain value; a batch of scenarios shares nothing mutable.

#include <cstdint>
#include <optional>

#include "piezotune/control/gain_set.hpp"
#include "piezotune/model/fields.hpp"
#include "piezotune/model/plant_parameters.hpp"
#include "piezotune/sim/measurement.hpp"
#include "piezotune/sim/signal.hpp"

namespace piezotune {

inline constexpr double kDefaultSampleTime = 2e-4;   // [s], the paper's dSPACE Ts
inline constexpr double kMaxScenarioSamples = 1e10;  // samples of one run: a sanity bound

enum class LoopMode {
  kClosedLoop,  // observer + controller drive the plant
  kOpenLoop,    // the plant is driven by `input` [V] (or xd/dp of the model if unset);
                // the observer runs alongside, the controller is not applied
};

struct Scenario {
  PlantParameters plant;        // the simulated truth (U is the amplifier's limit)
  PlantParameters model;        // what the observer and controller know (nominal)
  Signal reference;             // xd(t) [m]; sine, step, multisine, chirp or csv
  std::optional<Signal> input;  // open loop: voltage u(t) [V]
  // An output disturbance d(t) [m] at the plant's output: the sensor reads x + d (before its
  // delay, quantiser and noise). Set, it is the signal whose fundamental the metrics fit
  // (ScenarioMetrics::fundamental_gain is |X1| / |D1|): the stepped sine of the loop's
  // sensitivity (tuning/sensitivity.hpp).
  std::optional<Signal> output_disturbance;
  MeasurementModel measurement;
  double sample_time = kDefaultSampleTime;  // Ts [s]
  // Run length [s]; unset: DefaultDuration(reference), so that a scenario whose
  // reference is replaced runs as long as the new reference asks.
  std::optional<double> duration;
  GainSet gains;
  Variant variant;
  LoopMode mode = LoopMode::kClosedLoop;
  std::uint64_t seed = 1;  // sensor noise stream

  // Throws InputError naming the field ("Scenario::sample_time = 0. ...").
  void Validate() const;
  double run_length() const;  // duration, or DefaultDuration(reference) [s]
  std::int64_t num_samples() const;
};

template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, Scenario>&&...) void VisitFields(F&& f, P&... p) {
  f("plant", p.plant...);
  f("model", p.model...);
  f("reference", p.reference...);
  f("input", p.input...);
  f("output_disturbance", p.output_disturbance...);
  f("measurement", p.measurement...);
  f("sample_time", p.sample_time...);
  f("duration", p.duration...);
  f("gains", p.gains...);
  f("variant", p.variant...);
  f("mode", p.mode...);
  f("seed", p.seed...);
}

// The fields each lane of a SIMD group has its own of; the lanes of a group share every
// other field (the kernel takes those from the group's first scenario: sim/lanes.hpp).
inline constexpr const char* kPerLaneScenarioFields[] = {"plant", "model", "measurement", "gains",
                                                         "seed"};

// An open-loop experiment: `plant` (also the observer's model) driven from rest by the
// voltage `input` [V], sensed by `measurement`; no reference (a zero step). What
// `piezotune generate` records and what the report and tests compare records with.
Scenario OpenLoopScenario(const PlantParameters& plant, const Signal& input, double sample_time,
                          double duration, const MeasurementModel& measurement = {},
                          std::uint64_t seed = 1);

}  // namespace piezotune
