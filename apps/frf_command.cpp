// piezotune frf: the measured frequency response of a record (Welch H1, coherence, 95 %
// band) as FRF.json and, with --model, the model's responses against it.
#include <iostream>
#include <optional>

#include "command.hpp"
#include "piezotune/error.hpp"
#include "piezotune/identification/fit_report.hpp"
#include "piezotune/identification/frf.hpp"
#include "piezotune/identification/record_model.hpp"
#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/csv.hpp"
#include "piezotune/io/sha256.hpp"

namespace piezotune::app {

namespace {

struct FrfCommandOptions {
  std::string data, out, band, model;
  std::vector<std::string> intersample;
  double resolution = 0.0;
  std::optional<int> delay;
  CsvOptions csv;
};

// "F0:F1" in Hz.
void ParseBand(const std::string& text, identification::FrfOptions& options) {
  const std::size_t colon = text.find(':');
  double from = 0.0, to = 0.0;
  if (colon == std::string::npos || !CLI::detail::lexical_cast(text.substr(0, colon), from) ||
      !CLI::detail::lexical_cast(text.substr(colon + 1), to))
    throw InputError("--band '" + text + "': expected F0:F1 in Hz, as 10:1000");
  options.from = from;
  options.to = to;
}

int RunFrf(const FrfCommandOptions& o) {
  CheckOutputs({{"--data", o.data}, {"--model", o.model}}, {{"--out", o.out}});
  identification::FrfOptions options;
  if (!o.band.empty()) ParseBand(o.band, options);
  options.resolution = o.resolution;
  std::optional<PlantParameters> parameters;
  int delay = 0;
  if (!o.model.empty()) {
    const ModelFile model = ReadModelForCommand(o.model, "frf");
    parameters = model.parameters;
    delay = o.delay ? *o.delay : identification::ModelInputDelay(model, o.model);
  }
  Record record = ReadRecord(o.data, o.csv);
  ApplyIntersample(o.intersample, {&record}, "--intersample");
  const identification::FrfReport report =
      identification::MeasureFrf(record, options, parameters, delay);
  nlohmann::json out = identification::FrfReportToJson(report);
  out["record"] = {{"file", o.data}, {"sha256", Sha256OfFile(o.data)}};
  if (parameters) out["model_file"] = {{"file", o.model}, {"sha256", Sha256OfFile(o.model)}};
  WriteFileAtomically(o.out, out.dump(1) + "\n");
  std::cout << identification::FormatFrfReport(report);
  if (report.model && report.model->misfit)
    std::cerr << "piezotune frf: warning: " << report.model->warning << "\n";
  std::cerr << "piezotune frf: wrote " << o.out << "\n";
  return 0;
}

}  // namespace

void RegisterFrf(CLI::App& root, CommandTable& table) {
  auto o = std::make_shared<FrfCommandOptions>();
  CLI::App* c = root.add_subcommand(
      "frf",
      "Measured frequency response of a record (Welch H1, coherence, 95 % band) as FRF.json; "
      "with --model, the model's against it");
  c->add_option("--data", o->data, "Recorded CSV (t, u, y)")->required();
  c->add_option("--out", o->out, "Output FRF.json (written atomically)")->required();
  c->add_option("--band", o->band,
                "Frequency band F0:F1 [Hz] (default: the resolution to below the Nyquist "
                "frequency)");
  c->add_option("--resolution", o->resolution,
                "Frequency resolution [Hz] (default: half the band's lower edge, or the finest "
                "the record gives with 4 averages)")
      ->check(Positive());
  c->add_option("--model", o->model,
                "model.json: adds its linear part's and its simulated response and the "
                "comparison");
  c->add_option("--input-delay", o->delay,
                "The model's input delay [samples] (default: the model's fit_report, else 0)")
      ->check(CLI::Range(0, identification::kMaxInputDelay));
  AddIntersampleOption(*c, o->intersample);
  AddCsvOptions(*c, o->csv);
  table[c] = [o] { return RunFrf(*o); };
}

}  // namespace piezotune::app
