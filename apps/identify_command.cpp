// piezotune identify: the plant from recorded CSV (ARMAX, grey-box output error), with
// standard errors, correlations, identifiability and fit scores; writes model.json.
#include <iostream>
#include <optional>

#include "command.hpp"
#include "piezotune/identification/fit_report.hpp"
#include "piezotune/identification/grey_box.hpp"
#include "piezotune/identification/identify_inputs.hpp"
#include "piezotune/identification/split_check.hpp"
#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/csv.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/io/sha256.hpp"

namespace piezotune::app {

namespace {

using identification::IdentificationOptions;

struct IdentifyOptions {
  std::vector<std::string> data, validate, fixed, intersample;
  std::string structure = "joint", armax = "2,2,2,1", model_in, out;
  int creep = 0, max_delay = 0, threads = 0;
  bool split_check = false;
  CsvOptions csv;
};

// The records to fit and the held-out ones, read as --data and --validate give them.
identification::IdentifyRecords ReadRecords(const IdentifyOptions& o) {
  identification::IdentifyRecords records;
  for (const auto& [files, set] :
       {std::pair{&o.data, &records.fit}, std::pair{&o.validate, &records.held_out}})
    for (const std::string& file : *files) {
      set->push_back(ReadRecord(file, o.csv));
      records.checksums.push_back(Sha256OfFile(file));
    }
  return records;
}

int RunIdentify(const IdentifyOptions& o) {
  std::vector<NamedPath> inputs{{"--model", o.model_in}};
  for (const std::string& d : o.data) inputs.push_back({"--data", d});
  for (const std::string& v : o.validate) inputs.push_back({"--validate", v});
  CheckOutputs(inputs, {{"--out", o.out}});
  IdentificationOptions options = identification::ToIdentificationOptions(
      {o.structure, o.armax, o.fixed, o.creep, o.max_delay, o.threads});
  std::optional<SourceFile> initial;
  if (!o.model_in.empty()) {
    options.initial = ReadModelFile(o.model_in).parameters;
    initial = SourceFile{o.model_in, Sha256OfFile(o.model_in), {}, ""};
  }
  identification::IdentifyRecords records = ReadRecords(o);
  const std::vector<SourceFile> sources =
      identification::IdentifySources(records, o.intersample, initial);
  const std::vector<Record>& fit = records.fit;
  for (const Record& r : fit)
    if (r.resampled)
      std::cerr << "piezotune identify: " << r.file
                << ": resampled to a uniform grid (--resample)\n";
  const identification::IdentificationResult result =
      identification::Identify(fit, records.held_out, options);
  std::cout << identification::FormatFitReport(result);
  std::optional<identification::SplitCheck> split;
  if (o.split_check) {
    split = identification::CheckSplit(fit, options, result);
    std::cout << identification::FormatSplitCheck(*split);
  }
  if (!identification::HasModel(result)) {
    std::cerr << "piezotune identify: no model written: " << result.identifiability << "\n";
    return 1;
  }
  const std::string by = "piezotune identify --structure " + o.structure;
  ModelFile model =
      identification::ToModelFile(result, sources, identification::IdentifiedDescription(by, fit));
  if (split) {
    model.fit_report["split_check"] = identification::SplitCheckToJson(*split);
    model.warnings.insert(model.warnings.end(), split->warnings.begin(), split->warnings.end());
  }
  for (const std::string& w : model.warnings)
    std::cerr << "piezotune identify: warning: " << w << "\n";
  WriteModelFile(o.out, model);
  std::cerr << "piezotune identify: wrote " << o.out << "\n";
  return 0;
}

}  // namespace

void RegisterIdentify(CLI::App& root, CommandTable& table) {
  auto o = std::make_shared<IdentifyOptions>();
  CLI::App* c = root.add_subcommand(
      "identify",
      "Identify the plant (a, b, dp, A, B, C, creep) from recorded CSV; writes model.json");
  c->add_option("--data", o->data, "Recorded CSV to fit (t, u, y); repeat for several records")
      ->required();
  c->add_option("--validate", o->validate, "Held-out CSV, scored but not fitted; repeatable");
  c->add_option("--structure", o->structure,
                "armax | dynamics (a, b, dp) | hysteresis (dp, A, B, C, creep) | joint (all)")
      ->capture_default_str();
  c->add_option("--fix", o->fixed,
                "Parameters held at their initial values: a,b,dp,A,B,C,tau1,k1,...,offset,h0")
      ->delimiter(',');
  c->add_option("--armax", o->armax, "ARMAX orders na,nb,nc,nk (structure armax)")
      ->capture_default_str();
  c->add_option("--model", o->model_in, "Initial model.json: start values and held parameters");
  AddHiddenAlias(*c, "--model-in", o->model_in);  // the name before 0.2
  c->add_option("--creep", o->creep, "Creep elements to fit without --model")
      ->check(CLI::Range(0, kMaxCreepElements));
  c->add_option("--max-delay", o->max_delay, "Try input delays 0..N samples")
      ->check(CLI::Range(0, identification::kMaxInputDelay));
  c->add_option("--out", o->out, "Output model.json (written atomically)")->required();
  AddThreadsOption(*c, o->threads);
  c->add_flag("--split-check", o->split_check,
              "Refit on the first and the second half of every record and warn about each "
              "parameter that moves "
              "more than its interval allows (fit_report.split_check)");
  AddIntersampleOption(*c, o->intersample);
  AddCsvOptions(*c, o->csv);
  table[c] = [o] { return RunIdentify(*o); };
}

}  // namespace piezotune::app
