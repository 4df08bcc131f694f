#include "piezotune/report/verify.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include "piezotune/error.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/tuning/assessment.hpp"
#include "piezotune/tuning/gain_table_export.hpp"
#include "piezotune/tuning/scenario_set.hpp"
#include "piezotune/tuning/tune_summary.hpp"

namespace piezotune::report {

namespace {

std::string UnitOf(const std::string& requirement) {
  if (requirement == "max_error_percent") return "%";
  if (requirement == "max_abs_u") return "V";
  if (requirement == "settling_time") return "s";
  if (requirement == "min_bandwidth") return "Hz";
  if (requirement == "max_peaking_db" || requirement == "max_sensitivity_db") return "dB";
  if (requirement == "max_velocity_estimate_error_percent" ||
      requirement == "max_overshoot_percent")
    return "%";
  if (requirement == "feasibility_bound" || requirement == "feasibility_excess" ||
      requirement == "u_range_excess")
    return "V";
  if (requirement == "min_delay_margin_samples") return "samples";
  if (requirement == "min_gain_margin_db") return "dB";
  if (requirement == "min_noise_std") return "m";
  return "";
}

VerifyRow RowFrom(const std::string& column, const RequirementCheck& check) {
  VerifyRow row;
  row.column = column;
  row.requirement = check.name;
  row.comparison = check.upper_bound ? "<=" : ">=";
  row.unit = UnitOf(check.name);
  row.required = check.required;
  row.achieved = check.achieved;
  // inf - inf is NaN: an infinite bandwidth against a finite requirement is an infinite
  // margin, which the plain difference gives; a NaN achievement gives a NaN margin.
  row.margin =
      check.upper_bound ? check.required - check.achieved : check.achieved - check.required;
  row.pass = check.met;
  row.plants = check.plants;
  row.plants_met = check.plants_met;
  return row;
}

// Display of one number in the text table: settling in ms, others in their unit; with
// `digits` significant digits (a requirement with all of its own, kRequirementDigits).
std::string Show(double value, const std::string& unit, int digits = 4) {
  if (std::isnan(value)) return "n/a";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char text[64];
  if (unit == "s")
    std::snprintf(text, sizeof text, "%.*g ms", digits, value * 1e3);
  else if (unit == "m")
    std::snprintf(text, sizeof text, "%.*g nm", digits, value * 1e9);
  else if (unit.empty())
    std::snprintf(text, sizeof text, "%.*g", digits, value);
  else
    std::snprintf(text, sizeof text, "%.*g %s", digits, value, unit.c_str());
  return text;
}

// The spec as the table is run: at the table's Ts; notes where table and spec differ.
TuningSpec SettingFor(const GainTable& table, const TuningSpec& spec,
                      std::vector<std::string>& notes) {
  TuningSpec setting = spec;
  if (table.sample_time != spec.sample_time) {
    notes.push_back("the gain table's Ts = " + FormatNumber(table.sample_time) +
                    " s differs from the spec's " + FormatNumber(spec.sample_time) +
                    " s; simulated at the table's Ts, which is what the target runs");
    setting.sample_time = table.sample_time;
  }
  if (table.saturation != spec.saturation)
    notes.push_back("the gain table's U = " + table.saturation.text() +
                    " V differs from the spec's " + spec.saturation.text() +
                    " V; simulated with the spec's amplifier limit");
  return setting;
}

// The spec's column of each table column; every table column must be one the spec has
// requirements for.
std::vector<const SpecColumn*> MatchSpecColumns(const GainTable& table, const TuningSpec& spec) {
  std::vector<const SpecColumn*> spec_columns;
  for (const GainColumn& column : table.columns) {
    const SpecColumn* match = nullptr;
    for (const SpecColumn& c : spec.columns)
      if (c.name == column.name) match = &c;
    if (!match) {
      std::string names;
      for (const SpecColumn& c : spec.columns) names += (names.empty() ? "" : ", ") + c.name;
      throw InputError(spec.file + ": no reference named '" + column.name +
                       "' for the gain table's column of that name (spec references: " + names +
                       ")");
    }
    spec_columns.push_back(match);
  }
  return spec_columns;
}

// A failed row of no requirement of the spec's (diverged runs, a missing column).
VerifyRow FailedRow(const std::string& column, const std::string& requirement,
                    const std::string& comparison, double required, double achieved,
                    double margin) {
  VerifyRow row;
  row.column = column;
  row.requirement = requirement;
  row.comparison = comparison;
  row.required = required;
  row.achieved = achieved;
  row.margin = margin;
  row.pass = false;
  return row;
}

// One column's assessment into the result: its rows, search agreement and robustness.
void AddAssessment(const GainColumn& column, const SpecColumn& spec_column,
                   const ColumnAssessment& a, const VoltageRange& saturation,
                   VerifyResult& result) {
  result.scenarios += a.runs;
  result.samples += a.samples;
  for (const RequirementCheck& check : a.checks) result.rows.push_back(RowFrom(column.name, check));
  if (const std::optional<SearchAgreement> agreement = AgreementOf(column))
    result.searches.push_back({column.name, *agreement});
  result.robustness.push_back({column.name, a.worst_plant, FeasibilityToJson(a, saturation),
                               a.reference.worst_position_estimate_rms_percent,
                               a.reference.worst_velocity_estimate_rms_percent,
                               a.reference.worst_error_percent, a.misalignment_floor,
                               a.error_convergence,
                               spec_column.requirements.max_error_percent.value_or(kNotMeasured)});
  const int diverged = a.reference.diverged +
                       (spec_column.reference.kind == SignalKind::kStep ? 0 : a.step.diverged);
  if (diverged > 0)
    result.rows.push_back(FailedRow(column.name, "diverged_runs", "<=", 0, diverged, -diverged));
}

}  // namespace

std::vector<const VerifyRow*> VerifyResult::failures() const {
  std::vector<const VerifyRow*> out;
  for (const VerifyRow& row : rows)
    if (!row.pass) out.push_back(&row);
  return out;
}

VerifyResult VerifyGainTable(const ModelFile& model, const std::string& model_file,
                             const GainTable& table, const TuningSpec& spec,
                             const VerifyOptions& options) {
  VerifyResult result;
  const TuningSpec setting = SettingFor(table, spec, result.notes);
  const std::vector<const SpecColumn*> spec_columns = MatchSpecColumns(table, spec);
  const ScenarioFactory factory(setting, model, model_file);
  result.plants = factory.plants().size();
  result.noise_seeds = factory.noise_seeds();
  result.delays = factory.delays().size();
  Progress progress("verify", static_cast<std::int64_t>(table.columns.size()), options.progress);
  const auto start = std::chrono::steady_clock::now();
  std::set<std::string> covered;
  for (std::size_t i = 0; i < table.columns.size(); ++i) {
    const GainColumn& column = table.columns[i];
    const SpecColumn& spec_column = *spec_columns[i];
    covered.insert(spec_column.name);
    AddAssessment(column, spec_column,
                  AssessColumn(setting, factory, spec_column, column.gains,
                               table.variant_of(column), options.threads),
                  setting.saturation, result);
    if (options.margins || spec_column.requirements.any_margin()) {
      result.margins.push_back(ComputeMargins(setting, model, model_file, spec_column, column.gains,
                                              table.variant_of(column), options.threads));
      result.margin_seconds += result.margins.back().seconds;
      result.scenarios += result.margins.back().runs;
      result.samples += result.margins.back().samples;
      for (const RequirementCheck& check :
           MarginChecks(spec_column.requirements, result.margins.back())) {
        result.rows.push_back(RowFrom(column.name, check));
        result.rows.back().limited_by = check.worst_plant;
      }
    }
    if (options.sensitivity || spec_column.requirements.max_sensitivity_db) {
      BatchOptions batch;
      batch.threads = options.threads;
      result.sensitivity.push_back(ComputeSensitivity(setting, factory, spec_column, column.gains,
                                                      table.variant_of(column), batch));
      const ColumnSensitivity& s = result.sensitivity.back();
      result.sensitivity_seconds += s.seconds;
      result.scenarios += s.runs;
      result.samples += s.samples;
      for (const RequirementCheck& check : SensitivityChecks(spec_column.requirements, s)) {
        result.rows.push_back(RowFrom(column.name, check));
        result.rows.back().limited_by = check.worst_plant;
      }
    }
    progress.Update(static_cast<std::int64_t>(i + 1), "column " + column.name);
  }
  for (const SpecColumn& c : spec.columns)
    if (!covered.count(c.name))
      result.rows.push_back(FailedRow(c.name, "column_present", ">=", 1, 0, -1));
  progress.Finish();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.all_pass = result.failures().empty();
  return result;
}

std::string VerifyTable(const VerifyResult& r) {
  std::ostringstream out;
  char line[256];
  std::snprintf(line, sizeof line, "%-12s %-18s %-14s %-14s %-14s %-6s %s\n", "column",
                "requirement", "required", "achieved", "margin", "result", "plants meeting it");
  out << line;
  for (const VerifyRow& row : r.rows) {
    const std::string required =
        row.comparison + " " + Show(row.required, row.unit, kRequirementDigits);
    // An infinite bandwidth means the gain never fell below -3 dB within the sweep.
    const std::string achieved =
        row.requirement == "min_bandwidth" && std::isinf(row.achieved) && row.achieved > 0
            ? "above sweep"
            : Show(row.achieved, row.unit);
    char plants[256] = "";
    if (row.plants > 0)
      std::snprintf(plants, sizeof plants, "%d of %d (%.2f %%)", row.plants_met, row.plants,
                    100.0 * row.plants_met / row.plants);
    else if (!row.limited_by.empty())
      std::snprintf(plants, sizeof plants, "limited by %s", row.limited_by.c_str());
    std::snprintf(line, sizeof line, "%-12s %-18s %-14s %-14s %-14s %-6s %s\n", row.column.c_str(),
                  row.requirement.c_str(), required.c_str(), achieved.c_str(),
                  Show(row.margin, row.unit).c_str(), row.pass ? "pass" : "FAIL", plants);
    out << line;
  }
  for (const VerifyResult::ColumnSearch& c : r.searches)
    out << "search " << c.column << ": " << AgreementText(c.agreement) << "\n";
  for (const auto& c : r.robustness) {
    const std::string tracking = TrackingText(c.worst_error_percent, c.misalignment_floor_percent,
                                              c.error_convergence_s, c.required_error_percent);
    if (!tracking.empty()) out << "tracking " << c.column << ": " << tracking << "\n";
  }
  for (const ColumnMargins& m : r.margins) out << MarginsText(m);
  if (!r.sensitivity.empty())
    out << "sensitivity S and T (docs/robust-tuning.md#sensitivity; the worst of the robust "
           "set):\n";
  for (const ColumnSensitivity& s : r.sensitivity) out << SensitivityText(s);
  return out.str();
}

nlohmann::json VerifyToJson(const VerifyResult& r) {
  nlohmann::json rows = nlohmann::json::array();
  for (const VerifyRow& row : r.rows)
    rows.push_back(
        {{"column", row.column},
         {"requirement", row.requirement},
         {"comparison", row.comparison},
         {"unit", row.unit},
         {"required", row.required},
         {"achieved", NumberOrNull(row.achieved)},
         {"achieved_is_infinite", std::isinf(row.achieved)},
         {"margin", NumberOrNull(row.margin)},
         {"pass", row.pass},
         {"plants", row.plants},
         {"plants_meeting", row.plants_met},
         {"plants_meeting_fraction",
          row.plants > 0 ? nlohmann::json(static_cast<double>(row.plants_met) / row.plants)
                         : nlohmann::json(nullptr)}});
  nlohmann::json failing = nlohmann::json::array();
  for (const VerifyRow* row : r.failures()) failing.push_back(row->column + "/" + row->requirement);
  nlohmann::json robustness = nlohmann::json::array();
  for (const auto& c : r.robustness)
    robustness.push_back(
        {{"column", c.column},
         {"worst_plant", c.worst_plant},
         {"feasibility", c.feasibility},
         {"observer_position_rms_percent", NumberOrNull(c.position_estimate_rms_percent)},
         {"observer_velocity_rms_percent", NumberOrNull(c.velocity_estimate_rms_percent)},
         {"misalignment_floor_percent", NumberOrNull(c.misalignment_floor_percent)},
         {"error_convergence_s", NumberOrNull(c.error_convergence_s)}});
  nlohmann::json margins = nlohmann::json::object();
  for (const ColumnMargins& m : r.margins) margins[m.column] = MarginsToJson(m);
  nlohmann::json searches = nlohmann::json::array();
  for (const VerifyResult::ColumnSearch& c : r.searches) {
    nlohmann::json s = AgreementToJson(c.agreement);
    s["column"] = c.column;
    searches.push_back(s);
  }
  for (std::size_t i = 0; i < r.rows.size(); ++i)
    if (!r.rows[i].limited_by.empty()) rows[i]["limited_by"] = r.rows[i].limited_by;
  nlohmann::json out = {{"pass", r.all_pass},   {"robustness", robustness},
                        {"search", searches},   {"rows", rows},
                        {"failing", failing},   {"scope", "worst case over the spec's robust set"},
                        {"plants", r.plants},   {"noise_seeds", r.noise_seeds},
                        {"delays", r.delays},   {"scenarios", r.scenarios},
                        {"samples", r.samples}, {"seconds", r.seconds},
                        {"notes", r.notes}};
  if (!r.margins.empty()) {
    out["margins"] = margins;
    out["margin_seconds"] = r.margin_seconds;
  }
  if (!r.sensitivity.empty()) {
    nlohmann::json sensitivity = nlohmann::json::object();
    for (const ColumnSensitivity& s : r.sensitivity) sensitivity[s.column] = SensitivityToJson(s);
    out["sensitivity"] = sensitivity;
    out["sensitivity_seconds"] = r.sensitivity_seconds;
  }
  return out;
}

}  // namespace piezotune::report
