#include "piezotune/io/gain_table.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string_view>
#include <type_traits>
#include <vector>

#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/sim/measurement.hpp"

namespace piezotune {

namespace {

template <typename F>
auto Translate(const JsonView& view, F&& parse) {
  try {
    return parse();
  } catch (const std::invalid_argument& e) {
    view.Fail(e.what());
  }
}

}  // namespace

namespace {

// A variant's JSON, field by field from its VisitFields list: its keys are its fields'
// names, its enums their names (ToString, Parse*).
template <typename T>
void WriteVariantField(nlohmann::json& out, const char* key, const T& v) {
  out[key] = v;
}
template <typename E>
requires std::is_enum_v<E>
void WriteVariantField(nlohmann::json& out, const char* key, const E& v) { out[key] = ToString(v); }

using piezotune::ReadValue;
void ReadValue(const JsonView& f, ControlLawForm& v) {
  v = Translate(f, [&] { return ParseControlLawForm(f.string()); });
}
void ReadValue(const JsonView& f, NominalTerm& v) {
  v = Translate(f, [&] { return ParseNominalTerm(f.string()); });
}
void ReadValue(const JsonView& f, ObserverModel& v) {
  v = Translate(f, [&] { return ParseObserverModel(f.string()); });
}
void ReadValue(const JsonView& f, ObserverDiscretization& v) {
  v = Translate(f, [&] { return ParseObserverDiscretization(f.string()); });
}
void ReadValue(const JsonView& f, DelayCompensation& v) {
  v = Translate(f, [&] { return ParseDelayCompensation(f.string()); });
}

}  // namespace

// Fields new to the format, written only when they differ from their default, so that a
// table that does not use them reads in an older piezotune.
constexpr const char* kWrittenWhenSet[] = {"harmonics"};

nlohmann::json VariantToJson(const Variant& v) {
  nlohmann::json out = nlohmann::json::object();
  const Variant defaults;
  VisitFields(
      [&](const char* key, const auto& field, const auto& default_value) {
        const bool when_set =
            std::any_of(std::begin(kWrittenWhenSet), std::end(kWrittenWhenSet),
                        [&](const char* k) { return std::string_view(k) == key; });
        if (!when_set || field != default_value) WriteVariantField(out, key, field);
      },
      v, defaults);
  return out;
}

Variant VariantFromJson(const JsonView& view) {
  view.require_object();
  Variant v;
  CheckUnknownKeys(view, FieldNames<Variant>());
  VisitFields(
      [&](const char* key, auto& field) {
        if (auto f = view.find(key)) ReadValue(*f, field);
      },
      v);
  // The implicit form takes one sub-step (Variant::Validate), and that is its default.
  if (v.discretization == ObserverDiscretization::kImplicit && !view.has("substeps"))
    v.substeps = 1;
  ValidateAt(view, [&] { v.Validate(); });
  return v;
}

Variant PatchedVariant(const nlohmann::json& base, const JsonView& patch) {
  patch.require_object();
  nlohmann::json merged = base;
  merged.merge_patch(patch.value());
  return VariantFromJson(JsonView(merged, patch.file(), patch.path()));
}

namespace {

// The gains' JSON, field by field from GainSet's VisitFields list. theta_max is written as
// null when infinite (no bound) and may be absent; the internal model's fields are written
// only when it is on, and are absent otherwise.
bool OptionalGainKey(std::string_view key) {
  return key == "theta_max" || key == "harmonic_gain" || key == "harmonic_phase";
}
bool HarmonicKey(std::string_view key) { return key == "harmonic_gain" || key == "harmonic_phase"; }

}  // namespace

nlohmann::json GainSetToJson(const GainSet& g) {
  nlohmann::json out = nlohmann::json::object();
  VisitFields(
      [&](const char* key, const auto& field) {
        if (HarmonicKey(key) && g.harmonic_phase.empty()) return;
        if constexpr (std::is_same_v<std::decay_t<decltype(field)>, double>)
          out[key] =
              std::string_view(key) == "theta_max" ? NumberOrNull(field) : nlohmann::json(field);
        else
          out[key] = field;
      },
      g);
  return out;
}

// The shape here, the rules in GainSet::Validate (reported at their JSON path).
GainSet GainSetFromJson(const JsonView& view) {
  GainSet g;
  CheckUnknownKeys(view, FieldNames<GainSet>());
  VisitFields(
      [&](const char* key, auto& field) {
        if (auto f = OptionalGainKey(key) ? view.find(key) : std::optional<JsonView>(view.at(key)))
          ReadValue(*f, field);
      },
      g);
  ValidateAt(view, [&] { g.Validate(); });
  return g;
}

namespace {

// A column's fields in its JSON, by type: the name as text, the reference as its signal
// text, the gains and a variant as their objects; metrics, feasibility and margins as they
// are, each absent when null, as a variant is when unset. name, reference and gains are required.
void ReadColumnField(const JsonView& c, const char* key, std::string& name) {
  name = c.string(key);
}
void ReadColumnField(const JsonView& c, const char* key, Signal& reference) {
  const JsonView ref = c.at(key);
  reference = Translate(ref, [&] { return ParseSignal(ref.string(), "reference"); });
}
void ReadColumnField(const JsonView& c, const char* key, GainSet& gains) {
  gains = GainSetFromJson(c.at(key));
}
void ReadColumnField(const JsonView& c, const char* key, std::optional<Variant>& variant) {
  if (auto v = c.find(key)) variant = VariantFromJson(*v);
}
void ReadColumnField(const JsonView& c, const char* key, nlohmann::json& value) {
  if (c.has(key)) value = c.value().at(key);
}

void WriteColumnField(nlohmann::json& out, const char* key, const std::string& name) {
  out[key] = name;
}
void WriteColumnField(nlohmann::json& out, const char* key, const Signal& reference) {
  out[key] = reference.ToString();
}
void WriteColumnField(nlohmann::json& out, const char* key, const GainSet& gains) {
  out[key] = GainSetToJson(gains);
}
void WriteColumnField(nlohmann::json& out, const char* key, const std::optional<Variant>& variant) {
  if (variant) out[key] = VariantToJson(*variant);
}
void WriteColumnField(nlohmann::json& out, const char* key, const nlohmann::json& value) {
  if (!value.is_null()) out[key] = value;
}

}  // namespace

const GainColumn& GainTable::column(const std::string& key) const {
  for (const auto& c : columns)
    if (c.name == key) return c;
  if (!key.empty() && key.size() < 6 && key.find_first_not_of("0123456789") == std::string::npos) {
    const auto index = std::stoul(key);
    if (index < columns.size()) return columns[index];
  }
  std::string names;
  for (const auto& c : columns) names += (names.empty() ? "" : ", ") + c.name;
  throw InputError("gain table has no column '" + key + "' (columns: " + names + ")");
}

GainTable ReadGainTable(const std::filesystem::path& path) {
  return GainTableFromJson(ParseJsonFile(path), path.string());
}

GainTable GainTableFromJson(const nlohmann::json& doc, const std::string& file) {
  const JsonView root(doc, file);
  RequireSchema(root, kGainTableSchema, kGainTableSchemaVersion);
  // A typo in an optional field must not pass as its default (docs/formats.md lists them).
  CheckUnknownKeys(root,
                   {"schema", "version", "complete", "description", "units", "model", "sample_time",
                    "saturation", "variant", "columns", "settings", "seed", "toolkit_version"});
  GainTable table;
  if (auto model = root.find("model")) {
    CheckUnknownKeys(*model, {"file", "sha256"});
    table.model_file = model->string_or("file", "");
    table.model_sha256 = model->string_or("sha256", "");
  }
  table.sample_time = root.positive("sample_time");
  table.saturation = root.at("saturation").voltage_range();
  table.variant = VariantFromJson(root.at("variant"));
  const auto columns = root.at("columns").elements();
  if (columns.empty()) root.at("columns").Fail("expected at least one column");
  const std::int64_t version = root.at("version").integer();
  for (const JsonView& c : columns) {
    GainColumn column;
    CheckUnknownKeys(c, FieldNames<GainColumn>());
    // Version 2 added a column's own variant and feasibility: a version-1 table with them
    // is a file edited by hand or written by something else, not one piezotune wrote.
    for (const char* v2 : {"variant", "feasibility"})
      if (version < 2 && c.has(v2))
        c.at(v2).Fail("a version-1 gain table has no per-column " + std::string(v2) +
                      " (version 2 added it: set \"version\": 2)");
    VisitFields([&](const char* key, auto& field) { ReadColumnField(c, key, field); }, column);
    // verify, export and --column find a column by its name: it must name one column.
    if (column.name.empty()) c.at("name").Fail("expected a non-empty column name");
    for (const GainColumn& before : table.columns)
      if (before.name == column.name)
        c.at("name").Fail("column name '" + column.name + "' is used twice");
    const int harmonics = (column.variant ? *column.variant : table.variant).harmonics;
    if (static_cast<int>(column.gains.harmonic_phase.size()) != harmonics)
      c.at("gains").Fail("expected one harmonic_phase per harmonic of the column's variant (" +
                         std::to_string(harmonics) + "), got " +
                         std::to_string(column.gains.harmonic_phase.size()));
    table.columns.push_back(std::move(column));
  }
  if (root.has("settings")) table.settings = doc.at("settings");
  const std::int64_t seed = root.integer_or("seed", 0);
  if (seed < 0) root.at("seed").Fail("expected a seed >= 0, got " + std::to_string(seed));
  table.seed = static_cast<std::uint64_t>(seed);
  table.complete = root.boolean_or("complete", true);
  table.toolkit_version = root.string_or("toolkit_version", "");
  table.description = root.string_or("description", "");
  return table;
}

nlohmann::json GainTableToJson(const GainTable& table) {
  auto refuse = [](double v, const std::string& where) {
    if (!std::isfinite(v))
      throw InputError("gain table: " + where + ": refusing to write a non-finite value");
  };
  refuse(table.sample_time, "/sample_time");
  refuse(table.saturation.min, "/saturation");
  refuse(table.saturation.max, "/saturation");
  nlohmann::json columns = nlohmann::json::array();
  for (std::size_t i = 0; i < table.columns.size(); ++i) {
    const GainColumn& c = table.columns[i];
    const std::string where = "/columns/" + std::to_string(i) + "/gains/";
    refuse(c.gains.beta, where + "beta");
    refuse(c.gains.alpha, where + "alpha");
    refuse(c.gains.lambda1, where + "lambda1");
    refuse(c.gains.lambda2, where + "lambda2");
    refuse(c.gains.gamma, where + "gamma");
    if (std::isnan(c.gains.theta_max)) refuse(c.gains.theta_max, where + "theta_max");
    nlohmann::json column = nlohmann::json::object();
    VisitFields([&](const char* key, const auto& field) { WriteColumnField(column, key, field); },
                c);
    columns.push_back(column);
  }
  nlohmann::json doc = {
      {"schema", kGainTableSchema},
      {"version", kGainTableSchemaVersion},
      {"complete", table.complete},
      {"model", {{"file", table.model_file}, {"sha256", table.model_sha256}}},
      {"units", "SI: sample_time [s], saturation [V], gains as in docs/design.md sections 4-5"},
      {"sample_time", table.sample_time},
      {"saturation", VoltageRangeJson(table.saturation)},
      {"variant", VariantToJson(table.variant)},
      {"columns", columns},
      {"settings", table.settings},
      {"seed", table.seed},
      {"toolkit_version",
       table.toolkit_version.empty() ? ToolkitVersion() : table.toolkit_version}};
  if (!table.description.empty()) doc["description"] = table.description;
  return doc;
}

void WriteGainTable(const std::filesystem::path& path, const GainTable& table) {
  nlohmann::json doc;
  try {
    doc = GainTableToJson(table);
  } catch (const InputError& e) {
    throw InputError(path.string() + ": " + e.what());
  }
  WriteFileAtomically(path, doc.dump(2) + "\n");
}

}  // namespace piezotune

namespace piezotune {

Scenario ScenarioForColumn(const PlantParameters& model, const GainTable& table,
                           const GainColumn& column) {
  Scenario s;
  s.plant = model;
  s.plant.U = table.saturation;
  s.model = s.plant;
  s.reference = column.reference;
  s.sample_time = table.sample_time;
  s.duration = DefaultDuration(column.reference);
  s.gains = column.gains;
  s.variant = table.variant_of(column);
  return s;
}

std::string OtherModelNote(const GainTable& table, const std::string& gains_name,
                           const std::string& model_name, const std::string& model_sha256) {
  if (table.model_sha256.empty() || model_sha256.empty() || table.model_sha256 == model_sha256)
    return "";
  return gains_name + " was made for another model (" + table.model_file +
         ", another checksum); used with " + model_name + " as given";
}

}  // namespace piezotune
