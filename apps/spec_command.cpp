// piezotune spec: a tuning spec written from a model and a few flags (the references and
// their targets, the sensor, the sample time); every other field takes data/paper_spec.json's
// value, and each field group's origin is printed and kept in the spec's description.
// Exit 0: written, 2: bad input (a malformed flag, a frequency at or above Nyquist, a
// reference no controller can track on the model's plant under its saturation).
#include <iostream>
#include <optional>

#include "command.hpp"
#include "piezotune/error.hpp"
#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/units.hpp"
#include "piezotune/tuning/spec_template.hpp"

namespace piezotune::app {

namespace {

struct SpecCommandOptions {
  std::string model, out, sensor, sample_time;
  std::vector<std::string> sines, steps;
  std::optional<std::uint64_t> seed;
};

SpecRequest RequestOf(const SpecCommandOptions& o) {
  SpecRequest request;
  for (const std::string& text : o.sines)
    request.references.push_back(ParseSineRequest(text, "--sine " + text));
  for (const std::string& text : o.steps)
    request.references.push_back(ParseStepRequest(text, "--step " + text));
  if (request.references.empty())
    throw InputError("give at least one reference: --sine F:A:E% or --step H:T");
  if (!o.sensor.empty()) {
    request.sensor_source = "--sensor " + o.sensor;
    request.sensor = ParseSensor(o.sensor, request.sensor_source, request.sensor);
  }
  if (!o.sample_time.empty()) {
    request.sample_time_source = "--sample-time " + o.sample_time;
    request.sample_time = ParseQuantity(o.sample_time, Quantity::kTime, request.sample_time_source);
  }
  request.seed = o.seed;
  return request;
}

int RunSpec(const SpecCommandOptions& o) {
  const SpecRequest request = RequestOf(o);
  CheckOutputs({{"--model", o.model}}, {{"--out", o.out}});
  const ModelFile model = ReadModelForCommand(o.model, "spec");
  const SpecDraft draft = DraftSpec(request, model, o.model);
  WriteSpecFile(o.out, draft.spec);
  for (const std::string& line : draft.origins) std::cout << line << "\n";
  std::cout << "spec: " << o.out << ", columns";
  for (const SpecColumn& c : draft.spec.columns) std::cout << " " << c.name;
  std::cout << " (tune it: piezotune tune --model " << o.model << " --spec " << o.out
            << " --out gains.json)\n";
  return 0;
}

}  // namespace

void RegisterSpec(CLI::App& root, CommandTable& table) {
  auto o = std::make_shared<SpecCommandOptions>();
  CLI::App* c =
      root.add_subcommand("spec",
                          "Write a tuning spec from a model and the references to track (the rest: "
                          "data/paper_spec.json's values)");
  AddModelOption(*c, o->model);
  c->add_option("--sine", o->sines,
                "F:A:E%: a sine of frequency F (Hz, kHz) and amplitude A (nm, um, mm, m) whose "
                "steady-state error stays within E % of A, e.g. 10Hz:50um:2% (repeatable)");
  c->add_option("--step", o->steps,
                "H:T: a step of height H that settles (2 %) within T (us, ms, s) and overshoots "
                "by at most 5 %, e.g. 50um:7.5ms (repeatable)");
  c->add_option("--sensor", o->sensor,
                "quantization=Q,noise=N (lengths; default: 50nm and 20nm, the paper's sensor)");
  c->add_option("--sample-time", o->sample_time,
                "The controller's sample time Ts, e.g. 0.2ms (default: 0.2ms, the paper's)");
  c->add_option("--seed", o->seed, "The spec's seed (default 1)");
  c->add_option("--out", o->out, "spec.json to write (atomically)")->required();
  c->footer(
      "Exit codes: 0 written, 2 bad input: a malformed flag or unit, a target of 0 %, a "
      "frequency at or above the Nyquist frequency 1/(2 Ts), or a reference that no controller "
      "can track on the model's plant under its saturation U. Every field not set by a flag "
      "takes data/paper_spec.json's value; each field group's origin is printed.");
  table[c] = [o] { return RunSpec(*o); };
}

}  // namespace piezotune::app
