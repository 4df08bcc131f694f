// piezotune simulate: one closed-loop run (or a harmonic sweep) of a gain-table column.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>

#include "command.hpp"
#include "piezotune/error.hpp"
#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/csv.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/io/results_io.hpp"
#include "piezotune/io/scenario_overrides.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/batch.hpp"

namespace piezotune::app {

namespace {

struct SimulateOptions {
  std::string model, gains, column = "0", reference, trace, variant;
  std::optional<double> duration, sample_time, quantization, noise_std;
  std::optional<int> delay;
  std::uint64_t seed = 1;
  int threads = 0;
  bool quiet = false;
  CsvOptions csv;  // columns and units of a csv: reference
};

// The table's scenario for the column with the flags' overrides.
Scenario BaseScenario(const SimulateOptions& o, const ModelFile& model, const GainTable& table,
                      const GainColumn& column) {
  Scenario base = ScenarioForColumn(model.parameters, table, column);
  ScenarioOverrides overrides{o.sample_time, o.quantization, o.noise_std, o.delay, {}, "--variant"};
  if (!o.variant.empty()) {
    // Merged over the table's variant, as a spec's variant_candidates over its variant.
    const nlohmann::json patch =
        nlohmann::json::parse(o.variant, nullptr, /*allow_exceptions=*/false);
    if (patch.is_discarded() || !patch.is_object())
      throw InputError(
          "--variant: expected a JSON object such as {\"control_law\": \"lyapunov\"}, got " +
          o.variant);
    overrides.variant = patch;
  }
  ApplyOverrides(overrides, base);
  base.seed = o.seed;
  return base;
}

// One run per sine of the sweep, in a batch: the gain and phase at each frequency and the
// bandwidth.
void RunSweep(const SimulateOptions& o, const Scenario& base, const Signal& reference,
              nlohmann::json& out) {
  std::vector<Scenario> scenarios;
  for (const Signal& sine : ExpandSweep(reference)) {
    Scenario s = base;
    s.reference = sine;
    s.duration = o.duration ? *o.duration : DefaultDuration(sine);
    scenarios.push_back(s);
  }
  const auto results = RunBatch(scenarios, {o.threads});
  std::vector<double> frequencies, gains;
  nlohmann::json points = nlohmann::json::array();
  for (std::size_t i = 0; i < results.size(); ++i) {
    frequencies.push_back(scenarios[i].reference.frequency);
    gains.push_back(results[i].diverged ? kNotMeasured : results[i].metrics.fundamental_gain);
    points.push_back({{"frequency_hz", frequencies.back()},
                      {"gain", NumberOrNull(gains.back())},
                      {"phase_rad", NumberOrNull(results[i].metrics.fundamental_phase)},
                      {"max_error_percent", NumberOrNull(results[i].metrics.max_error_percent)},
                      {"max_abs_u_cmd_V", results[i].metrics.max_abs_u_cmd},
                      {"diverged", results[i].diverged}});
  }
  out["sweep"] = points;
  out["bandwidth_hz"] = NumberOrNull(BandwidthFromSweep(frequencies, gains));
  out["bandwidth_note"] = "first frequency where the fundamental of x over xd falls below -3 dB";
}

// One run, its trace streamed to --trace as simulated (put in place at the end); without
// one, a long run still shows its progress.
void RunSingle(const SimulateOptions& o, Scenario base, const std::string& column,
               nlohmann::json& out) {
  base.duration = o.duration ? *o.duration : DefaultDuration(base.reference);
  CheckRunSize("--duration " + FormatNumber(base.run_length()) +
                   " s at Ts = " + FormatNumber(base.sample_time) + " s",
               base.num_samples(), o.trace, "--trace", TraceColumns::kTrace);
  std::optional<CsvTraceWriter> writer;
  std::optional<ProgressTraceSink> counter;
  TraceSink* sink = nullptr;
  const ProgressOptions progress = LongRunProgress(base.num_samples(), o.quiet);
  if (!o.trace.empty())
    sink = &writer.emplace(o.trace, TraceColumns::kTrace, "simulate", progress);
  else if (base.num_samples() >= kLongRunSamples)
    sink = &counter.emplace("simulate", progress);
  const ScenarioResult result = SimulateScenario(base, sink);
  out["duration_s"] = base.run_length();
  out["result"] = ResultToJson(result);
  const ScenarioMetrics& m = result.metrics;
  std::fprintf(stderr,
               "piezotune simulate: %s, %s: steady-state max error %.3g %% (RMS %.3g %%), "
               "max |u_cmd| %.3g V, saturated %.1f %% of samples%s\n",
               column.c_str(), base.reference.ToString().c_str(), m.max_error_percent,
               m.rms_error_percent, m.max_abs_u_cmd, 100.0 * m.saturated_fraction,
               result.diverged ? ", DIVERGED" : "");
  if (writer) writer->Commit();
}

int RunSimulate(const SimulateOptions& o) {
  std::vector<NamedPath> inputs{{"--model", o.model}, {"--gains", o.gains}};
  if (o.reference.rfind("csv:", 0) == 0) inputs.push_back({"--reference", o.reference.substr(4)});
  CheckOutputs(inputs, {{"--trace", o.trace}});
  const ModelFile model = ReadModelForCommand(o.model, "simulate");
  const GainTable table = ReadGainTable(o.gains);
  if (const std::string note = OtherModelNote(table, o.gains, o.model); !note.empty())
    std::cerr << "piezotune simulate: note: " << note << "\n";
  const GainColumn& column = table.column(o.column);
  Signal reference = column.reference;
  if (!o.reference.empty()) reference = ParseSignal(o.reference, "--reference");
  if (reference.kind == SignalKind::kCsv) LoadCsvReference(reference, o.csv);
  Scenario base = BaseScenario(o, model, table, column);
  nlohmann::json out = {{"model", o.model},
                        {"gains", o.gains},
                        {"column", column.name},
                        {"reference", reference.ToString()},
                        {"sample_time_s", base.sample_time},
                        {"variant", VariantToJson(base.variant)},
                        {"gains_used", GainSetToJson(base.gains)}};
  base.reference = reference;
  if (reference.kind == SignalKind::kSweep)
    RunSweep(o, base, reference, out);
  else
    RunSingle(o, base, column.name, out);
  std::cout << out.dump(2) << "\n";
  return 0;
}

}  // namespace

void RegisterSimulate(CLI::App& root, CommandTable& table) {
  auto options = std::make_shared<SimulateOptions>();
  CLI::App* c = root.add_subcommand(
      "simulate", "Simulate one gain-table column in closed loop and print its metrics as JSON");
  AddModelOption(*c, options->model);
  AddGainsOption(*c, options->gains);
  c->add_option("--column", options->column, "Column name or 0-based index (default 0)");
  c->add_option("--reference", options->reference,
                "sine:frequency=10,amplitude=50e-6 | step:height=50e-6 | "
                "sweep:from=1,to=1000,points=30 | csv:FILE (default: the column's reference)");
  c->add_option("--duration", options->duration, "Run length [s] (default max(1 s, 10 periods))")
      ->check(Positive());
  c->add_option("--sample-time", options->sample_time,
                "Controller sample time Ts [s] (default: the table's)")
      ->check(Positive());
  c->add_option("--quantization", options->quantization, "Sensor quantisation step [m]")
      ->check(NonNegative());
  c->add_option("--noise-std", options->noise_std, "Sensor noise standard deviation [m]")
      ->check(NonNegative());
  c->add_option("--delay", options->delay,
                "Measurement delay d [controller samples]: y_k reads x_{k-d} (default 0)")
      ->check(CLI::Range(0, kMaxMeasurementDelay));
  c->add_option(
      "--variant", options->variant,
      "JSON fields over the table's variant, e.g. '{\"control_law\": \"lyapunov\"}' (control_law, "
      "nominal_term, hysteresis_feedforward, observer_model, discretization, substeps)");
  c->add_option("--seed", options->seed, "Noise seed");
  AddThreadsOption(*c, options->threads);
  c->add_option("--trace", options->trace, "Write the per-sample trace to this CSV");
  AddCsvOptions(*c, options->csv);
  AddQuietOption(*c, options->quiet);
  table[c] = [options] { return RunSimulate(*options); };
}

}  // namespace piezotune::app
