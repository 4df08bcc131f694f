// piezotune report: one self-contained HTML page with the plots a control engineer expects.
#include <iostream>

#include "command.hpp"
#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/csv.hpp"
#include "piezotune/report/report.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune::app {

namespace {

struct ReportCommandOptions {
  std::string model, gains, spec, out;
  std::vector<std::string> data;
  CsvOptions csv;
  bool quiet = false, margins = false, sensitivity = false;
  int threads = 0;
};

int RunReport(const ReportCommandOptions& o) {
  std::vector<NamedPath> inputs{{"--model", o.model}, {"--gains", o.gains}, {"--spec", o.spec}};
  for (const std::string& d : o.data) inputs.push_back({"--data", d});
  CheckOutputs(inputs, {{"--out", o.out}});
  if (o.margins && (o.gains.empty() || o.spec.empty()))
    throw InputError("--margins: needs --gains and --spec (the margins of a gain table on a spec)");
  if (o.sensitivity && (o.gains.empty() || o.spec.empty()))
    throw InputError(
        "--sensitivity: needs --gains and --spec (the sensitivity of a gain table on a spec)");
  report::ReportInputs in;
  in.model_path = o.model;
  in.model = ReadModelForCommand(o.model, "report");
  if (!o.gains.empty()) {
    in.gains_path = o.gains;
    in.gains = ReadGainTable(o.gains);
    if (const std::string note = OtherModelNote(*in.gains, o.gains, o.model); !note.empty()) {
      std::cerr << "piezotune report: note: " << note << "\n";
      in.notes.push_back(note);
    }
  }
  for (const std::string& file : o.data) in.records.push_back(ReadRecord(file, o.csv));
  report::ReportOptions options;
  options.threads = o.threads;
  options.progress = ProgressForCommand(o.quiet);
  if (!o.spec.empty()) {
    // The spec's setting: its sensor in the closed-loop runs, its step test and sweep,
    // and (with a gain table) the verify rows.
    TuningSpec spec = ReadSpecFile(o.spec);
    if (const std::string delay = ApplyModelDelay(spec, in.model, o.model); !delay.empty())
      in.notes.push_back("measurement delay " + delay);
    in.spec_path = o.spec;
    in.measurement = spec.measurement;
    options.step = spec.step_test.ToString();
    options.sweep = spec.sweep.ToString();
    if (in.gains) {
      report::VerifyOptions verify;
      verify.threads = o.threads;
      verify.margins = o.margins;
      verify.sensitivity = o.sensitivity;
      verify.progress = options.progress;
      in.verification = report::VerifyGainTable(in.model, o.model, *in.gains, spec, verify);
    }
  }
  const std::string html = report::BuildReport(in, options);
  WriteFileAtomically(o.out, html);
  if (!o.quiet)
    std::cerr << "piezotune report: wrote " << o.out << " (" << html.size() / 1024 << " KiB)\n";
  return 0;
}

}  // namespace

void RegisterReport(CLI::App& root, CommandTable& table) {
  auto options = std::make_shared<ReportCommandOptions>();
  CLI::App* c = root.add_subcommand(
      "report",
      "Write one self-contained HTML report (model, records, gain table, closed-loop plots)");
  AddModelOption(*c, options->model);
  c->add_option("--gains", options->gains, "gains.json gain table: adds the closed-loop sections");
  c->add_option("--spec", options->spec,
                "spec.json: its sensor, step test and sweep, and with --gains the verify rows");
  c->add_option("--data", options->data, "Recorded CSV (t, u, y); repeat for several records");
  c->add_flag("--margins", options->margins,
              "With --gains and --spec: a Margins section, every column's delay, gain, "
              "uncertainty and noise margins (as verify --margins)");
  c->add_flag("--sensitivity", options->sensitivity,
              "With --gains and --spec: a Sensitivity section, the Bode plots of every column's "
              "S and T over the robust set (as verify --sensitivity)");
  AddCsvOptions(*c, options->csv);
  c->add_option("--out", options->out, "Output HTML file, written atomically")->required();
  AddThreadsOption(*c, options->threads);
  AddQuietOption(*c, options->quiet);
  table[c] = [options] { return RunReport(*options); };
}

}  // namespace piezotune::app
