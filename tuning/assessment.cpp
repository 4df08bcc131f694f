#include "piezotune/tuning/assessment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/json_util.hpp"

namespace piezotune {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

nlohmann::json AggregateToJson(const AggregateMetrics& m) {
  return {{"runs", m.runs},
          {"diverged", m.diverged},
          {"worst_error_percent", NumberOrNull(m.worst_error_percent)},
          {"mean_error_percent", NumberOrNull(m.mean_error_percent)},
          {"max_abs_u_cmd_V", m.max_abs_u_cmd},
          {"worst_settling_time_s", NumberOrNull(m.worst_settling_time)},
          {"worst_overshoot_percent", NumberOrNull(m.worst_overshoot_percent)},
          {"worst_observer_convergence_s", NumberOrNull(m.worst_observer_convergence)},
          {"worst_position_estimate_rms_percent", NumberOrNull(m.worst_position_estimate_rms_percent)},
          {"worst_velocity_estimate_rms_percent", NumberOrNull(m.worst_velocity_estimate_rms_percent)}};
}

}  // namespace

double RequirementCheck::ratio() const {
  if (std::isnan(achieved)) return kInf;
  if (upper_bound) {
    if (required > 0.0) return achieved / required;
    return achieved <= required ? 0.0 : kInf;  // a zero bound: met or not
  }
  return achieved > 0.0 ? required / achieved : kInf;
}

double ColumnAssessment::score() const {
  if (!reference.finite() || step.diverged > 0) return kInf;
  // max |u| is the tuner's hard constraint: pass or fail (meets), not a figure of
  // merit, since tuned gains sit at the limit by design.
  double s = 0.0;
  for (const RequirementCheck& c : checks)
    if (c.name != "max_abs_u") s = std::max(s, c.ratio());
  return s;
}

std::string RunLabel(const ScenarioFactory& factory, const std::vector<std::size_t>& plants,
                     std::size_t run) {
  const std::size_t per_plant = factory.runs_per_plant();
  const std::size_t p = plants.at(run / per_plant);
  const std::size_t delay = (run % per_plant) / static_cast<std::size_t>(factory.noise_seeds());
  return factory.plants().at(p).label + ", delay " + std::to_string(factory.delays().at(delay));
}

ColumnAssessment AssessColumn(const TuningSpec& spec, const ScenarioFactory& factory,
                              const SpecColumn& column, const GainSet& gains,
                              const Variant& variant, int threads) {
  const bool is_step = column.reference.kind == SignalKind::kStep;
  const ReferenceFeasibility own = factory.Feasibility(column.reference);
  const ReferenceFeasibility step_feasibility = factory.Feasibility(spec.step_test);
  std::vector<Scenario> batch = factory.Robust(column.reference, variant, gains, own.included);
  const std::size_t own_end = batch.size();
  if (!is_step) {
    const auto step = factory.Robust(spec.step_test, variant, gains, step_feasibility.included);
    batch.insert(batch.end(), step.begin(), step.end());
  }
  const std::size_t step_end = batch.size();
  const auto sweep = factory.Sweep(spec.sweep, true, variant, gains, own.included);
  batch.insert(batch.end(), sweep.begin(), sweep.end());
  const std::vector<ScenarioResult> results = RunBatch(batch, {threads});

  ColumnAssessment a;
  a.name = column.name;
  a.gains = gains;
  a.variant = variant;
  a.runs = batch.size();
  for (const ScenarioResult& r : results) a.samples += r.samples;
  a.reference = AggregateRuns(batch, results, 0, own_end);
  a.step = is_step ? a.reference : AggregateRuns(batch, results, own_end, step_end);
  if (own_end > 0) a.worst_plant = RunLabel(factory, own.included, a.reference.worst_run);

  const std::size_t points = ExpandSweep(spec.sweep).size();
  const std::size_t curves = own.included.size() * factory.delays().size();
  a.bandwidth = kInf;
  a.peaking_db = -kInf;
  for (std::size_t p = 0; p < curves; ++p) {
    std::vector<double> f, g;
    for (std::size_t k = 0; k < points; ++k) {
      const std::size_t i = step_end + p * points + k;
      f.push_back(batch[i].reference.frequency);
      g.push_back(results[i].diverged ? kNotMeasured : results[i].metrics.fundamental_gain);
      a.peaking_db = std::isnan(g.back()) || std::isnan(a.peaking_db) ? kNotMeasured
                                                                       : std::max(a.peaking_db, 20.0 * std::log10(g.back()));
    }
    const double bw = BandwidthFromSweep(f, g);
    a.bandwidth = std::isnan(bw) || std::isnan(a.bandwidth) ? kNotMeasured : std::min(a.bandwidth, bw);
    if (p == 0 && spec.robustness.include_nominal && !own.included.empty() && own.included.front() == 0)
      a.nominal_bandwidth = bw;
  }
  if (curves == 0) a.bandwidth = a.peaking_db = kNotMeasured;

  if (spec.robustness.include_nominal) a.nominal_bound = own.bounds.front();
  a.worst_bound = {factory.plants()[own.worst].label, own.bounds[own.worst]};
  for (const std::size_t i : own.infeasible) a.infeasible.push_back({factory.plants()[i].label, own.bounds[i]});
  a.excluded = spec.infeasible == InfeasiblePolicy::kExclude;

  const ColumnRequirements& q = column.requirements;
  if (q.max_error_percent)
    a.checks.push_back({"max_error_percent", *q.max_error_percent, a.reference.worst_error_percent, true});
  a.checks.push_back({"max_abs_u", spec.max_abs_u, a.reference.max_abs_u_cmd, true});
  if (q.settling_time)
    a.checks.push_back({"settling_time", *q.settling_time, a.step.worst_settling_time, true});
  if (q.max_overshoot_percent)
    a.checks.push_back({"max_overshoot_percent", *q.max_overshoot_percent, a.step.worst_overshoot_percent, true});
  if (q.min_bandwidth) a.checks.push_back({"min_bandwidth", *q.min_bandwidth, a.bandwidth, false});
  if (q.max_peaking_db) a.checks.push_back({"max_peaking_db", *q.max_peaking_db, a.peaking_db, true});
  if (q.max_velocity_estimate_error_percent)
    a.checks.push_back({"max_velocity_estimate_error_percent", *q.max_velocity_estimate_error_percent,
                        a.reference.worst_velocity_estimate_rms_percent, true});
  // A plant no controller can track under U fails the column unless the spec excludes it.
  if (!a.excluded && !a.infeasible.empty())
    a.checks.push_back({"feasibility_bound", spec.saturation, a.worst_bound.bound, true});
  a.meets = a.reference.finite() && a.step.diverged == 0;
  for (RequirementCheck& c : a.checks) {
    c.met = !std::isnan(c.achieved) && (c.upper_bound ? c.achieved <= c.required : c.achieved >= c.required);
    a.meets = a.meets && c.met;
  }
  return a;
}

nlohmann::json FeasibilityToJson(const ColumnAssessment& a, double saturation) {
  nlohmann::json infeasible = nlohmann::json::array();
  for (const PlantBound& p : a.infeasible) infeasible.push_back({{"plant", p.plant}, {"bound_V", p.bound}});
  return {{"saturation_V", saturation},
          {"nominal_bound_V", NumberOrNull(a.nominal_bound)},
          {"worst_bound_V", NumberOrNull(a.worst_bound.bound)},
          {"worst_bound_plant", a.worst_bound.plant},
          {"infeasible_plants", infeasible},
          {"policy", a.excluded ? "exclude" : "error"}};
}

nlohmann::json AssessmentToJson(const ColumnAssessment& a) {
  nlohmann::json checks = nlohmann::json::array();
  for (const RequirementCheck& c : a.checks)
    checks.push_back({{"name", c.name},
                      {"required", c.required},
                      {"achieved", NumberOrNull(c.achieved)},
                      {"bound", c.upper_bound ? "upper" : "lower"},
                      {"met", c.met}});
  return {{"scope", "worst case over the robust set"},
          {"reference", AggregateToJson(a.reference)},
          {"worst_plant", a.worst_plant},
          {"step_test", AggregateToJson(a.step)},
          {"peaking_db", NumberOrNull(a.peaking_db)},
          {"bandwidth_hz", NumberOrNull(a.bandwidth)},
          {"bandwidth_above_sweep", std::isinf(a.bandwidth) && a.bandwidth > 0.0},
          {"nominal_bandwidth_hz", NumberOrNull(a.nominal_bandwidth)},
          {"requirements", checks},
          {"meets_requirements", a.meets}};
}

}  // namespace piezotune
