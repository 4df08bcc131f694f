#pragma once
// The gain table of a tuning run (gains.json, docs/design.md "Files"): the winning variant,
// one column per spec reference with its gains and assessed metrics, the settings that
// reproduce it (the spec itself, the budget used, every variant searched) and the seed.
// Columns without feasible gains (only possible in an interrupted run; a complete run
// with one is infeasible and writes nothing) are left out and listed in
// settings.columns_without_feasible_gains; "complete" is the run's.

#include <optional>
#include <string>

#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune {

// A column's metrics.tuning.search (the agreement of a batched search's starts) and back,
// the counts recomputed from its costs (AgreementOfStarts); nullopt when the column has
// none (a table of another search, or an older one).
nlohmann::json AgreementToJson(const SearchAgreement& agreement);
std::optional<SearchAgreement> AgreementOf(const GainColumn& column);

GainTable MakeGainTable(const TuningSpec& spec, const std::string& model_file,
                        const std::string& model_sha256, const TuneResult& result);

}  // namespace piezotune
