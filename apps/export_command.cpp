// piezotune export: a gain table in the format a real-time target loads.
#include <iostream>

#include "command.hpp"
#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/export.hpp"
#include "piezotune/io/gain_table.hpp"

namespace piezotune::app {

namespace {

struct ExportOptions {
  std::string gains, format, column, out;
};

int RunExport(const ExportOptions& o) {
  CheckOutputs({{"--gains", o.gains}}, {{"--out", o.out}});
  GainTable table = ReadGainTable(o.gains);
  if (!o.column.empty()) {
    const GainColumn chosen = table.column(o.column);
    table.columns = {chosen};
  }
  if (!table.complete)
    std::cerr << "piezotune export: warning: " << o.gains
              << " is marked incomplete (an interrupted tune); exporting it as it is\n";
  const std::string text = ExportGainTable(table, ParseExportFormat(o.format), o.gains);
  if (o.out.empty()) {
    std::cout << text;
  } else {
    WriteFileAtomically(o.out, text);
    std::cerr << "piezotune export: wrote " << o.out << " (" << o.format << ", "
              << table.columns.size() << " column" << (table.columns.size() == 1 ? "" : "s") << ")\n";
  }
  return 0;
}

}  // namespace

void RegisterExport(CLI::App& root, CommandTable& table) {
  auto options = std::make_shared<ExportOptions>();
  CLI::App* c = root.add_subcommand(
      "export", "Export a gain table as JSON, a C99/C++ header, a MATLAB/Octave script or CSV");
  AddGainsOption(*c, options->gains);
  c->add_option("--format", options->format, "json | c-header | matlab | csv")
      ->required()
      ->check(CLI::IsMember({"json", "c-header", "matlab", "csv"}));
  c->add_option("--column", options->column, "Export only this column (name or 0-based index)");
  c->add_option("--out", options->out, "Output file, written atomically (default: stdout)");
  table[c] = [options] { return RunExport(*options); };
}

}  // namespace piezotune::app
