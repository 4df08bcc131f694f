#pragma once
// Test records made the way `piezotune generate` makes them: the core's open-loop
// SimulateScenario with the paper's sensor (50 nm quantisation, 20 nm noise), seeded.

#include <cmath>
#include <cstdint>
#include <string>

#include "piezotune/io/csv.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune::identification::testing {

inline constexpr double kPaperQuantization = 50e-9;  // [m], Keyence LC2420
inline constexpr double kPaperNoise = 20e-9;         // [m]

inline Record GenerateRecord(const PlantParameters& plant, const std::string& experiment,
                             double sample_time, double duration, std::uint64_t seed,
                             MeasurementModel sensor = {kPaperQuantization, kPaperNoise, 0}) {
  Trace trace;
  SimulateScenario(
      OpenLoopScenario(plant, ParseSignal(experiment, "test"), sample_time, duration, sensor, seed),
      &trace);
  return RecordFromTrace(trace, experiment, sample_time);
}

// The paper's sensor with the noise ahead of the quantiser, as in an ADC:
// y = q*round((x + sigma*n)/q) (MeasurementModel::noise_before_quantization). The default
// order quantises first and adds the noise after, which makes the quantisation error a
// fixed function of the deflection, the same for every seed; here it is dithered by the
// noise and varies with the seed.
inline Record GenerateAdcRecord(const PlantParameters& plant, const std::string& experiment,
                                double sample_time, double duration, std::uint64_t seed) {
  return GenerateRecord(plant, experiment, sample_time, duration, seed,
                        MeasurementModel{kPaperQuantization, kPaperNoise, 0, true});
}

}  // namespace piezotune::identification::testing
