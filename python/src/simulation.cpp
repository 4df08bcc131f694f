// simulate() and batch(): one closed-loop run of a gain-table column with its trace, and
// many runs on TBB threads and SIMD lanes with their metrics as arrays.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "batch_arguments.hpp"
#include "bindings.hpp"
#include "interruptible.hpp"
#include "piezotune/error.hpp"
#include "piezotune/io/csv.hpp"
#include "piezotune/io/results_io.hpp"
#include "piezotune/io/scenario_overrides.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/batch.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune::python {

namespace {

// simulate() holds its trace: 12 doubles a sample, 4.8 GB at this many samples.
constexpr std::int64_t kMaxTraceSamples = 50'000'000;

// A plant parameter by name: "U" sets the range to +-U, "U_min" and "U_max" one end.
using PlantSetter = void (*)(PlantParameters&, double);
constexpr std::pair<const char*, PlantSetter> kPlantFields[] = {
    {"a", [](PlantParameters& p, double v) { p.a = v; }},
    {"b", [](PlantParameters& p, double v) { p.b = v; }},
    {"dp", [](PlantParameters& p, double v) { p.dp = v; }},
    {"A", [](PlantParameters& p, double v) { p.A = v; }},
    {"B", [](PlantParameters& p, double v) { p.B = v; }},
    {"C", [](PlantParameters& p, double v) { p.C = v; }},
    {"U", [](PlantParameters& p, double v) { p.U = VoltageRange(v); }},
    {"U_min", [](PlantParameters& p, double v) { p.U.min = v; }},
    {"U_max", [](PlantParameters& p, double v) { p.U.max = v; }}};

PlantSetter PlantField(const std::string& name, const std::string& where) {
  for (const auto& [n, setter] : kPlantFields)
    if (name == n) return setter;
  throw InputError(where + ": unknown plant parameter '" + name +
                   "' (expected a, b, dp, A, B, C, U, U_min or U_max)");
}

LaneIsa ParseLanes(const std::string& text) {
  for (LaneIsa isa :
       {LaneIsa::kAuto, LaneIsa::kScalar, LaneIsa::kSse2, LaneIsa::kAvx2, LaneIsa::kAvx512})
    if (text == ToString(isa)) return isa;
  throw InputError("lanes: '" + text + "' is not one of: auto, scalar, sse2, avx2, avx512");
}

struct RunSettings {
  std::optional<std::string> reference;
  std::optional<double> duration;
  ScenarioOverrides overrides;  // its variant from:
  py::object variant;           // None or a dict merged over the column's variant
};

// The closed loop of one gain-table column on the model, as `piezotune simulate` builds it.
Scenario ColumnScenario(const Model& model, const Gains& gains, const std::string& column,
                        RunSettings s) {
  const GainColumn& c = gains.table.column(column);
  Scenario base = ScenarioForColumn(model.file.parameters, gains.table, c);
  if (s.reference) base.reference = ParseSignal(*s.reference, "reference");
  if (base.reference.kind == SignalKind::kSweep)
    throw InputError("reference: a sweep is a set of runs; give its sines to batch() instead");
  if (base.reference.kind == SignalKind::kCsv) LoadCsvReference(base.reference);
  base.duration = s.duration ? *s.duration : DefaultDuration(base.reference);
  if (!s.variant.is_none()) {
    const nlohmann::json patch = FromPython(s.variant, "variant", "");
    if (!patch.is_object())
      throw InputError("variant: expected a dict such as {'control_law': 'lyapunov'}");
    s.overrides.variant = patch;
  }
  ApplyOverrides(s.overrides, base);
  return base;
}

// The trace's columns as numpy arrays.
py::dict TraceDict(const Trace& trace) {
  py::dict t;
  const std::pair<const char*, const std::vector<double>*> columns[] = {
      {"t", &trace.t},
      {"xd", &trace.xd},
      {"x", &trace.x},
      {"y", &trace.y},
      {"x1_hat", &trace.x1_hat},
      {"x2_hat", &trace.x2_hat},
      {"x_dot", &trace.x_dot},
      {"x_dot_mean", &trace.x_dot_mean},
      {"u_cmd", &trace.u_cmd},
      {"u_applied", &trace.u_applied},
      {"h", &trace.h},
      {"theta_hat", &trace.theta_hat},
      {"harmonic_p", &trace.harmonic_p},
      {"harmonic_q", &trace.harmonic_q}};
  for (const auto& [name, values] : columns)
    t[name] = py::array_t<double>(values->size(), values->data());
  return t;
}

py::tuple Simulate(const Model& model, const Gains& gains, const std::string& column,
                   std::optional<std::string> reference, std::optional<double> duration,
                   std::uint64_t seed, std::optional<double> sample_time,
                   std::optional<double> quantization, std::optional<double> noise_std,
                   std::optional<int> delay, const py::object& variant, const py::object& plant) {
  Scenario s = ColumnScenario(
      model, gains, column,
      {reference, duration, {sample_time, quantization, noise_std, delay, {}, "variant"}, variant});
  s.seed = seed;
  if (!plant.is_none())
    for (const auto& [key, value] : plant.cast<py::dict>())
      PlantField(key.cast<std::string>(), "plant")(s.plant, value.cast<double>());
  Trace trace;
  if (s.num_samples() > kMaxTraceSamples)
    throw InputError(
        "duration: " + FormatNumber(s.run_length()) + " s is " + std::to_string(s.num_samples()) +
        " samples; simulate() keeps the trace in memory (14 arrays), at most " +
        std::to_string(kMaxTraceSamples) + " samples: use batch() for the metrics alone");
  const ScenarioResult result = RunInterruptibly([&] { return SimulateScenario(s, &trace); });
  // ScenarioMetrics as a dict of floats (NaN where not measured), from the JSON form
  // the command line writes, so the names are the same.
  return py::make_tuple(TraceDict(trace), ToPython(ResultToJson(result)));
}

// The batch's runs: `base` with each run's plant fields, seed and delay (every argument an
// array of the batch's length n or a scalar for all runs), each run checked.
std::vector<Scenario> BatchScenarios(const Scenario& base, const py::object& plants,
                                     const py::object& seeds, const py::object& delays) {
  BatchArguments arguments;
  std::vector<std::pair<PlantSetter, std::vector<double>>> fields;
  if (!plants.is_none())
    for (const auto& [key, value] : plants.cast<py::dict>()) {
      const std::string name = key.cast<std::string>();
      fields.emplace_back(PlantField(name, "plants"),
                          arguments.Numbers(value, "plants['" + name + "']"));
    }
  std::optional<std::vector<std::uint64_t>> seed_values;
  std::optional<std::vector<std::int64_t>> delay_values;
  if (!seeds.is_none()) seed_values = arguments.Seeds(seeds);
  if (!delays.is_none()) delay_values = arguments.Delays(delays);
  const std::size_t n = arguments.length();
  auto at = [n](const auto& values, std::size_t i) {
    return values.size() == n ? values[i] : values[0];
  };
  std::vector<Scenario> scenarios(n, base);
  for (std::size_t i = 0; i < n; ++i) {
    Scenario& s = scenarios[i];
    for (const auto& [set, values] : fields) set(s.plant, at(values, i));
    if (seed_values) s.seed = at(*seed_values, i);
    if (delay_values) s.measurement.delay = static_cast<int>(at(*delay_values, i));
    try {
      s.Validate();
    } catch (const InputError& e) {
      throw InputError("run " + std::to_string(i) + ": " + e.what());
    }
  }
  return scenarios;
}

// One array per metric, named as in the JSON files; NaN where not measured, inf kept.
py::dict BatchDict(const std::vector<ScenarioResult>& results) {
  const std::size_t n = results.size();
  py::dict out;
  for (const auto& [name, member] : kMetricFields) {
    py::array_t<double> a(static_cast<py::ssize_t>(n));
    double* d = a.mutable_data();
    for (std::size_t i = 0; i < n; ++i) d[i] = results[i].metrics.*member;
    out[name] = a;
  }
  py::array_t<bool> diverged(n);
  py::array_t<std::int64_t> samples(n);
  for (std::size_t i = 0; i < n; ++i) {
    diverged.mutable_data()[i] = results[i].diverged;
    samples.mutable_data()[i] = results[i].samples;
  }
  out["diverged"] = diverged;
  out["samples"] = samples;
  return out;
}

py::dict Batch(const Model& model, const Gains& gains, const std::string& column,
               const py::object& plants, const py::object& seeds, const py::object& delays,
               std::optional<std::string> reference, std::optional<double> duration,
               std::optional<double> quantization, std::optional<double> noise_std, int threads,
               const std::string& lanes) {
  const Scenario base = ColumnScenario(
      model, gains, column,
      {reference, duration, {{}, quantization, noise_std, {}, {}, "variant"}, py::none()});
  const std::vector<Scenario> scenarios = BatchScenarios(base, plants, seeds, delays);
  BatchOptions options;
  options.threads = threads;
  options.lanes = ParseLanes(lanes);
  return BatchDict(RunInterruptibly([&] { return RunBatch(scenarios, options); }));
}

}  // namespace

void DefineSimulation(py::module_& m) {
  m.def("simulate", &Simulate, py::arg("model"), py::arg("gains"), py::arg("column") = "0",
        py::kw_only(), py::arg("reference") = py::none(), py::arg("duration") = py::none(),
        py::arg("seed") = 1, py::arg("sample_time") = py::none(),
        py::arg("quantization") = py::none(), py::arg("noise_std") = py::none(),
        py::arg("delay") = py::none(), py::arg("variant") = py::none(),
        py::arg("plant") = py::none(),
        "One closed-loop run of a gain-table column (as `piezotune simulate`): returns (trace, "
        "result), the "
        "trace a dict of numpy arrays (t, xd, x, y, x1_hat, x2_hat, x_dot, x_dot_mean, u_cmd, "
        "u_applied, h, "
        "theta_hat) and the result a dict (diverged, samples, seed, metrics). `plant`: parameters "
        "of the "
        "simulated plant that differ from the model (which the controller keeps).");
  m.def("batch", &Batch, py::arg("model"), py::arg("gains"), py::arg("column") = "0", py::kw_only(),
        py::arg("plants") = py::none(), py::arg("seeds") = py::none(),
        py::arg("delays") = py::none(), py::arg("reference") = py::none(),
        py::arg("duration") = py::none(), py::arg("quantization") = py::none(),
        py::arg("noise_std") = py::none(), py::arg("threads") = 0, py::arg("lanes") = "auto",
        "Many closed-loop runs of one column on TBB threads and SIMD lanes, the GIL released. "
        "`plants`: a dict "
        "of parameter name -> array (or scalar) of the simulated plants; `seeds`, `delays`: "
        "per-run sensor "
        "noise seeds and measurement delays [samples]. Returns a dict of numpy arrays: every "
        "metric of "
        "simulate()'s result, plus diverged and samples. Bit-identical for any threads and lanes.");
}

}  // namespace piezotune::python
