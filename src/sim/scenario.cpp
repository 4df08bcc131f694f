#include "piezotune/sim/scenario.hpp"

#include <cmath>
#include <stdexcept>

#include "piezotune/error.hpp"
#include "piezotune/model/constraint.hpp"

namespace piezotune {

void Scenario::Validate() const {
  detail::Within("Scenario::plant", [&] { plant.Validate(); });
  detail::Within("Scenario::model", [&] { model.Validate(); });
  detail::Within("Scenario::measurement", [&] { measurement.Validate(); });
  detail::Within("Scenario::variant", [&] { variant.Validate(); });
  if (mode == LoopMode::kClosedLoop) {
    detail::Within("Scenario::gains", [&] { gains.Validate(); });
    const auto phases = static_cast<int>(gains.harmonic_phase.size());
    detail::Require(phases == variant.harmonics, "Scenario::gains.harmonic_phase", phases,
                    "one phase per harmonic of the variant (Variant::harmonics = " +
                        std::to_string(variant.harmonics) + ")");
  }
  detail::RequirePositive(sample_time, "Scenario::sample_time", "s");
  if (reference.kind == SignalKind::kSweep)
    throw InputError(
        "Scenario::reference is a sweep: expand it into one sine scenario per frequency");
  const double length = run_length();
  detail::Require(std::isfinite(length) && length >= sample_time, "Scenario::duration", length,
                  "duration >= sample_time [s]");
  detail::Require(
      length / sample_time <= kMaxScenarioSamples, "Scenario::duration", length,
      "at most " + FormatNumber(kMaxScenarioSamples) + " samples (kMaxScenarioSamples)");
  reference.Validate("Scenario::reference");
  if (input) {
    if (input->kind == SignalKind::kSweep) throw InputError("Scenario::input cannot be a sweep");
    input->Validate("Scenario::input");
  }
  if (output_disturbance) {
    if (output_disturbance->kind == SignalKind::kSweep)
      throw InputError("Scenario::output_disturbance cannot be a sweep");
    output_disturbance->Validate("Scenario::output_disturbance");
  }
}

Scenario OpenLoopScenario(const PlantParameters& plant, const Signal& input, double sample_time,
                          double duration, const MeasurementModel& measurement,
                          std::uint64_t seed) {
  Scenario s;
  s.plant = s.model = plant;
  s.mode = LoopMode::kOpenLoop;
  s.input = input;
  s.reference.kind = SignalKind::kStep;  // no reference in open loop: a zero step
  s.sample_time = sample_time;
  s.duration = duration;
  s.measurement = measurement;
  s.seed = seed;
  return s;
}

double Scenario::run_length() const { return duration ? *duration : DefaultDuration(reference); }

std::int64_t Scenario::num_samples() const {
  return static_cast<std::int64_t>(std::llround(run_length() / sample_time));
}

}  // namespace piezotune
