#pragma once
// Subcommand registry of the `piezotune` binary. Each subcommand lives in its own
// file, registers its CLI11 options and a runner returning the exit code:
// 0 success, 1 a negative verdict (verify fails, tune infeasible), 2 bad input.

#include <functional>
#include <map>
#include <string>

#include <CLI/CLI.hpp>

namespace piezotune::app {

using Runner = std::function<int()>;
using CommandTable = std::map<CLI::App*, Runner>;

void RegisterSimulate(CLI::App& root, CommandTable& table);
void RegisterGenerate(CLI::App& root, CommandTable& table);
void RegisterExport(CLI::App& root, CommandTable& table);
void RegisterReport(CLI::App& root, CommandTable& table);
void RegisterVerify(CLI::App& root, CommandTable& table);

// Shared option helpers.
// Adds --threads with its check (0: all cores).
void AddThreadsOption(CLI::App& command, int& threads);

// Validators with one-line messages ("expected a number > 0, got -1").
const CLI::Validator& Positive();
const CLI::Validator& NonNegative();

}  // namespace piezotune::app

// Issue 3: identification (identify_command.cpp, validate_command.cpp).
namespace piezotune {
struct CsvOptions;
}  // namespace piezotune
namespace piezotune::app {
void RegisterIdentify(CLI::App& root, CommandTable& table);
void RegisterValidate(CLI::App& root, CommandTable& table);
// Adds --time-col, --input-col, --output-col, --time-unit, --input-unit, --output-unit
// and --resample, forwarded to the CSV reader.
void AddCsvOptions(CLI::App& command, CsvOptions& csv);
}  // namespace piezotune::app

// Issue 4: tune (tune_command.cpp).
namespace piezotune::app {
void RegisterTune(CLI::App& root, CommandTable& table);
}  // namespace piezotune::app
