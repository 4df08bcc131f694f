#include "piezotune/tuning/assessment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/sim/parallel.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

nlohmann::json AggregateToJson(const AggregateMetrics& m) {
  return {
      {"runs", m.runs},
      {"diverged", m.diverged},
      {"worst_error_percent", NumberOrNull(m.worst_error_percent)},
      {"mean_error_percent", NumberOrNull(m.mean_error_percent)},
      {"max_abs_u_cmd_V", m.max_abs_u_cmd},
      {"u_cmd_range_V",
       nlohmann::json::array({NumberOrNull(m.min_u_cmd), NumberOrNull(m.max_u_cmd)})},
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
    if (c.name != "max_abs_u" && c.name != "u_range_excess") s = std::max(s, c.ratio());
  return s;
}

std::string RunLabel(const ScenarioFactory& factory, const std::vector<std::size_t>& plants,
                     std::size_t run) {
  const std::size_t per_plant = factory.runs_per_plant();
  const std::size_t p = plants.at(run / per_plant);
  const std::size_t delay = (run % per_plant) / static_cast<std::size_t>(factory.noise_seeds());
  return factory.plants().at(p).label + ", delay " + std::to_string(factory.delays().at(delay));
}

namespace {

// What one plant, or the whole set, achieves: the inputs of the requirement checks.
struct Achieved {
  AggregateMetrics reference, step;
  double bandwidth = kNotMeasured, peaking_db = kNotMeasured;
  double bound = kNotMeasured;   // feasibility bound of the column's reference [V]
  double excess = kNotMeasured;  // volts by which that bound leaves U [V]
};

// The column's checks, in one order for the whole set and for each plant. The bound is
// checked when the spec keeps infeasible plants in (they then fail the column).
std::vector<RequirementCheck> MakeChecks(const TuningSpec& spec, const ColumnRequirements& q,
                                         const Achieved& m, bool check_bound) {
  std::vector<RequirementCheck> checks;
  if (q.max_error_percent)
    checks.push_back(
        {"max_error_percent", *q.max_error_percent, m.reference.worst_error_percent, true});
  if (spec.u_range.symmetric())
    checks.push_back({"max_abs_u", spec.u_range.max, m.reference.max_abs_u_cmd, true});
  else
    checks.push_back({"u_range_excess", 0.0, m.reference.range_excess(spec.u_range), true});
  if (q.settling_time)
    checks.push_back({"settling_time", *q.settling_time, m.step.worst_settling_time, true});
  if (q.max_overshoot_percent)
    checks.push_back(
        {"max_overshoot_percent", *q.max_overshoot_percent, m.step.worst_overshoot_percent, true});
  if (q.min_bandwidth) checks.push_back({"min_bandwidth", *q.min_bandwidth, m.bandwidth, false});
  if (q.max_peaking_db) checks.push_back({"max_peaking_db", *q.max_peaking_db, m.peaking_db, true});
  if (q.max_velocity_estimate_error_percent)
    checks.push_back({"max_velocity_estimate_error_percent", *q.max_velocity_estimate_error_percent,
                      m.reference.worst_velocity_estimate_rms_percent, true});
  if (check_bound && spec.saturation.symmetric())
    checks.push_back({"feasibility_bound", spec.saturation.max, m.bound, true});
  else if (check_bound)
    checks.push_back({"feasibility_excess", 0.0, m.excess, true});
  for (RequirementCheck& c : checks)
    c.met = !std::isnan(c.achieved) &&
            (c.upper_bound ? c.achieved <= c.required : c.achieved >= c.required);
  return checks;
}

// Bandwidth (the lowest over the curves) and peaking (the highest gain) of sweep curves.
struct SweepExtremes {
  double bandwidth = kInf, peaking_db = -kInf;
  bool any = false;
  // Adds one curve; returns its bandwidth.
  double Add(const std::vector<double>& f, const std::vector<double>& g) {
    any = true;
    for (const double gain : g)
      peaking_db = std::isnan(gain) || std::isnan(peaking_db)
                       ? kNotMeasured
                       : std::max(peaking_db, 20.0 * std::log10(gain));
    const double bw = BandwidthFromSweep(f, g);
    bandwidth = std::isnan(bw) || std::isnan(bandwidth) ? kNotMeasured : std::min(bandwidth, bw);
    return bw;
  }
  // The extremes of another set of curves, as if added here (min and max: any order).
  void Merge(const SweepExtremes& o) {
    if (!o.any) return;
    any = true;
    peaking_db = std::isnan(o.peaking_db) || std::isnan(peaking_db)
                     ? kNotMeasured
                     : std::max(peaking_db, o.peaking_db);
    bandwidth = std::isnan(o.bandwidth) || std::isnan(bandwidth) ? kNotMeasured
                                                                 : std::min(bandwidth, o.bandwidth);
  }
  double Bandwidth() const { return any ? bandwidth : kNotMeasured; }
  double Peaking() const { return any ? peaking_db : kNotMeasured; }
};

// The time after which a run's |x - xd| stays within `bound` [m]: t_k+1 of the last sample
// k outside it (0 if none is), +inf when the last sample is outside or the run diverged.
class ErrorConvergence final : public TraceSink {
 public:
  explicit ErrorConvergence(double bound) : bound_(bound) {}
  void Append(const TraceRow& row) override {
    last_ = row.t;
    if (!(std::abs(row.x - row.xd) <= bound_)) outside_ = row.t, any_ = true;
  }
  double Time(const ScenarioResult& result, double ts) const {
    if (result.diverged || (any_ && outside_ == last_)) return kInf;
    return any_ ? outside_ + ts : 0.0;
  }

 private:
  double bound_, last_ = 0.0, outside_ = 0.0;
  bool any_ = false;
};

// The worst ErrorConvergence over the runs, each run again with the sink (the batch runner
// keeps no per-sample rows).
double WorstErrorConvergence(const std::vector<Scenario>& runs, double percent, int threads) {
  std::vector<double> times(runs.size(), 0.0);
  ParallelFor(runs.size(), threads, [&](std::size_t i) {
    ErrorConvergence sink(percent / 100.0 * runs[i].reference.scale());
    const ScenarioResult r = SimulateScenario(runs[i], &sink);
    times[i] = sink.Time(r, runs[i].sample_time);
  });
  double worst = 0.0;
  for (const double t : times) worst = std::max(worst, t);
  return worst;
}

double MisalignmentFloor(const Signal& reference, const Variant& variant,
                         const std::vector<int>& delays, double ts) {
  if (!reference.periodic() || delays.empty()) return kNotMeasured;
  double worst = 0.0;
  for (const int d : delays)
    worst = std::max(worst, std::abs(static_cast<double>(d) - variant.feedback_shift()));
  return 200.0 * std::abs(std::sin(std::numbers::pi * reference.frequency * worst * ts));
}

// One column's assessment, built part by part: the plants in parts of kPlantsPerBatch (one
// RunBatch each), so that memory stays bounded for any robust set; the runs are aggregated
// in the order of one whole batch, and each plant is checked on its own too.
class ColumnAssessor {
 public:
  ColumnAssessor(const TuningSpec& spec, const ScenarioFactory& factory, const SpecColumn& column,
                 const GainSet& gains, const Variant& variant, int threads, AssessmentScope scope)
      : spec_(spec),
        factory_(factory),
        column_(column),
        variant_(variant),
        gains_(gains),
        threads_(threads),
        is_step_(column.reference.kind == SignalKind::kStep),
        own_(factory.Feasibility(column.reference)),
        step_feasibility_(factory.Feasibility(spec.step_test)),
        step_plants_(is_step_ ? own_.included : step_feasibility_.included),
        per_plant_(factory.runs_per_plant()),
        verdict_only_(scope == AssessmentScope::kVerdict),
        points_(verdict_only_ && !column.requirements.min_bandwidth &&
                        !column.requirements.max_peaking_db
                    ? 0
                    : ExpandSweep(spec.sweep).size()),
        delays_(factory.delays().size()),
        q_(column.requirements) {
    a_.name = column.name;
    a_.gains = gains;
    a_.variant = variant;
    a_.excluded = spec.infeasible == InfeasiblePolicy::kExclude;
    check_bound_ = !a_.excluded && !own_.infeasible.empty();
    if (q_.max_error_percent) a_.error_convergence = 0.0;
    a_.misalignment_floor =
        MisalignmentFloor(column.reference, variant, factory.delays(), spec.sample_time);
  }

  ColumnAssessment Assess() {
    for (std::size_t lo = 0; lo < factory_.plants().size(); lo += kPlantsPerBatch) RunPart(lo);
    return Finish();
  }

 private:
  // The plants of [lo, lo + kPlantsPerBatch): the column's runs, the step test's (for a
  // sine column) and the sweep's, in one batch.
  void RunPart(std::size_t lo) {
    const std::size_t hi = std::min(factory_.plants().size(), lo + kPlantsPerBatch);
    auto part = [&](const std::vector<std::size_t>& plants, std::size_t at) {
      std::vector<std::size_t> out;
      for (; at < plants.size() && plants[at] < hi; ++at) out.push_back(plants[at]);
      return out;
    };
    const std::vector<std::size_t> own_part = part(own_.included, own_at_);
    const std::vector<std::size_t> step_part =
        is_step_ ? std::vector<std::size_t>{} : part(step_plants_, step_at_);
    std::vector<Scenario> batch = factory_.Robust(column_.reference, variant_, gains_, own_part);
    const std::size_t own_end = batch.size();
    const auto step_runs = factory_.Robust(spec_.step_test, variant_, gains_, step_part);
    batch.insert(batch.end(), step_runs.begin(), step_runs.end());
    const std::size_t step_end = batch.size();
    if (points_ > 0) {
      const auto sweep = factory_.Sweep(spec_.sweep, true, variant_, gains_, own_part);
      batch.insert(batch.end(), sweep.begin(), sweep.end());
    }
    if (batch.empty()) return;
    const std::vector<ScenarioResult> results = RunBatch(batch, {threads_});
    if (q_.max_error_percent && !verdict_only_)
      a_.error_convergence =
          std::max(a_.error_convergence,
                   WorstErrorConvergence(
                       {batch.begin(), batch.begin() + static_cast<std::ptrdiff_t>(own_end)},
                       *q_.max_error_percent, threads_));
    a_.runs += batch.size();
    for (const ScenarioResult& r : results) a_.samples += r.samples;
    for (std::size_t i = 0; i < own_end; ++i)
      reference_.Add(batch[i], results[i], own_at_ * per_plant_ + i);
    for (std::size_t i = own_end; i < step_end; ++i)
      step_.Add(batch[i], results[i], step_at_ * per_plant_ + (i - own_end));
    const Part p{batch, results, own_part, step_part, own_end, step_end};
    for (std::size_t k = 0; k < own_part.size(); ++k) CountPlant(p, k);
    own_at_ += own_part.size();
    step_at_ += step_part.size();
  }

  struct Part {
    const std::vector<Scenario>& batch;
    const std::vector<ScenarioResult>& results;
    const std::vector<std::size_t>& own_part;
    const std::vector<std::size_t>& step_part;
    std::size_t own_end, step_end;
  };

  // Plant k of a part, alone: what it achieves, whether it meets each requirement.
  void CountPlant(const Part& p, std::size_t k) {
    Achieved plant;
    RunAggregator own_runs;
    for (std::size_t i = k * per_plant_; i < (k + 1) * per_plant_; ++i)
      own_runs.Add(p.batch[i], p.results[i], i);
    plant.reference = own_runs.Result();
    plant.bound = own_.bounds[p.own_part[k]].peak_voltage;
    plant.excess = own_.excess[p.own_part[k]];
    if (is_step_) {
      plant.step = plant.reference;
    } else {
      const auto at = std::find(p.step_part.begin(), p.step_part.end(), p.own_part[k]);
      if (at != p.step_part.end()) {
        RunAggregator step_runs_of_plant;
        const std::size_t first =
            p.own_end + static_cast<std::size_t>(at - p.step_part.begin()) * per_plant_;
        for (std::size_t i = first; i < first + per_plant_; ++i)
          step_runs_of_plant.Add(p.batch[i], p.results[i], i);
        plant.step = step_runs_of_plant.Result();
      }
    }
    SweepExtremes sweep_of_plant;
    for (std::size_t d = 0; d < delays_ && points_ > 0; ++d) {
      std::vector<double> f, g;
      for (std::size_t j = 0; j < points_; ++j) {
        const std::size_t i = p.step_end + (k * delays_ + d) * points_ + j;
        f.push_back(p.batch[i].reference.frequency);
        g.push_back(p.results[i].diverged ? kNotMeasured : p.results[i].metrics.fundamental_gain);
      }
      const double bw = sweep_of_plant.Add(f, g);
      if (d == 0 && p.own_part[k] == 0 && spec_.robustness.include_nominal)
        a_.nominal_bandwidth = bw;
    }
    sweep_all_.Merge(sweep_of_plant);
    plant.bandwidth = points_ > 0 ? sweep_of_plant.Bandwidth() : kNotMeasured;
    plant.peaking_db = points_ > 0 ? sweep_of_plant.Peaking() : kNotMeasured;
    const std::vector<RequirementCheck> checks = MakeChecks(spec_, q_, plant, check_bound_);
    plants_measured_.resize(checks.size(), 0);
    plants_met_.resize(checks.size(), 0);
    worst_ratio_.resize(checks.size(), -kInf);
    worst_label_.resize(checks.size());
    for (std::size_t c = 0; c < checks.size(); ++c) {
      plants_measured_[c] += !std::isnan(checks[c].achieved);
      plants_met_[c] += checks[c].met;
      const double ratio = checks[c].ratio();
      if (ratio > worst_ratio_[c]) {
        worst_ratio_[c] = ratio;
        worst_label_[c] = factory_.plants()[p.own_part[k]].label;
      }
    }
  }

  // The whole set: its achieved values, bounds and checks.
  ColumnAssessment Finish() {
    Achieved whole;
    whole.reference = reference_.Result();
    whole.step = is_step_ ? whole.reference : step_.Result();
    whole.bandwidth = points_ > 0 ? sweep_all_.Bandwidth() : kNotMeasured;
    whole.peaking_db = points_ > 0 ? sweep_all_.Peaking() : kNotMeasured;
    whole.bound = own_.bounds.empty() ? kNotMeasured : own_.bounds[own_.worst].peak_voltage;
    whole.excess = own_.bounds.empty() ? kNotMeasured : own_.excess[own_.worst];
    a_.reference = whole.reference;
    a_.step = whole.step;
    if (!own_.included.empty())
      a_.worst_plant = RunLabel(factory_, own_.included, a_.reference.worst_run);
    if (!is_step_ && !step_plants_.empty())
      a_.step_worst_plant = RunLabel(factory_, step_plants_, a_.step.worst_run);
    a_.bandwidth = whole.bandwidth;
    a_.peaking_db = whole.peaking_db;
    auto plant_bound = [&](std::size_t i) {
      const FeasibilityBound& b = own_.bounds[i];
      return PlantBound{factory_.plants()[i].label, b.peak_voltage, b.min_voltage, b.max_voltage};
    };
    if (spec_.robustness.include_nominal) a_.nominal_bound = own_.bounds.front().peak_voltage;
    a_.worst_bound = plant_bound(own_.worst);
    for (const std::size_t i : own_.infeasible) a_.infeasible.push_back(plant_bound(i));
    a_.checks = MakeChecks(spec_, q_, whole, check_bound_);
    a_.meets = a_.reference.finite() && a_.step.diverged == 0;
    for (std::size_t c = 0; c < a_.checks.size(); ++c) {
      a_.meets = a_.meets && a_.checks[c].met;
      a_.checks[c].plants = c < plants_measured_.size() ? plants_measured_[c] : 0;
      a_.checks[c].plants_met = c < plants_met_.size() ? plants_met_[c] : 0;
      a_.checks[c].worst_plant = a_.checks[c].name == "max_error_percent" ? a_.worst_plant
                                 : c < worst_label_.size()                ? worst_label_[c]
                                                                          : "";
    }
    return a_;
  }

  const TuningSpec& spec_;
  const ScenarioFactory& factory_;
  const SpecColumn& column_;
  const Variant& variant_;
  const GainSet& gains_;
  const int threads_;
  const bool is_step_;
  const ReferenceFeasibility own_, step_feasibility_;
  const std::vector<std::size_t>& step_plants_;
  const std::size_t per_plant_;
  const bool verdict_only_;
  const std::size_t points_, delays_;
  const ColumnRequirements& q_;
  bool check_bound_ = false;
  ColumnAssessment a_;
  RunAggregator reference_, step_;
  SweepExtremes sweep_all_;
  std::vector<int> plants_measured_, plants_met_;
  std::vector<double> worst_ratio_;  // per check: the highest ratio of a plant, and its label
  std::vector<std::string> worst_label_;
  std::size_t own_at_ = 0, step_at_ = 0;  // positions in own_.included and step_plants_
};

}  // namespace

ColumnAssessment AssessColumn(const TuningSpec& spec, const ScenarioFactory& factory,
                              const SpecColumn& column, const GainSet& gains,
                              const Variant& variant, int threads, AssessmentScope scope) {
  return ColumnAssessor(spec, factory, column, gains, variant, threads, scope).Assess();
}

nlohmann::json FeasibilityToJson(const ColumnAssessment& a, const VoltageRange& saturation) {
  // A range other than +-U needs the signed extremes too: the peak alone does not decide.
  const bool range = !saturation.symmetric();
  auto needs = [](const PlantBound& p) {
    return nlohmann::json::array({NumberOrNull(p.min_voltage), NumberOrNull(p.max_voltage)});
  };
  nlohmann::json infeasible = nlohmann::json::array();
  for (const PlantBound& p : a.infeasible) {
    nlohmann::json entry = {{"plant", p.plant}, {"bound_V", p.bound}};
    if (range) entry["needs_V"] = needs(p);
    infeasible.push_back(entry);
  }
  nlohmann::json out = {{"saturation_V", VoltageRangeJson(saturation)},
                        {"nominal_bound_V", NumberOrNull(a.nominal_bound)},
                        {"worst_bound_V", NumberOrNull(a.worst_bound.bound)},
                        {"worst_bound_plant", a.worst_bound.plant},
                        {"infeasible_plants", infeasible},
                        {"policy", a.excluded ? "exclude" : "error"}};
  if (range) out["worst_needs_V"] = needs(a.worst_bound);
  return out;
}

nlohmann::json AssessmentToJson(const ColumnAssessment& a) {
  nlohmann::json checks = nlohmann::json::array();
  for (const RequirementCheck& c : a.checks)
    checks.push_back({{"name", c.name},
                      {"required", c.required},
                      {"achieved", NumberOrNull(c.achieved)},
                      {"bound", c.upper_bound ? "upper" : "lower"},
                      {"met", c.met},
                      {"plants", c.plants},
                      {"plants_meeting", c.plants_met}});
  return {{"scope", "worst case over the robust set"},
          {"reference", AggregateToJson(a.reference)},
          {"worst_plant", a.worst_plant},
          {"step_test", AggregateToJson(a.step)},
          {"peaking_db", NumberOrNull(a.peaking_db)},
          {"bandwidth_hz", NumberOrNull(a.bandwidth)},
          {"bandwidth_above_sweep", std::isinf(a.bandwidth) && a.bandwidth > 0.0},
          {"nominal_bandwidth_hz", NumberOrNull(a.nominal_bandwidth)},
          {"error_convergence_s", NumberOrNull(a.error_convergence)},
          {"misalignment_floor_percent", NumberOrNull(a.misalignment_floor)},
          {"requirements", checks},
          {"meets_requirements", a.meets}};
}

}  // namespace piezotune
