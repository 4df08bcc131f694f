#pragma once
// Subcommand registry of the `piezotune` binary. Each subcommand lives in its own
// file, registers its CLI11 options and a runner returning the exit code:
// 0 success, 1 a negative verdict (verify fails, tune infeasible), 2 bad input.

#include <CLI/CLI.hpp>
#include <functional>
#include <map>
#include <string>

#include "piezotune/error.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/io/progress.hpp"

namespace piezotune {
struct CsvOptions;
}  // namespace piezotune

namespace piezotune::app {

using Runner = std::function<int()>;
using CommandTable = std::map<CLI::App*, Runner>;

void RegisterIdentify(CLI::App& root, CommandTable& table);
void RegisterValidate(CLI::App& root, CommandTable& table);
void RegisterGenerate(CLI::App& root, CommandTable& table);
void RegisterTune(CLI::App& root, CommandTable& table);
void RegisterSpec(CLI::App& root, CommandTable& table);
void RegisterVerify(CLI::App& root, CommandTable& table);
void RegisterSimulate(CLI::App& root, CommandTable& table);
void RegisterExport(CLI::App& root, CommandTable& table);
void RegisterReport(CLI::App& root, CommandTable& table);
void RegisterFrf(CLI::App& root, CommandTable& table);

// Shared option groups (shared.cpp), registered the same way by every command.
// Adds --threads with its check (0: all cores).
void AddThreadsOption(CLI::App& command, int& threads);

// Adds --time-col, --input-col, --output-col, --time-unit, --input-unit, --output-unit
// and --resample, forwarded to the CSV reader: identify, validate, report --data and
// simulate --reference csv: (whose time and output options name the reference's columns).
void AddCsvOptions(CLI::App& command, CsvOptions& csv);

// --intersample zoh|foh: one value for every record, or one per record in the order given
// (--data, then --validate); see ApplyIntersample (csv.hpp).
void AddIntersampleOption(CLI::App& command, std::vector<std::string>& values);

// Reads model.json and repeats its warnings on stderr ("piezotune tune: warning: m.json:
// a and b were not identified ..."): what identify could not vouch for is said wherever
// the model is used.
ModelFile ReadModelForCommand(const std::string& path, const std::string& command);

// "g.json was made for another model (m0.json, another checksum); used with m.json as
// given", or "" when the table names no model or this one.
std::string OtherModelNote(const GainTable& table, const std::string& gains_path,
                           const std::string& model_path);

// Progress for a single run of `samples`: shown (ProgressMode::kAuto) from
// kLongRunSamples on, silent below, where the run takes under a second or so, and
// silent with --quiet.
inline constexpr std::int64_t kLongRunSamples = 5'000'000;
ProgressOptions LongRunProgress(std::int64_t samples, bool quiet);

// Adds the required --model (model.json, SI units), --gains and --spec inputs.
void AddModelOption(CLI::App& command, std::string& path);
void AddGainsOption(CLI::App& command, std::string& path,
                    const std::string& help = "gains.json gain table");
void AddSpecOption(CLI::App& command, std::string& path,
                   const std::string& help = "spec.json tuning specification");

// Adds --quiet: no progress on stderr (tune, verify, report, simulate, generate).
void AddQuietOption(CLI::App& command, bool& quiet);

// An option's former name, kept for one version and hidden from --help.
template <typename T>
CLI::Option* AddHiddenAlias(CLI::App& command, const std::string& old_name, T& variable) {
  return command.add_option(old_name, variable, "Former name")->group("");
}

// The message of a bad input, each library field a flag sets named by that flag
// (field_flags.cpp): "--max-delay 9: expected 0 <= max_delay <= 8".
std::string FlagMessage(const InputError& error);

// Validators with one-line messages ("expected a number > 0, got -1").
const CLI::Validator& Positive();
const CLI::Validator& NonNegative();

}  // namespace piezotune::app
