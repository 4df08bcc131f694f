// piezotune generate: synthetic "recorded" open-loop data from a model.
#include <cmath>
#include <iostream>
#include <iterator>
#include <optional>

#include "command.hpp"
#include "piezotune/error.hpp"
#include "piezotune/identification/record_model.hpp"
#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/io/results_io.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/measurement.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune::app {

namespace {

struct GenerateOptions {
  std::string model, experiment, out;
  double sample_time = 0.0;
  std::optional<double> duration;
  double quantization = 0.0, noise_std = 0.0;
  int delay = 0;
  std::string intersample = "zoh";
  bool noise_first = false, quiet = false;
  std::uint64_t seed = 1;
};

// The open-loop record of an input linear between its samples (foh), through the plant of
// the identification's fits: the plant at rest with the first sample's input held, and
// the sensor of the simulator. True when the model diverged.
bool GenerateLinearInterSample(const Scenario& s, CsvTraceWriter& writer) {
  const std::int64_t n = s.num_samples();
  std::vector<double> u(static_cast<std::size_t>(n)), v(u.size()), x;
  for (std::size_t k = 0; k < u.size(); ++k) {
    u[k] = s.input->Evaluate(static_cast<double>(k) * s.sample_time).value;
    v[k] = s.plant.U.clamp(u[k]);
  }
  x.reserve(v.size());
  identification::ModelDeflection(PlantCoefficients<double>::FromParameters(s.plant), s.sample_time,
                                  Intersample::kFoh, v, 0.0, std::back_inserter(x));
  Sensor sensor(s.measurement, s.seed);
  writer.Begin(n);
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (!(std::abs(x[k]) < kDivergenceLimit)) return true;
    TraceRow row{};
    row.t = static_cast<double>(k) * s.sample_time;
    row.x = x[k];
    row.y = sensor.Measure(x[k]);
    row.u_cmd = u[k];
    row.u_applied = v[k];
    writer.Append(row);
  }
  return false;
}

int RunGenerate(const GenerateOptions& o) {
  CheckOutputs({{"--model", o.model}}, {{"--out", o.out}});
  const ModelFile model = ReadModelForCommand(o.model, "generate");
  const Signal input = ParseSignal(o.experiment, "--experiment");
  if (input.kind == SignalKind::kSweep || input.kind == SignalKind::kCsv)
    throw InputError("--experiment '" + o.experiment +
                     "': expected step, sine, multisine or chirp");
  const double duration = o.duration ? *o.duration : input.duration;
  if (!(duration > 0.0))
    throw InputError("--experiment '" + o.experiment +
                     "': give duration=S in the experiment or --duration");
  const Scenario s =
      OpenLoopScenario(model.parameters, input, o.sample_time, duration,
                       {o.quantization, o.noise_std, o.delay, o.noise_first}, o.seed);
  CheckRunSize("--duration " + FormatNumber(duration) + " s at --sample-time " +
                   FormatNumber(o.sample_time) + " s",
               s.num_samples(), o.out, "--out", TraceColumns::kRecord);
  // Streamed to the file as simulated; put in place only if the run completes.
  CsvTraceWriter writer(o.out, TraceColumns::kRecord, "generate",
                        LongRunProgress(s.num_samples(), o.quiet));
  const bool diverged = ParseIntersample(o.intersample, "--intersample") == Intersample::kZoh
                            ? SimulateScenario(s, &writer).diverged
                            : GenerateLinearInterSample(s, writer);
  if (diverged)
    throw InputError(o.model + ": the model diverged under --experiment " + o.experiment);
  writer.Commit();
  std::cerr << "piezotune generate: wrote " << writer.rows() << " samples (t_s, u_V, y_m) to "
            << o.out << "\n";
  return 0;
}

}  // namespace

void RegisterGenerate(CLI::App& root, CommandTable& table) {
  auto o = std::make_shared<GenerateOptions>();
  CLI::App* c = root.add_subcommand("generate",
                                    "Write synthetic open-loop data (t_s, u_V, y_m) from a model");
  AddModelOption(*c, o->model);
  c->add_option(
       "--experiment", o->experiment,
       "Input voltage [V]: step:height=5,time=0.002,duration=0.05 | sine:amplitude=..,frequency=..,"
       "offset=..,duration=.. | multisine:amplitude=..,from=..,to=..,points=..,duration=.. | "
       "chirp:amplitude=..,from=..,to=..,duration=..")
      ->required();
  c->add_option("--sample-time", o->sample_time, "Sample time [s]")->required()->check(Positive());
  c->add_option("--duration", o->duration, "Record length [s] (default: the experiment's duration)")
      ->check(Positive());
  c->add_option("--quantization", o->quantization, "Sensor quantisation step [m]")
      ->check(NonNegative());
  c->add_option("--noise-std", o->noise_std, "Sensor noise standard deviation [m]")
      ->check(NonNegative());
  c->add_flag(
      "--noise-before-quantization", o->noise_first,
      "Add the noise ahead of the quantiser, as in an ADC (default: quantise, then add noise)");
  c->add_option("--measurement-delay", o->delay, "Measurement delay [samples]")
      ->check(CLI::Range(0, kMaxMeasurementDelay));
  AddHiddenAlias(*c, "--delay", o->delay)
      ->check(CLI::Range(0, kMaxMeasurementDelay));  // the name before 0.2
  c->add_option(
       "--intersample", o->intersample,
       "The input between samples: zoh (held, as from a DAC; the plant starts at rest at 0 V) | "
       "foh (linear to the next sample; the plant starts at rest at the first sample's input)")
      ->capture_default_str();
  AddQuietOption(*c, o->quiet);
  c->add_option("--seed", o->seed, "Noise seed");
  c->add_option("--out", o->out, "Output CSV (written atomically)")->required();
  table[c] = [o] { return RunGenerate(*o); };
}

}  // namespace piezotune::app
