// The margins of a tune's winner, and its columns' margin requirements as hard constraints:
// checked after the search, repaired by one retune on the widened setting
// (docs/robust-tuning.md "Margin requirements"); and max_sensitivity_db, checked after the
// search (docs/robust-tuning.md "Sensitivity").
#include "piezotune/internal/tuning/margin_requirements.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "piezotune/error.hpp"
#include "piezotune/tuning/sensitivity.hpp"

namespace piezotune {

TuningSpec WidenedForMargins(const TuningSpec& spec, const SpecColumn& column,
                             const Variant& variant) {
  TuningSpec w = spec;
  const ColumnRequirements& q = column.requirements;
  SpecColumn c = column;
  c.requirements.min_delay_margin_samples = c.requirements.min_gain_margin_db =
      c.requirements.min_uncertainty_scale = c.requirements.min_noise_std = std::nullopt;
  w.columns = {c};
  w.variant = variant;
  w.variant_candidates.clear();
  w.search_variants = false;
  if (q.min_delay_margin_samples) {
    const int lo = *std::min_element(spec.delays.begin(), spec.delays.end());
    const int hi = *std::max_element(spec.delays.begin(), spec.delays.end()) +
                   static_cast<int>(*q.min_delay_margin_samples);
    w.delays.clear();
    for (int d = lo; d <= hi; ++d) w.delays.push_back(d);
    w.measurement.delay = w.delays.front();
  }
  if (q.min_uncertainty_scale) {
    if (w.robustness.kind == RobustnessKind::kBox) w.robustness.percent *= *q.min_uncertainty_scale;
    if (w.robustness.kind == RobustnessKind::kCovariance)
      w.robustness.scale *= *q.min_uncertainty_scale;
  }
  if (q.min_noise_std)
    w.measurement.noise_std = std::max(w.measurement.noise_std, *q.min_noise_std);
  if (q.min_gain_margin_db) w.actuator_gain *= std::pow(10.0, -*q.min_gain_margin_db / 20.0);
  return w;
}

namespace {

bool AllMet(const std::vector<RequirementCheck>& checks) {
  return std::all_of(checks.begin(), checks.end(), [](const RequirementCheck& c) { return c.met; });
}

// "min_delay_margin_samples: 0 (required >= 1), limited by corner ..., delay 2"
std::string MissedText(const std::vector<RequirementCheck>& checks) {
  std::string text;
  for (const RequirementCheck& c : checks) {
    if (c.met) continue;
    char line[128];
    std::snprintf(line, sizeof line, "%s: %.4g (required %s %.4g)", c.name.c_str(), c.achieved,
                  c.upper_bound ? "<=" : ">=", c.required);
    text += (text.empty() ? "" : "; ") + std::string(line);
    if (!c.worst_plant.empty()) text += ", limited by " + c.worst_plant;
  }
  return text;
}

// One column's margins and margin checks at `gains`.
struct ColumnMarginVerdict {
  ColumnMargins margins;
  std::vector<RequirementCheck> checks;
};

ColumnMarginVerdict Judge(const MarginContext& m, const SpecColumn& column, const GainSet& gains,
                          const Variant& variant) {
  ColumnMarginVerdict v;
  v.margins = ComputeMargins(m.spec, m.model, m.model_file, column, gains, variant, m.threads);
  v.checks = MarginChecks(column.requirements, v.margins);
  return v;
}

// One retune of the column on WidenedForMargins' setting; the new gains replace the column's
// when they meet every margin requirement on the spec's own setting.
void Repair(const MarginContext& m, std::size_t c, const Variant& variant, VariantOutcome& winner,
            ColumnAssessment& assessment, ColumnMarginVerdict& verdict, TuneResult& result) {
  const SpecColumn& column = m.spec.columns[c];
  ColumnOutcome& outcome = winner.columns[c];
  const TuningSpec wide = WidenedForMargins(m.spec, column, winner.variant);
  TuneOptions options;
  options.threads = m.threads;
  options.stop = m.stop;
  TuneResult retune;
  try {
    retune = Tune(wide, m.model, m.model_file, options);
  } catch (const InputError& e) {
    outcome.margin_repair =
        std::string("not repaired: the widened setting is refused: ") + e.what();
    return;
  }
  result.evaluations += retune.evaluations;
  result.samples += retune.samples;
  if (!retune.complete || !retune.feasible) {
    outcome.margin_repair = "not repaired: no feasible gains on the widened setting";
    return;
  }
  const ColumnOutcome& fresh = retune.variants[static_cast<std::size_t>(retune.winner)].columns[0];
  ColumnMarginVerdict after = Judge(m, column, fresh.gains, variant);
  if (!AllMet(after.checks)) {
    outcome.margin_repair =
        "not repaired: retuned on the widened setting, still " + MissedText(after.checks);
    return;
  }
  const std::string before = MissedText(verdict.checks);
  outcome = fresh;
  outcome.name = column.name;
  outcome.margin_repair = "repaired: the search's gains missed " + before +
                          "; these are retuned on the widened setting (docs/robust-tuning.md, "
                          "\"Margin requirements\")";
  assessment = AssessColumn(m.spec, m.factory, column, fresh.gains, variant, m.threads);
  verdict = std::move(after);
}

}  // namespace

void MarginsOfWinner(const MarginContext& m, bool all_columns, TuneResult& result) {
  VariantOutcome& winner = result.variants[static_cast<std::size_t>(result.winner)];
  for (std::size_t c = 0; c < m.spec.columns.size(); ++c) {
    const SpecColumn& column = m.spec.columns[c];
    const bool required = column.requirements.any_margin();
    if (!(all_columns || required) || !winner.columns[c].feasible) continue;
    const auto assessment =
        std::find_if(winner.assessments.begin(), winner.assessments.end(),
                     [&](const ColumnAssessment& a) { return a.name == column.name; });
    if (assessment == winner.assessments.end()) continue;
    const Variant& variant = column.variant ? *column.variant : winner.variant;
    ColumnMarginVerdict verdict = Judge(m, column, winner.columns[c].gains, variant);
    if (!AllMet(verdict.checks)) Repair(m, c, variant, winner, *assessment, verdict, result);
    if (!AllMet(verdict.checks)) {
      winner.columns[c].feasible = false;
      winner.columns[c].margin_failure = MissedText(verdict.checks);
    }
    assessment->checks.insert(assessment->checks.end(), verdict.checks.begin(),
                              verdict.checks.end());
    assessment->meets = assessment->meets && AllMet(verdict.checks);
    winner.margins.push_back(std::move(verdict.margins));
  }
  for (std::size_t c = 0; c < m.spec.columns.size(); ++c) {
    const SpecColumn& column = m.spec.columns[c];
    ColumnOutcome& outcome = winner.columns[c];
    const auto assessment =
        std::find_if(winner.assessments.begin(), winner.assessments.end(),
                     [&](const ColumnAssessment& a) { return a.name == column.name; });
    if (!column.requirements.max_sensitivity_db || !outcome.feasible ||
        assessment == winner.assessments.end())
      continue;
    BatchOptions batch;
    batch.threads = m.threads;
    const std::vector<RequirementCheck> checks = SensitivityChecks(
        column.requirements,
        ComputeSensitivity(m.spec, m.factory, column, outcome.gains,
                           column.variant ? *column.variant : winner.variant, batch));
    if (!AllMet(checks)) {
      outcome.feasible = false;
      outcome.margin_failure = MissedText(checks);
      outcome.margin_repair =
          "not repaired: the search does not see |S|; a looser bound or a slower loop";
    }
    assessment->checks.insert(assessment->checks.end(), checks.begin(), checks.end());
    assessment->meets = assessment->meets && AllMet(checks);
  }
  winner.feasible = std::all_of(winner.columns.begin(), winner.columns.end(),
                                [](const ColumnOutcome& o) { return o.feasible; });
  result.feasible = winner.feasible;
}

}  // namespace piezotune
