// TuningSpec::Validate: every rule of a spec, each stated from its bound's own constant
// (spec_file.hpp). The reader (spec_file.cpp) checks the shape and reports a rule broken
// here at its field's JSON path.
#include <algorithm>
#include <cmath>
#include <iterator>
#include <optional>
#include <string>
#include <utility>

#include "piezotune/model/constraint.hpp"
#include "piezotune/tuning/margins.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune {

namespace {

using detail::Require;
using detail::RequireInRange;
using detail::RequireText;

std::string Indexed(const std::string& field, std::size_t i) {
  return field + "[" + std::to_string(i) + "]";
}

void ValidateSetting(const TuningSpec& s) {
  detail::RequirePositive(s.sample_time, "TuningSpec::sample_time", "s");
  Require(s.saturation.valid(), "TuningSpec::saturation", s.saturation.max,
          "saturation > 0, or [min, max] with min < max [V]");
  Require(s.u_range.valid(), "TuningSpec::u_range", s.u_range.max,
          "max_abs_u > 0, or u_range [min, max] with min < max [V]");
  detail::Within("TuningSpec::measurement", [&] { s.measurement.Validate(); });
  RequireInRange(s.actuator_gain, kMinActuatorGain, kMaxActuatorGain, "TuningSpec::actuator_gain");
  Require(!s.delays.empty(), "TuningSpec::delays", 0.0, "at least one measurement delay");
  for (std::size_t i = 0; i < s.delays.size(); ++i) {
    const std::string field = Indexed("TuningSpec::delays", i);
    RequireInRange(s.delays[i], 0, kMaxMeasurementDelay, field, "samples");
    RequireText(std::find(s.delays.begin(), s.delays.end(), s.delays[i]) == s.delays.begin() + i,
                field, std::to_string(s.delays[i]) + ", listed before", "each delay listed once");
  }
  RequireText(s.sweep.kind == SignalKind::kSweep, "TuningSpec::sweep", s.sweep.ToString(),
              "a sweep:from=..,to=..,points=.. signal");
  RequireBelowNyquist(s.sweep, s.sample_time, "TuningSpec::sweep");
  if (s.sensitivity_sweep) {
    RequireText(s.sensitivity_sweep->kind == SignalKind::kSweep, "TuningSpec::sensitivity_sweep",
                s.sensitivity_sweep->ToString(), "a sweep:from=..,to=..,points=.. signal");
    RequireBelowNyquist(*s.sensitivity_sweep, s.sample_time, "TuningSpec::sensitivity_sweep");
  }
  RequireText(s.step_test.kind == SignalKind::kStep, "TuningSpec::step_test",
              s.step_test.ToString(), "a step:height=.. signal");
  RequireText(s.start != StartPoint::kBaseline || s.baseline.has_value(), "TuningSpec::start",
              "no baseline", "a \"baseline\" gain table for start \"baseline\"");
}

void ValidateVariants(const TuningSpec& s) {
  detail::Within("TuningSpec::variant", [&] { s.variant.Validate(); });
  // The internal model of the period is a column's own choice, and needs a period.
  const char* kColumnsOwn = "harmonics = 0 here: give them in a sine column's own variant";
  Require(s.variant.harmonics == 0, "TuningSpec::variant.harmonics", s.variant.harmonics,
          kColumnsOwn);
  for (std::size_t i = 0; i < s.variant_candidates.size(); ++i) {
    const std::string field = Indexed("TuningSpec::variant_candidates", i);
    detail::Within(field, [&] { s.variant_candidates[i].Validate(); });
    Require(s.variant_candidates[i].harmonics == 0, field + ".harmonics",
            s.variant_candidates[i].harmonics, kColumnsOwn);
  }
  RequireText(!s.search_variants || !s.variant_candidates.empty(), "TuningSpec::search_variants",
              "true", "variant_candidates to search");
}

void ValidateObjective(const ObjectiveSpec& o, const std::string& field) {
  const ObjectiveWeights& w = o.weights;
  const std::pair<const char*, double> weights[] = {
      {"error", w.error},
      {"observer_convergence", w.observer_convergence},
      {"settling_time", w.settling_time},
      {"overshoot", w.overshoot},
      {"voltage", w.voltage},
      {"bandwidth", w.bandwidth}};
  double sum = 0.0;
  for (const auto& [name, weight] : weights) {
    detail::RequireAtLeast(weight, 0, field + ".weights." + name);
    sum += weight;
  }
  Require(sum > 0.0, field + ".weights", sum, "at least one objective weight > 0");
}

void ValidateRequirements(const ColumnRequirements& r, const std::string& field) {
  auto positive = [&](const std::optional<double>& v, const char* name) {
    if (v) detail::RequirePositive(*v, field + "." + name);
  };
  positive(r.max_error_percent, "max_error_percent");
  positive(r.settling_time, "settling_time");
  if (r.max_overshoot_percent)
    detail::RequireAtLeast(*r.max_overshoot_percent, 0, field + ".max_overshoot_percent");
  positive(r.min_bandwidth, "min_bandwidth");
  if (r.max_peaking_db)
    RequireInRange(*r.max_peaking_db, -kMaxPeakingDb, kMaxPeakingDb, field + ".max_peaking_db",
                   "dB");
  positive(r.max_velocity_estimate_error_percent, "max_velocity_estimate_error_percent");
  if (r.max_sensitivity_db)
    RequireInRange(*r.max_sensitivity_db, 0.0, kMaxSensitivityDb, field + ".max_sensitivity_db",
                   "dB");
}

// A margin requirement within its margin's grid (tuning/margins.hpp), the delay's in whole
// samples, the uncertainty's on a set that has uncertainty.
void ValidateMarginRequirements(const TuningSpec& s, const ColumnRequirements& r,
                                const std::string& field) {
  auto within = [&](const std::optional<double>& v, MarginKind kind, double lo, const char* name,
                    const char* unit) {
    if (!v) return;
    const int n = MarginGridPoints(s, kind);
    Require(n > 0, field + "." + name, *v,
            "a robust set with uncertainty (a box or covariance with a scale to grow)");
    RequireInRange(*v, lo, MarginGridValue(s, kind, n - 1), field + "." + name, unit);
  };
  within(r.min_delay_margin_samples, MarginKind::kDelay, 0, "min_delay_margin_samples", "samples");
  if (r.min_delay_margin_samples)
    Require(*r.min_delay_margin_samples == std::floor(*r.min_delay_margin_samples),
            field + ".min_delay_margin_samples", *r.min_delay_margin_samples,
            "a whole number of samples");
  within(r.min_gain_margin_db, MarginKind::kGainHigh, 0, "min_gain_margin_db", "dB");
  within(r.min_uncertainty_scale, MarginKind::kUncertainty, 1, "min_uncertainty_scale", "");
  within(r.min_noise_std, MarginKind::kNoise, 0, "min_noise_std", "m");
}

void ValidateColumn(const TuningSpec& s, std::size_t i) {
  const SpecColumn& c = s.columns[i];
  const std::string field = Indexed("TuningSpec::columns", i);
  RequireText(!c.name.empty(), field + ".name", "\"\"", "a non-empty name");
  for (std::size_t j = 0; j < i; ++j)
    RequireText(s.columns[j].name != c.name, field + ".name", "'" + c.name + "'",
                "a name no other reference has");
  RequireText(c.reference.kind != SignalKind::kSweep && c.reference.kind != SignalKind::kCsv,
              field + ".reference", c.reference.ToString(),
              "a sine, step, multisine or chirp reference (one column each)");
  RequireBelowNyquist(c.reference, s.sample_time, field + ".reference");
  ValidateRequirements(c.requirements, field + ".requirements");
  ValidateMarginRequirements(s, c.requirements, field + ".requirements");
  if (c.objective_overridden) ValidateObjective(c.objective, field + ".objective");
  RequireText(c.objective.weights.bandwidth == 0.0 || c.requirements.min_bandwidth.has_value(),
              field + ".requirements.min_bandwidth", "unset",
              "a target for the objective weight 'bandwidth' (the target it is measured against)");
  if (!c.variant) return;
  detail::Within(field + ".variant", [&] { c.variant->Validate(); });
  if (c.variant->harmonics > 0)
    Require(c.reference.periodic(), field + ".variant.harmonics", c.variant->harmonics,
            "harmonics = 0 for a reference without a period (" + c.reference.ToString() + ")");
}

void ValidateRobustness(const RobustnessSpec& r) {
  RequireInRange(r.percent, 0, kMaxBoxPercent, "TuningSpec::robustness.percent", "%");
  for (std::size_t i = 0; i < r.parameters.size(); ++i)
    RequireText(std::any_of(std::begin(kBoxParameters), std::end(kBoxParameters),
                            [&](const char* k) { return r.parameters[i] == k; }),
                Indexed("TuningSpec::robustness.parameters", i), "'" + r.parameters[i] + "'",
                "one of a, b, dp, A, B, C");
  // A box with its corners may have no random draws; other kinds but nominal need some.
  const bool draws =
      r.kind == RobustnessKind::kCovariance || (r.kind == RobustnessKind::kBox && !r.corners);
  RequireInRange(r.samples, draws ? 1 : 0, kMaxSamples, "TuningSpec::robustness.samples");
  RequireInRange(r.scale, kMinCovarianceScale, kMaxCovarianceScale, "TuningSpec::robustness.scale",
                 "standard deviations");
  RequireInRange(r.noise_seeds, 1, kMaxNoiseSeeds, "TuningSpec::robustness.noise_seeds");
  RequireText(r.kind != RobustnessKind::kNominal || r.include_nominal,
              "TuningSpec::robustness.include_nominal", "false",
              "include_nominal = true with kind nominal");
}

void ValidateSearch(const TuningSpec& s) {
  const AlgorithmSpec& a = s.algorithm;
  RequireInRange(a.global_evaluations, 0, kMaxEvaluations,
                 "TuningSpec::algorithm.global_evaluations");
  RequireInRange(a.local_evaluations, 0, kMaxEvaluations,
                 "TuningSpec::algorithm.local_evaluations");
  RequireInRange(a.population, 0, kMaxEvaluations, "TuningSpec::algorithm.population");
  RequireInRange(a.starts, 1, kMaxStarts, "TuningSpec::algorithm.starts");
  RequireInRange(a.local_step, kMinLocalStep, kMaxLocalStep, "TuningSpec::algorithm.local_step",
                 "log10 units");
  RequireInRange(a.xtol, 0, kMaxXtol, "TuningSpec::algorithm.xtol", "log10 units");
  Require((a.global != GlobalAlgorithm::kNone && a.global_evaluations > 0) ||
              (a.local != LocalAlgorithm::kNone && a.local_evaluations > 0),
          "TuningSpec::algorithm", 0.0, "a global or a local stage with evaluations > 0");
  const AnalysisSpec& n = s.analysis;
  RequireInRange(n.rounds, 0, kMaxAnalysisRounds, "TuningSpec::analysis.rounds");
  RequireInRange(n.initial_plants, 0, kMaxSamples, "TuningSpec::analysis.initial_plants");
  RequireInRange(n.significance, 0, kMaxSignificance, "TuningSpec::analysis.significance");
  RequireInRange(n.search_evaluations, 0, kMaxEvaluations,
                 "TuningSpec::analysis.search_evaluations");
}

void ValidateBounds(const GainBounds& b) {
  auto range = [](const Range& r, const char* field) {
    Require(r.lower > 0.0 && r.lower <= r.upper, field, r.lower,
            "0 < lower <= upper = " + FormatNumber(r.upper));
  };
  range(b.beta, "TuningSpec::bounds.beta");
  range(b.alpha, "TuningSpec::bounds.alpha");
  range(b.lambda1, "TuningSpec::bounds.lambda1");
  range(b.lambda2, "TuningSpec::bounds.lambda2");
  range(b.gamma, "TuningSpec::bounds.gamma");
  if (b.theta_max) range(*b.theta_max, "TuningSpec::bounds.theta_max");
  range(b.harmonic_gain_or_default(), "TuningSpec::bounds.harmonic_gain");
  const Range phase = b.harmonic_phase_or_default();
  Require(-kMaxHarmonicPhase <= phase.lower && phase.lower <= phase.upper &&
              phase.upper <= kMaxHarmonicPhase,
          "TuningSpec::bounds.harmonic_phase", phase.lower,
          FormatNumber(-kMaxHarmonicPhase) + " <= lower <= upper = " + FormatNumber(phase.upper) +
              " <= " + FormatNumber(kMaxHarmonicPhase) + " [rad]");
}

}  // namespace

void TuningSpec::Validate() const {
  ValidateSetting(*this);
  ValidateVariants(*this);
  Require(!columns.empty(), "TuningSpec::columns", 0.0, "at least one column (reference)");
  ValidateObjective(objective, "TuningSpec::objective");
  for (std::size_t i = 0; i < columns.size(); ++i) ValidateColumn(*this, i);
  ValidateRobustness(robustness);
  ValidateSearch(*this);
  ValidateBounds(bounds);
}

}  // namespace piezotune
