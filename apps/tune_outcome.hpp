#pragma once
// What `piezotune tune` prints and writes once the search has ended (tune_command.cpp).
#include <string>

#include "piezotune/tuning/spec_file.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune::app {

// Where an interrupted tune writes what it has: gains.json -> gains.partial.json.
std::string PartialPath(const std::string& out);

// The refusal of a spec whose references no controller can track under U on some plants
// ("infeasible": "error"), with those plants.
void PrintRefusal(const std::string& spec_path, const TuningSpec& spec, const TuneResult& result);

// Why a column has no gains (ColumnWithoutGainsText), as its own paragraph.
void PrintColumnWithoutGains(const TuningSpec& spec, const ColumnOutcome& c, bool interrupted);

// Writes the gain table to `out`, or beside it as NAME.partial.json when interrupted, and
// says where.
void WriteTable(const std::string& model_path, const std::string& out, const TuningSpec& spec,
                const TuneResult& result, bool interrupted);

}  // namespace piezotune::app
