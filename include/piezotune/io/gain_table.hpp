#pragma once
// gains.json, the gain table (docs/design.md, "Files"): schema id and version; the model's
// file and checksum; Ts, U, the variant and discretisation; one column per reference
// with its gains and the metrics achieved; the settings and seed that reproduce it;
// the toolkit's version; and "complete" (false for an interrupted tune).
// Version 2 adds a per-column "variant" (overrides the table's for that column), the
// variant fields delay_compensation and compensated_delay, and a per-column
// "feasibility" object (the feasibility bound and the plants a tune excluded). Version 1
// tables still read: their columns use the table's variant, with no delay compensation.
// A sine column with the internal model of the period has "harmonics": H in its own variant
// and "harmonic_gain" and H "harmonic_phase" in its gains (docs/design.md, "The internal
// model of the period"); both are written only when the term is on, so a reader that
// predates them refuses such a table by its unknown key instead of running it without the
// term.
//
//   {"schema": "piezotune.gains", "version": 2, "complete": true,
//    "model": {"file": "...", "sha256": "..."},
//    "sample_time": 2e-4, "saturation": 10 (or [u_min, u_max], e.g. [0, 150]),
//    "variant": {"control_law": "paper", "nominal_term": "none",
//                "hysteresis_feedforward": false, "observer_model": "paper",
//                "discretization": "euler", "substeps": 20,
//                "delay_compensation": "none", "compensated_delay": 0},
//    "columns": [{"name": "1Hz", "reference": "sine:amplitude=5e-05,frequency=1",
//                 "gains": {"beta": .., "alpha": .., "lambda1": .., "lambda2": ..,
//                           "gamma": .., "theta_max": null},
//                 "variant": {...},                     optional, this column's own
//                 "metrics": {...}, "feasibility": {...}}],
//    "settings": {...}, "seed": 1, "toolkit_version": "0.1.0"}

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "piezotune/control/gain_set.hpp"
#include "piezotune/model/plant_parameters.hpp"
#include "piezotune/sim/signal.hpp"

namespace piezotune {

inline constexpr const char* kGainTableSchema = "piezotune.gains";
inline constexpr int kGainTableSchemaVersion = 2;

struct GainColumn {
  std::string name;
  Signal reference;  // xd(t) the column was tuned for
  GainSet gains;
  std::optional<Variant> variant;  // this column's own variant; unset: the table's
  nlohmann::json metrics;          // what these gains achieved (object; may be null)
  nlohmann::json feasibility;      // bound, worst plant and excluded plants (may be null)
  nlohmann::json margins;          // delay, gain, uncertainty and noise margins (may be null)
};

// A column's JSON keys are these fields' names (gain_table.cpp reads and writes it from here).
template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, GainColumn>&&...) void VisitFields(F&& f, P&... p) {
  f("name", p.name...);
  f("reference", p.reference...);
  f("gains", p.gains...);
  f("variant", p.variant...);
  f("metrics", p.metrics...);
  f("feasibility", p.feasibility...);
  f("margins", p.margins...);
}

struct GainTable {
  std::string model_file, model_sha256;
  double sample_time = 2e-4;       // Ts [s]
  VoltageRange saturation = 10.0;  // the amplifier range [V]: U (+-U) or [u_min, u_max]
  Variant variant;
  std::vector<GainColumn> columns;
  nlohmann::json settings;  // what reproduces the table (spec, budget, ...)
  std::uint64_t seed = 0;
  bool complete = true;
  std::string toolkit_version;
  std::string description;  // free text kept from the file ("" when absent)

  // Selects a column by name, or by 0-based index given as digits; throws InputError.
  const GainColumn& column(const std::string& name_or_index) const;
  // The variant a column runs with: its own, else the table's.
  const Variant& variant_of(const GainColumn& column) const {
    return column.variant ? *column.variant : variant;
  }
};

// Reads and validates; throws InputError naming the file and JSON path.
GainTable ReadGainTable(const std::filesystem::path& path);
// The same from a parsed document; `file` names it in messages.
GainTable GainTableFromJson(const nlohmann::json& doc, const std::string& file);
// Refuses any non-finite gain (InputError); theta_max = inf is written as null.
nlohmann::json GainTableToJson(const GainTable& table);
void WriteGainTable(const std::filesystem::path& path, const GainTable& table);

nlohmann::json VariantToJson(const Variant& variant);
Variant VariantFromJson(const class JsonView& view);
// `base` (variant JSON) with the fields of the object `patch` merged over it (RFC 7386),
// read as a variant; errors name `file` and `patch`'s path. Spec variant_candidates and
// `simulate --variant` are read this way.
Variant PatchedVariant(const nlohmann::json& base, const class JsonView& patch);
nlohmann::json GainSetToJson(const GainSet& gains);
GainSet GainSetFromJson(const class JsonView& view);

}  // namespace piezotune

#include "piezotune/sim/scenario.hpp"

namespace piezotune {

// A closed-loop scenario for one column: the model is both the simulated plant and
// the controller's model, with the table's Ts, U (overriding the model's), variant and
// the column's gains and reference; the duration is DefaultDuration(reference).
Scenario ScenarioForColumn(const PlantParameters& model, const GainTable& table,
                           const GainColumn& column);

// The note that `table` (named gains_name) was made for another model than model_name,
// whose checksum is model_sha256; "" when the checksums agree or either is unknown.
std::string OtherModelNote(const GainTable& table, const std::string& gains_name,
                           const std::string& model_name, const std::string& model_sha256);

}  // namespace piezotune
