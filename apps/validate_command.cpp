// piezotune validate: scores a model on a recorded CSV (free-run simulation and one-step
// prediction: fit %, RMSE, max error; for a broadband record the frequency response too)
// and prints the scores as JSON, with the sensor offset
// fitted on the record first (as identify scores its held-out records) unless --refit none.
#include <iostream>
#include <optional>

#include "command.hpp"
#include "piezotune/error.hpp"
#include "piezotune/identification/fit_report.hpp"
#include "piezotune/identification/frf.hpp"
#include "piezotune/identification/grey_box.hpp"
#include "piezotune/io/csv.hpp"
#include "piezotune/io/model_file.hpp"

namespace piezotune::app {

namespace {

struct ValidateOptions {
  std::string model, data;
  std::vector<std::string> refit{"offset"}, intersample;
  std::optional<int> delay;
  CsvOptions csv;
};

int RunValidate(const ValidateOptions& o) {
  const ModelFile model = ReadModelForCommand(o.model, "validate");
  identification::ValidationOptions options;
  options.refit_offset = false;    // as --refit says
  std::vector<std::string> refit;  // as fitted: offset, h0 or none of them
  for (const std::string& name : o.refit) {
    if (name == "none" && o.refit.size() > 1)
      throw InputError("--refit: none fits nothing; give it alone, not with offset or h0");
    if (name == "none") continue;
    if (name == "offset")
      options.refit_offset = true;
    else if (name == "h0")
      options.refit_h0 = true;
    else
      throw InputError("--refit: unknown quantity '" + name + "' (expected offset, h0 or none)");
    refit.push_back(name);
  }
  options.delay = identification::ModelInputDelay(model, o.model);
  if (o.delay) options.delay = *o.delay;
  Record record = ReadRecord(o.data, o.csv);
  ApplyIntersample(o.intersample, {&record}, "--intersample");
  const identification::RecordFit fit =
      identification::ValidateRecord(model.parameters, record, options);
  nlohmann::json out = identification::RecordFitToJson(fit);
  out.erase("role");
  out["model"] = o.model;
  out["refit"] = refit;
  if (const auto frf = identification::BroadbandFrf(record, model.parameters, options.delay)) {
    out["frequency_response"] = identification::FrfCheckToJson(*frf->model);
    if (frf->model->misfit)
      std::cerr << "piezotune validate: warning: " << frf->model->warning << "\n";
  }
  std::cout << out.dump(2) << "\n";
  return 0;
}

}  // namespace

void RegisterValidate(CLI::App& root, CommandTable& table) {
  auto o = std::make_shared<ValidateOptions>();
  CLI::App* c = root.add_subcommand(
      "validate",
      "Score a model on recorded CSV: fit %, RMSE, max error (free-run and one-step), as JSON");
  AddModelOption(*c, o->model);
  c->add_option("--data", o->data, "Recorded CSV (t, u, y)")->required();
  c->add_option("--refit", o->refit,
                "Fit these record quantities first, the plant held: offset (the sensor's), h0, "
                "or none (then both 0)")
      ->delimiter(',')
      ->capture_default_str();
  c->add_option("--input-delay", o->delay,
                "Input delay [samples] (default: the model's fit_report, else 0)")
      ->check(CLI::Range(0, identification::kMaxInputDelay));
  AddHiddenAlias(*c, "--delay", o->delay)
      ->check(CLI::Range(0, identification::kMaxInputDelay));  // before 0.2
  AddIntersampleOption(*c, o->intersample);
  AddCsvOptions(*c, o->csv);
  table[c] = [o] { return RunValidate(*o); };
}

}  // namespace piezotune::app
