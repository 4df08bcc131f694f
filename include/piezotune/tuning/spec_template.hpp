#pragma once
// A tuning spec written from a model and a few requests (`piezotune spec`, docs/workflow.md,
// "Write spec.json"): the references with their targets, the sensor and the controller's
// sample time; every other field takes the value data/paper_spec.json shows to work, and the
// draft says where each field group came from. References no controller can track on the
// model's plant under its amplifier range are refused (tuning/reachability.hpp).

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "piezotune/io/model_file.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune {

// data/paper_spec.json's setting, the defaults of a drafted spec.
inline constexpr double kPaperSampleTime = 2e-4;          // [s], the paper's 5 kHz dSPACE loop
inline constexpr double kPaperQuantization = 50e-9;       // [m], Keyence LC2420
inline constexpr double kPaperNoiseStd = 20e-9;           // [m]
inline constexpr double kPaperBoxPercent = 10.0;          // [%] on a, b, dp, A, B, C
inline constexpr int kPaperBoxSamples = 16;               // draws beside the 64 corners
inline constexpr int kPaperHarmonics = 3;                 // a sine column's internal model
inline constexpr double kPaperMaxOvershootPercent = 5.0;  // a step column's limit [%]

// One reference with its target, and how the caller names it in messages.
struct ReferenceRequest {
  std::string source;  // "--sine 10Hz:50um:2%": every message about it starts so
  Signal reference;
  ColumnRequirements requirements;
};

// "F:A:E%" (10Hz:50um:2%): a sine of frequency F and amplitude A whose steady-state error
// stays within E % of A. "H:T" (50um:7.5ms): a step of height H that settles (2 %) within
// T, overshooting by at most kPaperMaxOvershootPercent. Units: Hz, kHz; m, mm, um, nm; s, ms,
// us (io/units.hpp). Throws InputError "<source>: ..." for a malformed text.
ReferenceRequest ParseSineRequest(std::string_view text, std::string source);
ReferenceRequest ParseStepRequest(std::string_view text, std::string source);

// "quantization=50nm,noise=20nm" (either key may be left out: the paper's value) over `sensor`.
// Throws InputError "<source>: ..." for an unknown key or a value that is not a length.
MeasurementModel ParseSensor(std::string_view text, std::string_view source,
                             MeasurementModel sensor);

struct SpecRequest {
  std::vector<ReferenceRequest> references;                     // one column each, in this order
  MeasurementModel sensor{kPaperQuantization, kPaperNoiseStd};  // its delay is the model's
  std::string sensor_source;              // how the caller gave the sensor; "": the paper's
  double sample_time = kPaperSampleTime;  // [s]
  std::string sample_time_source;         // how the caller gave it; "": the paper's
  std::optional<std::uint64_t> seed;      // unset: the paper's
};

struct SpecDraft {
  TuningSpec spec;  // valid: what `tune` and `verify` read back
  // Per field group, where its values came from ("saturation: U = 10 V, from m.json").
  std::vector<std::string> origins;
};

// Builds the spec, validates it (a rule a request breaks is reported at the request's
// source: "--sine 3kHz:50um:2%: expected frequencies < 2500 Hz, ..., got sine:..."), then
// checks that the nominal plant of `model` can track each reference under its saturation.
SpecDraft DraftSpec(const SpecRequest& request, const ModelFile& model,
                    const std::string& model_file);

}  // namespace piezotune
