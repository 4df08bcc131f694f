#include "piezotune/tuning/spec_template.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <iterator>

#include "piezotune/error.hpp"
#include "piezotune/io/units.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/feasibility.hpp"
#include "piezotune/tuning/reachability.hpp"
#include "piezotune/tuning/tune_summary.hpp"

namespace piezotune {

namespace {

// The sweep's top stays this share of the Nyquist frequency below it at a slow sample time.
constexpr double kSweepTopShareOfNyquist = 0.8;
// A step run lasts at least this many times its settling target.
constexpr double kStepRunPerSettling = 2.0;

std::vector<std::string_view> Split(std::string_view text, char separator) {
  std::vector<std::string_view> parts;
  for (std::size_t start = 0;;) {
    const std::size_t end = text.find(separator, start);
    parts.push_back(text.substr(start, end == std::string_view::npos ? end : end - start));
    if (end == std::string_view::npos) return parts;
    start = end + 1;
  }
}

std::vector<std::string_view> Fields(std::string_view text, std::size_t count,
                                     const std::string& source, const char* form) {
  const std::vector<std::string_view> parts = Split(text, ':');
  if (parts.size() != count)
    throw InputError(source + ": expected " + form + ", got " + std::to_string(parts.size()) +
                     " field" + (parts.size() == 1 ? "" : "s"));
  return parts;
}

// "2%" -> 2.
double Percent(std::string_view text, const std::string& source) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || std::string_view(end, text.data() + text.size() - end) != "%" ||
      !std::isfinite(value))
    throw InputError(source + ": '" + std::string(text) +
                     "' is not a percentage (expected a number and %, as 2%)");
  return value;
}

// The paper spec's variant (the default tuned variant), its feedback aligned to the middle
// of the delays [d, d + 1].
Variant PaperVariant(int delay) {
  Variant v = kDefaultTunedVariant;
  v.compensated_delay = delay + 0.5;
  return v;
}

std::string Compact(double value, Quantity q) {  // "10Hz"
  std::string text = FormatQuantity(value, q);
  text.erase(std::remove(text.begin(), text.end(), ' '), text.end());
  return text;
}

std::string UniqueName(const std::vector<SpecColumn>& columns, const std::string& base) {
  std::string name = base;
  for (int n = 2; std::any_of(columns.begin(), columns.end(),
                              [&](const SpecColumn& c) { return c.name == name; });
       ++n)
    name = base + "_" + std::to_string(n);
  return name;
}

// The sine columns carry the internal model of the period; a step column runs without the
// reference's jump in n (which rings the resonance) and weighs its settling and overshoot.
SpecColumn ColumnOf(const ReferenceRequest& r, const TuningSpec& spec) {
  SpecColumn c;
  c.reference = r.reference;
  c.requirements = r.requirements;
  c.objective = spec.objective;
  c.variant = spec.variant;
  if (r.reference.kind == SignalKind::kStep) {
    c.name = UniqueName(spec.columns, "step");
    c.variant = StepVariantOf(spec.variant);
    c.objective.weights.settling_time = 1.0;
    c.objective.weights.overshoot = 0.05;
    c.objective_overridden = true;
  } else {
    c.name = UniqueName(spec.columns, Compact(r.reference.frequency, Quantity::kFrequency));
    c.variant->harmonics = kPaperHarmonics;
  }
  return c;
}

double LargestPeak(const SpecRequest& request) {
  double peak = 0.0;
  for (const ReferenceRequest& r : request.references) peak = std::max(peak, r.reference.scale());
  return peak;
}

// The measurement delays [d, d + 1]: d from the model's identified input delay (as `tune`
// takes it), one sample of uncertainty above it. Returns where d came from.
std::string SetDelays(TuningSpec& spec, const ModelFile& model, const std::string& model_file) {
  std::string origin = ApplyModelDelay(spec, model, model_file);
  if (origin.empty())
    origin = model.input_delay ? "0 samples, from " + model_file + "'s identified input delay 0 ms"
                               : "0 samples (" + model_file + " holds no identified input delay)";
  const int d = spec.delays.front();
  spec.delays = {d, d + 1};
  spec.measurement.delay = d;
  spec.delays_given = true;
  spec.variant = PaperVariant(d);
  return origin;
}

// Validate, each broken rule reported at the request's source of its field.
void ValidateAtSources(const TuningSpec& spec, const SpecRequest& request) {
  try {
    spec.Validate();
  } catch (const InputError& e) {
    std::vector<std::pair<std::string, std::string>> sources{
        {"TuningSpec::measurement", request.sensor_source},
        {"TuningSpec::sample_time", request.sample_time_source}};
    for (std::size_t i = 0; i < request.references.size(); ++i)
      sources.push_back(
          {"TuningSpec::columns[" + std::to_string(i) + "]", request.references[i].source});
    for (const auto& [field, source] : sources) {
      const bool within = e.field().rfind(field, 0) == 0 &&
                          (e.field().size() == field.size() || e.field()[field.size()] == '.');
      if (within && !source.empty())
        throw InputError(source + ": expected " + e.condition() + ", got " + e.value());
    }
    throw;
  }
}

std::vector<std::string> Origins(const TuningSpec& s, const SpecRequest& request,
                                 const std::string& model_file, const std::string& delay_origin) {
  const auto given = [](const std::string& source, const std::string& paper) {
    return source.empty() ? paper : "as given";
  };
  return {
      "sample time: " + FormatQuantity(s.sample_time, Quantity::kTime) + " (" +
          given(request.sample_time_source,
                "paper_spec's, the loop its defaults were shown to work at") +
          ")",
      "saturation: U = " + s.saturation.text() + " V, from " + model_file,
      "measurement: quantization " + FormatQuantity(s.measurement.quantization, Quantity::kLength) +
          ", noise " + FormatQuantity(s.measurement.noise_std, Quantity::kLength) + " (" +
          given(request.sensor_source, "paper_spec's Keyence LC2420") + "); delay " +
          std::to_string(s.delays[0]) + " or " + std::to_string(s.delays[1]) +
          " samples: " + delay_origin + ", plus one sample of uncertainty",
      "robust set: +-" + FormatNumber(s.robustness.percent) + " % box on a, b, dp, A, B, C, its " +
          std::to_string(1 << s.robustness.parameters.size()) + " corners, " +
          std::to_string(s.robustness.samples) +
          " draws and the nominal plant; plants that need more than U excluded (paper_spec's)",
      "variant: paper_spec's (" + VariantText(s.variant) +
          ", feedback aligned to d_c = " + FormatNumber(s.variant.compensated_delay) +
          "); sine columns add harmonics " + std::to_string(kPaperHarmonics) +
          ", step columns n = none and weigh settling and overshoot (paper_spec's columns)",
      "search: paper_spec's gain bounds, " + ToString(s.algorithm.global) + " " +
          std::to_string(s.algorithm.global_evaluations) + " + " + ToString(s.algorithm.local) +
          " " + std::to_string(s.algorithm.local_evaluations) + " evaluations, " +
          std::to_string(s.algorithm.starts) + " starts, from the bounds' centre, seed " +
          std::to_string(s.seed),
      "sweep and step test: " + s.sweep.ToString() + ", " + s.step_test.ToString() +
          " (paper_spec's, at the references' largest amplitude)"};
}

void RequireReachableOnModel(const TuningSpec& spec, const SpecRequest& request,
                             const ModelFile& model, const std::string& model_file) {
  for (std::size_t i = 0; i < spec.columns.size(); ++i) {
    const Signal& reference = spec.columns[i].reference;
    RequireReachable(reference,
                     InverseVoltageBound(model.parameters, reference, spec.sample_time,
                                         DefaultDuration(reference)),
                     spec.saturation, request.references[i].source,
                     "the nominal plant of " + model_file);
  }
}

}  // namespace

ReferenceRequest ParseSineRequest(std::string_view text, std::string source) {
  const auto parts =
      Fields(text, 3, source, "F:A:E% (frequency:amplitude:max error, as 10Hz:50um:2%)");
  ReferenceRequest r;
  r.reference.kind = SignalKind::kSine;
  r.reference.frequency = ParseQuantity(parts[0], Quantity::kFrequency, source);
  r.reference.amplitude = ParseQuantity(parts[1], Quantity::kLength, source);
  r.requirements.max_error_percent = Percent(parts[2], source);
  r.source = std::move(source);
  return r;
}

ReferenceRequest ParseStepRequest(std::string_view text, std::string source) {
  const auto parts = Fields(text, 2, source, "H:T (height:settling time, as 50um:7.5ms)");
  ReferenceRequest r;
  r.reference.kind = SignalKind::kStep;
  r.reference.height = ParseQuantity(parts[0], Quantity::kLength, source);
  const double settling = ParseQuantity(parts[1], Quantity::kTime, source);
  r.reference.duration = std::max(DefaultStepTest().duration, kStepRunPerSettling * settling);
  r.requirements.settling_time = settling;
  r.requirements.max_overshoot_percent = kPaperMaxOvershootPercent;
  r.source = std::move(source);
  return r;
}

MeasurementModel ParseSensor(std::string_view text, std::string_view source,
                             MeasurementModel sensor) {
  for (const std::string_view item : Split(text, ',')) {
    const std::size_t eq = item.find('=');
    const std::string_view key = item.substr(0, eq);
    if (eq == std::string_view::npos || (key != "quantization" && key != "noise"))
      throw InputError(std::string(source) + ": '" + std::string(item) +
                       "': expected quantization=<length> or noise=<length>");
    const double value = ParseQuantity(item.substr(eq + 1), Quantity::kLength, source);
    (key == "quantization" ? sensor.quantization : sensor.noise_std) = value;
  }
  return sensor;
}

SpecDraft DraftSpec(const SpecRequest& request, const ModelFile& model,
                    const std::string& model_file) {
  TuningSpec s;
  s.sample_time = request.sample_time;
  s.saturation = s.u_range = model.parameters.U;
  s.measurement = request.sensor;
  const std::string delay_origin = SetDelays(s, model, model_file);
  s.infeasible = InfeasiblePolicy::kExclude;
  s.robustness.kind = RobustnessKind::kBox;
  s.robustness.percent = kPaperBoxPercent;
  s.robustness.parameters.assign(std::begin(kBoxParameters), std::end(kBoxParameters));
  s.robustness.samples = kPaperBoxSamples;
  s.robustness.corners = true;
  if (request.seed) s.seed = *request.seed;
  for (const ReferenceRequest& r : request.references) s.columns.push_back(ColumnOf(r, s));
  const double amplitude = LargestPeak(request);
  s.sweep = DefaultSweep();
  s.sweep.to = std::min(s.sweep.to, kSweepTopShareOfNyquist * 0.5 / s.sample_time);
  s.sweep.amplitude = amplitude;
  s.step_test = DefaultStepTest();
  s.step_test.height = amplitude;
  for (const SpecColumn& c : s.columns)
    if (c.reference.kind == SignalKind::kStep) {
      s.step_test = c.reference;
      break;
    }
  ValidateAtSources(s, request);
  RequireReachableOnModel(s, request, model, model_file);
  SpecDraft draft{s, Origins(s, request, model_file, delay_origin)};
  draft.spec.description = "Written by piezotune spec from " + model_file + ". ";
  for (const std::string& line : draft.origins) draft.spec.description += line + ". ";
  draft.spec.description.pop_back();
  return draft;
}

}  // namespace piezotune
