#include "piezotune/tuning/gain_table_export.hpp"

#include "piezotune/io/json_util.hpp"

namespace piezotune {

namespace {

nlohmann::json StageToJson(const StageReport& s) {
  return {
      {"algorithm", s.algorithm}, {"evaluations", s.evaluations}, {"termination", s.termination}};
}

}  // namespace

nlohmann::json AgreementToJson(const SearchAgreement& a) {
  nlohmann::json costs = nlohmann::json::array();
  for (const double c : a.costs) costs.push_back(NumberOrNull(c));
  return {{"starts", a.starts},
          {"feasible_starts", a.feasible},
          {"agreeing_starts", a.agreeing},
          {"tolerance", kAgreementTolerance},
          {"best_cost", NumberOrNull(a.best_cost)},
          {"worst_cost", NumberOrNull(a.worst_cost)},
          {"costs", costs},
          {"warning", a.warning()}};
}

std::optional<SearchAgreement> AgreementOf(const GainColumn& column) {
  if (!column.metrics.is_object() || !column.metrics.contains("tuning")) return std::nullopt;
  const nlohmann::json& tuning = column.metrics["tuning"];
  if (!tuning.is_object() || !tuning.contains("search") || !tuning["search"].is_object())
    return std::nullopt;
  // The counts follow from the starts' costs (null: no feasible point), by the tuner's rule.
  const nlohmann::json& s = tuning["search"];
  std::vector<double> costs;
  if (s.contains("costs") && s["costs"].is_array())
    for (const nlohmann::json& c : s["costs"])
      costs.push_back(c.is_number() ? c.get<double>() : std::numeric_limits<double>::infinity());
  return AgreementOfStarts(std::move(costs));
}

namespace {

nlohmann::json OutcomeToJson(const ColumnOutcome& o) {
  nlohmann::json out = {{"cost", NumberOrNull(o.best.cost)},
                        {"violation", NumberOrNull(o.best.violation)},
                        {"feasible", o.feasible},
                        {"evaluations", o.evaluations},
                        {"global", StageToJson(o.global)},
                        {"local", StageToJson(o.local)},
                        {"interrupted", o.interrupted},
                        {"worst_case_analysis",
                         {{"rounds", o.analysis.rounds},
                          {"box_search_plants", o.analysis.search_evaluations},
                          {"added_to_active_set", o.analysis.added},
                          {"active_plants", o.analysis.active_plants},
                          {"worst_plant", o.analysis.worst_plant},
                          {"worst_cost", NumberOrNull(o.analysis.worst_badness)}}}};
  if (o.agreement.starts > 0) out["search"] = AgreementToJson(o.agreement);
  if (!o.margin_repair.empty()) out["margin_repair"] = o.margin_repair;
  return out;
}

}  // namespace

GainTable MakeGainTable(const TuningSpec& spec, const std::string& model_file,
                        const std::string& model_sha256, const TuneResult& result) {
  const VariantOutcome& winner = result.variants.at(static_cast<std::size_t>(result.winner));
  GainTable table;
  table.model_file = model_file;
  table.model_sha256 = model_sha256;
  table.sample_time = spec.sample_time;
  table.saturation = spec.saturation;
  table.variant = winner.variant;
  nlohmann::json left_out = nlohmann::json::array();
  for (std::size_t c = 0; c < spec.columns.size(); ++c) {
    if (!winner.columns[c].feasible) {
      left_out.push_back(spec.columns[c].name);
      continue;
    }
    GainColumn column;
    column.name = spec.columns[c].name;
    column.reference = spec.columns[c].reference;
    column.gains = winner.columns[c].gains;
    column.variant = spec.columns[c].variant;
    nlohmann::json metrics = nlohmann::json::object();
    for (const ColumnAssessment& a : winner.assessments) {
      if (a.name != column.name) continue;
      metrics = AssessmentToJson(a);
      column.feasibility = FeasibilityToJson(a, spec.saturation);
    }
    metrics["tuning"] = OutcomeToJson(winner.columns[c]);
    column.metrics = metrics;
    for (const ColumnMargins& m : winner.margins)
      if (m.column == column.name) column.margins = MarginsToJson(m);
    table.columns.push_back(std::move(column));
  }
  nlohmann::json searched = nlohmann::json::array();
  for (const VariantOutcome& v : result.variants) {
    nlohmann::json columns = nlohmann::json::array();
    for (std::size_t c = 0; c < v.columns.size(); ++c) {
      nlohmann::json entry = {{"name", spec.columns[c].name},
                              {"gains", GainSetToJson(v.columns[c].gains)},
                              {"tuning", OutcomeToJson(v.columns[c])}};
      for (const ColumnAssessment& a : v.assessments)
        if (a.name == spec.columns[c].name) entry["metrics"] = AssessmentToJson(a);
      columns.push_back(entry);
    }
    searched.push_back({{"variant", VariantToJson(v.variant)},
                        {"feasible", v.feasible},
                        {"score", NumberOrNull(v.score)},
                        {"columns", columns}});
  }
  table.settings = {
      {"spec", SpecToJson(spec)},
      {"spec_file", spec.file},
      {"winner", result.winner},
      {"variants_searched", searched},
      {"evaluations", result.evaluations},
      {"columns_without_feasible_gains", left_out},
      {"score_note", "score = worst requirement ratio (achieved/required; <= 1 meets)"}};
  table.seed = spec.search_stream_seed();
  table.complete = result.complete;
  table.toolkit_version = ToolkitVersion();
  return table;
}

}  // namespace piezotune
