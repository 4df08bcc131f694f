// What `piezotune tune` prints and writes once the search has ended.
#include "tune_outcome.hpp"

#include <filesystem>
#include <iostream>

#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/sha256.hpp"
#include "piezotune/tuning/gain_table_export.hpp"
#include "piezotune/tuning/tune_summary.hpp"

namespace piezotune::app {

std::string PartialPath(const std::string& out) {
  const std::filesystem::path p(out);
  return (p.parent_path() / (p.stem().string() + ".partial" + p.extension().string())).string();
}

void PrintRefusal(const std::string& spec_path, const TuningSpec& spec, const TuneResult& result) {
  std::cout << "infeasible: " << spec_path
            << " asks for references that no controller can track under U = "
            << spec.saturation.text() << " V on these plants (\"infeasible\": \"error\"):\n";
  PrintInfeasiblePlants(std::cout, spec, result);
  std::cout << "no gain table written (set \"infeasible\": \"exclude\" to tune over the feasible "
               "part)\n";
}

void PrintColumnWithoutGains(const TuningSpec& spec, const ColumnOutcome& c, bool interrupted) {
  std::cout << "\n" << ColumnWithoutGainsText(spec, c, interrupted) << "\n";
}

void WriteTable(const std::string& model_path, const std::string& out, const TuningSpec& spec,
                const TuneResult& result, bool interrupted) {
  const GainTable table = MakeGainTable(spec, model_path, Sha256OfFile(model_path), result);
  const std::string written = interrupted ? PartialPath(out) : out;
  WriteGainTable(written, table);
  std::cout << "\ngain table: " << written
            << (table.complete
                    ? ""
                    : " (\"complete\": false: interrupted; " + out + " is left as it was)");
  if (table.columns.size() < spec.columns.size())
    std::cout << ", " << table.columns.size() << " of " << spec.columns.size() << " columns";
  std::cout << "\n";
}

}  // namespace piezotune::app
