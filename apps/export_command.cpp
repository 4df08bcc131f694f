// piezotune export: a gain table in the format a real-time target loads.
#include <filesystem>
#include <iostream>
#include <optional>

#include "command.hpp"
#include "piezotune/error.hpp"
#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/export.hpp"
#include "piezotune/io/export_c.hpp"
#include "piezotune/io/export_ss.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/io/sha256.hpp"
#include "piezotune/model/constraint.hpp"

namespace piezotune::app {

namespace {

struct ExportOptions {
  std::string gains, format, column, out, model, prefix = "piezotune";
};

// --format c: the controller as FILE.c and FILE.h beside it (docs/target.md), both put in
// place only when both are written.
int ExportControllerCode(const ExportOptions& o, const GainTable& table) {
  if (o.model.empty())
    throw InputError("--format c: --model is required (the controller's nominal model)");
  const std::filesystem::path source(o.out);
  if (source.extension() != ".c")
    throw InputError("--out: '" + o.out + "': --format c writes FILE.c (and FILE.h)");
  const std::filesystem::path header = std::filesystem::path(source).replace_extension(".h");
  CheckOutputs({{"--gains", o.gains}, {"--model", o.model}},
               {{"--out", o.out}, {"--out (header)", header.string()}});
  const ModelFile model = ReadModelForCommand(o.model, "export");
  const ControllerCode code = ExportController(table, model.parameters, o.prefix,
                                               header.filename().string(), o.gains, o.model);
  AtomicFile header_file(header), source_file(source);
  header_file.Write(code.header);
  source_file.Write(code.source);
  header_file.Commit();
  source_file.Commit();
  std::cerr << "piezotune export: wrote " << source.string() << " and " << header.string()
            << " (prefix " << o.prefix << ", " << table.columns.size() << " column"
            << (table.columns.size() == 1 ? "" : "s") << ")\n";
  return 0;
}

// Text to --out, written atomically, or to stdout; `what` says what was written.
void WriteOutput(const ExportOptions& o, const std::string& text, const std::string& what) {
  if (o.out.empty()) {
    std::cout << text;
    return;
  }
  WriteFileAtomically(o.out, text);
  std::cerr << "piezotune export: wrote " << o.out << " (" << what << ")\n";
}

// --format ss-matlab | ss-python: the model's linear part at the table's Ts, which every
// column shares, so there is no column to choose.
int ExportModel(const ExportOptions& o, StateSpaceFormat format) {
  if (o.model.empty())
    throw InputError("--format " + o.format + ": --model is required (the model to export)");
  if (!o.column.empty())
    throw InputError("--column: --format " + o.format +
                     " exports the model at the table's Ts, which every column shares; drop "
                     "--column");
  CheckOutputs({{"--gains", o.gains}, {"--model", o.model}}, {{"--out", o.out}});
  const GainTable table = ReadGainTable(o.gains);
  const ModelFile model = ReadModelForCommand(o.model, "export");
  const std::string text =
      ExportStateSpace(model, table, format, {o.model, Sha256OfFile(o.model), o.gains});
  WriteOutput(o, text, o.format + ", Ts = " + FormatNumber(table.sample_time) + " s");
  return 0;
}

int RunExport(const ExportOptions& o) {
  const std::optional<StateSpaceFormat> model_format = FindStateSpaceFormat(o.format);
  if (o.prefix != "piezotune" && o.format != "c")
    throw InputError("--prefix is an option of --format c");
  if (model_format) return ExportModel(o, *model_format);
  if (o.format == "c") {
    if (o.out.empty()) throw InputError("--format c: --out DIR/FILE.c is required");
  } else if (!o.model.empty()) {
    throw InputError("--model is an option of --format c, ss-matlab and ss-python");
  }
  CheckOutputs({{"--gains", o.gains}}, {{"--out", o.out}});
  GainTable table = ReadGainTable(o.gains);
  if (!o.column.empty()) {
    const GainColumn chosen = table.column(o.column);
    table.columns = {chosen};
  }
  if (!table.complete)
    std::cerr << "piezotune export: warning: " << o.gains
              << " is marked incomplete (an interrupted tune); exporting it as it is\n";
  if (o.format == "c") return ExportControllerCode(o, table);
  WriteOutput(o, ExportGainTable(table, ParseExportFormat(o.format), o.gains),
              o.format + ", " + std::to_string(table.columns.size()) + " column" +
                  (table.columns.size() == 1 ? "" : "s"));
  return 0;
}

}  // namespace

void RegisterExport(CLI::App& root, CommandTable& table) {
  auto options = std::make_shared<ExportOptions>();
  CLI::App* c = root.add_subcommand(
      "export",
      "Export a gain table as the controller in C, JSON, a C99/C++ gains header, a MATLAB/Octave "
      "script or CSV, or the model's linear part as MATLAB/Octave or python-control ss");
  AddGainsOption(*c, options->gains);
  c->add_option(
       "--format", options->format,
       "c (the controller: FILE.c and FILE.h, needs --model) | json | c-header (the gains only; "
       "deprecated, use c) | matlab | csv | ss-matlab, ss-python (the model's linear part, "
       "continuous and at the table's Ts; need --model)")
      ->required()
      ->check(CLI::IsMember({"c", "json", "c-header", "matlab", "csv", "ss-matlab", "ss-python"}));
  c->add_option("--model", options->model,
                "--format c: model.json, the controller's nominal model; --format ss-matlab, "
                "ss-python: the model to export");
  c->add_option("--prefix", options->prefix,
                "--format c: the C identifier every exported name starts with (default piezotune)");
  c->add_option("--column", options->column, "Export only this column (name or 0-based index)");
  c->add_option("--out", options->out,
                "Output file, written atomically (default: stdout); --format c: DIR/FILE.c, FILE.h "
                "beside it");
  table[c] = [options] { return RunExport(*options); };
}

}  // namespace piezotune::app
