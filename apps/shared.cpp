// Option groups every command registers the same way: number checks, --threads and the
// record reader's column and unit options.
#include <cmath>
#include <iostream>
#include <string>

#include "command.hpp"
#include "piezotune/io/csv.hpp"
#include "piezotune/io/sha256.hpp"
#include "piezotune/sim/parallel.hpp"

namespace piezotune::app {

namespace {
CLI::Validator NumberValidator(const char* condition, bool (*ok)(double)) {
  return CLI::Validator(
      [condition, ok](std::string& text) -> std::string {
        double value = 0.0;
        if (!CLI::detail::lexical_cast(text, value) || !std::isfinite(value) || !ok(value))
          return std::string("expected a number ") + condition + ", got " + text;
        return {};
      },
      std::string("NUMBER ") + condition);
}
}  // namespace

const CLI::Validator& Positive() {
  static const CLI::Validator v = NumberValidator("> 0", [](double x) { return x > 0.0; });
  return v;
}
const CLI::Validator& NonNegative() {
  static const CLI::Validator v = NumberValidator(">= 0", [](double x) { return x >= 0.0; });
  return v;
}

void AddThreadsOption(CLI::App& command, int& threads) {
  command
      .add_option("--threads", threads,
                  "Worker threads (0: all cores); results do not depend on it")
      ->check(CLI::Range(0, kMaxThreads));
}

void AddCsvOptions(CLI::App& c, CsvOptions& csv) {
  c.add_option("--time-col", csv.time_column,
               "Time column name (default: found by name: t, time, ...)");
  c.add_option("--input-col", csv.input_column, "Input column name (default: u, voltage, ...)");
  c.add_option(
      "--output-col", csv.output_column,
      "Output (or reference) column name (default: y, displacement, ...; xd, reference, ...)");
  c.add_option("--time-unit", csv.time_unit,
               "Time unit: s, ms, us, ns (needed when the header has none, as in t_ms)");
  c.add_option("--input-unit", csv.input_unit,
               "Input unit: V, mV, kV (needed when the header has none, as in u_V)");
  c.add_option("--output-unit", csv.output_unit,
               "Output unit: m, mm, um, nm (needed when the header has none, as in y_um)");
  c.add_flag("--resample", csv.resample,
             "Resample a non-uniformly sampled record to a uniform grid");
}

void AddIntersampleOption(CLI::App& c, std::vector<std::string>& values) {
  c.add_option(
       "--intersample", values,
       "The input between samples, per record in order (--data, then --validate) or one for all: "
       "zoh (held, as from a DAC) | foh (linear, as from a function generator or analog chain)")
      ->delimiter(',');
}

ProgressOptions LongRunProgress(std::int64_t samples, bool quiet) {
  return ProgressForCommand(/*quiet=*/quiet || samples < kLongRunSamples);
}

void AddModelOption(CLI::App& command, std::string& path) {
  command.add_option("--model", path, "model.json (SI units)")->required();
}

void AddGainsOption(CLI::App& command, std::string& path, const std::string& help) {
  command.add_option("--gains", path, help)->required();
}

void AddSpecOption(CLI::App& command, std::string& path, const std::string& help) {
  command.add_option("--spec", path, help)->required();
}

void AddQuietOption(CLI::App& command, bool& quiet) {
  command.add_flag("--quiet", quiet, "No progress on stderr");
}

ModelFile ReadModelForCommand(const std::string& path, const std::string& command) {
  ModelFile model = ReadModelFile(path);
  for (const std::string& w : model.warnings)
    std::cerr << "piezotune " << command << ": warning: " << path << ": " << w << "\n";
  return model;
}

std::string OtherModelNote(const GainTable& table, const std::string& gains_path,
                           const std::string& model_path) {
  if (table.model_sha256.empty()) return "";
  return piezotune::OtherModelNote(table, gains_path, model_path, Sha256OfFile(model_path));
}

}  // namespace piezotune::app
