#include "piezotune/tuning/objective.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace piezotune {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kMillisecondsPerSecond = 1e3;
constexpr double kPercent = 100.0;

}  // namespace

void RunAggregator::WorstMean::Add(double value, double run_length) {
  if (std::isnan(value)) return;
  worst = std::max(worst, value);
  sum += std::isinf(value) ? run_length : value;
  ++count;
}

void RunAggregator::Add(const Scenario& scenario, const ScenarioResult& r, std::size_t index) {
  const ScenarioMetrics& m = r.metrics;
  if (a_.runs == 0) a_.worst_run = index;
  ++a_.runs;
  a_.max_abs_u_cmd = std::max(a_.max_abs_u_cmd, m.max_abs_u_cmd);
  a_.min_u_cmd = std::min(a_.min_u_cmd, m.min_u_cmd);
  a_.max_u_cmd = std::max(a_.max_u_cmd, m.max_u_cmd);
  if (r.diverged || !std::isfinite(m.max_error_percent) || !std::isfinite(m.max_abs_u_cmd)) {
    if (a_.diverged == 0) a_.worst_run = index;
    ++a_.diverged;
    return;
  }
  const double length = scenario.run_length();
  if (a_.diverged == 0 && !(m.max_error_percent <= error_.worst)) a_.worst_run = index;
  error_.Add(m.max_error_percent, length);
  position_estimate_.Add(m.observer_position_rms_percent, length);
  velocity_estimate_.Add(m.observer_velocity_rms_percent, length);
  settling_.Add(m.settling_time, length);
  convergence_.Add(m.observer_convergence_time, length);
  overshoot_.Add(m.overshoot_percent, length);
}

AggregateMetrics RunAggregator::Result() const {
  AggregateMetrics a = a_;
  if (a.diverged > 0) {
    a.worst_error_percent = a.mean_error_percent = kInf;
    a.worst_settling_time = a.mean_settling_time = kInf;
    a.worst_observer_convergence = a.mean_observer_convergence = kInf;
    return a;
  }
  a.worst_error_percent = error_.Worst();
  a.mean_error_percent = error_.Mean();
  a.worst_settling_time = settling_.Worst();
  a.mean_settling_time = settling_.Mean();
  a.worst_observer_convergence = convergence_.Worst();
  a.mean_observer_convergence = convergence_.Mean();
  a.worst_overshoot_percent = overshoot_.Worst();
  a.mean_overshoot_percent = overshoot_.Mean();
  a.worst_position_estimate_rms_percent = position_estimate_.Worst();
  a.worst_velocity_estimate_rms_percent = velocity_estimate_.Worst();
  return a;
}

AggregateMetrics AggregateRuns(const std::vector<Scenario>& scenarios,
                               const std::vector<ScenarioResult>& results, std::size_t begin,
                               std::size_t end) {
  RunAggregator aggregator;
  for (std::size_t i = begin; i < end; ++i) aggregator.Add(scenarios[i], results[i], i);
  AggregateMetrics a = aggregator.Result();
  if (a.runs == 0) a.worst_run = begin;
  return a;
}

ColumnConstraints ConstraintsOfColumn(const TuningSpec& spec, const SpecColumn& column) {
  ColumnConstraints c;
  c.u_range = spec.u_range;
  if (column.reference.kind == SignalKind::kStep)
    c.max_overshoot_percent = column.requirements.max_overshoot_percent;
  return c;
}

std::vector<ConstraintCheck> CheckConstraints(const AggregateMetrics& m,
                                              const ColumnConstraints& constraints) {
  const VoltageRange& u = constraints.u_range;
  // +-U: max |u_cmd|/U - 1; a range: the volts outside it over its half-width.
  std::vector<ConstraintCheck> checks;
  if (u.symmetric())
    checks.push_back(
        {ConstraintCheck::Kind::kMaxAbsU, u.max, m.max_abs_u_cmd, m.max_abs_u_cmd / u.max - 1.0});
  else
    checks.push_back({ConstraintCheck::Kind::kURange, 0.0, m.range_excess(u),
                      m.range_excess(u) / (0.5 * (u.max - u.min))});
  if (constraints.max_overshoot_percent && !std::isnan(m.worst_overshoot_percent)) {
    // A zero limit: the overshoot itself, in units of 100 %.
    const double limit = *constraints.max_overshoot_percent;
    const double p = m.worst_overshoot_percent;
    checks.push_back({ConstraintCheck::Kind::kOvershoot, limit, p,
                      limit > 0.0 ? p / limit - 1.0 : p / kPercent});
  }
  return checks;
}

Evaluation ScoreRuns(const std::vector<Scenario>& batch, const std::vector<ScenarioResult>& results,
                     std::size_t begin, std::size_t end, const ObjectiveSpec& objective,
                     const ColumnConstraints& constraints) {
  Evaluation e;
  e.metrics = AggregateRuns(batch, results, begin, end);
  if (!e.metrics.finite() || !std::isfinite(e.metrics.max_abs_u_cmd)) return e;
  const bool worst = objective.aggregate == Aggregate::kWorstCase;
  const AggregateMetrics& m = e.metrics;
  auto finite_or = [](double v, double fallback) { return std::isfinite(v) ? v : fallback; };
  double longest = 0.0;
  for (std::size_t i = begin; i < end; ++i) longest = std::max(longest, batch[i].run_length());
  const ObjectiveWeights& w = objective.weights;
  double cost = 0.0;
  if (w.error > 0.0) {
    const double error = worst ? m.worst_error_percent : m.mean_error_percent;
    cost += w.error * std::min(finite_or(error, kMaxErrorForCost), kMaxErrorForCost);
  }
  if (w.settling_time > 0.0) {
    // Measured on step references only; the term is absent elsewhere.
    const double t = worst ? m.worst_settling_time : m.mean_settling_time;
    if (!std::isnan(t)) cost += w.settling_time * kMillisecondsPerSecond * finite_or(t, longest);
  }
  if (w.observer_convergence > 0.0) {
    // Not measured without a peak reference rate (steps); the term is absent there.
    const double t = worst ? m.worst_observer_convergence : m.mean_observer_convergence;
    if (!std::isnan(t))
      cost += w.observer_convergence * kMillisecondsPerSecond * finite_or(t, longest);
  }
  if (w.overshoot > 0.0) {
    // Measured on step references only; the term is absent elsewhere.
    const double p = worst ? m.worst_overshoot_percent : m.mean_overshoot_percent;
    if (!std::isnan(p)) cost += w.overshoot * p;
  }
  const VoltageRange& u = constraints.u_range;
  if (w.voltage > 0.0) cost += w.voltage * kPercent * m.max_abs_u_cmd / u.scale();
  e.cost = std::min(cost, kInfeasibleCost);
  const std::vector<ConstraintCheck> checks = CheckConstraints(m, constraints);
  double violation = checks.front().violation;  // u_cmd's, always checked
  for (std::size_t i = 1; i < checks.size(); ++i)
    violation = std::max(violation, checks[i].violation);
  e.violation = std::min(violation, kDivergedViolation);
  e.feasible = e.violation <= 0.0;
  return e;
}

ColumnObjective::ColumnObjective(std::vector<Scenario> robust, std::vector<Scenario> sweep,
                                 ObjectiveSpec objective, ColumnConstraints constraints,
                                 double required_bandwidth, int threads)
    : robust_(std::move(robust)),
      sweep_(std::move(sweep)),
      objective_(objective),
      constraints_(constraints),
      required_bandwidth_(required_bandwidth),
      threads_(threads) {
  for (const auto* set : {&robust_, &sweep_})
    for (const Scenario& s : *set) samples_ += s.num_samples();
}

Evaluation ColumnObjective::Evaluate(const GainSet& gains) const {
  return EvaluateMany({gains}).front();
}

std::vector<Evaluation> ColumnObjective::EvaluateMany(
    const std::vector<GainSet>& candidates) const {
  const std::size_t per_candidate = robust_.size() + sweep_.size();
  std::vector<Scenario> batch;
  batch.reserve(candidates.size() * per_candidate);
  for (const GainSet& gains : candidates)
    for (const auto* set : {&robust_, &sweep_})
      for (Scenario s : *set) {
        s.gains = gains;
        batch.push_back(std::move(s));
      }
  const auto start = std::chrono::steady_clock::now();
  const std::vector<ScenarioResult> results = RunBatch(batch, {threads_});
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::vector<Evaluation> out;
  out.reserve(candidates.size());
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    out.push_back(Score(batch, results, c * per_candidate));
    out.back().batch_seconds = seconds / static_cast<double>(candidates.size());
  }
  return out;
}

Evaluation ColumnObjective::Score(const std::vector<Scenario>& batch,
                                  const std::vector<ScenarioResult>& results,
                                  std::size_t first) const {
  const std::size_t sweep_begin = first + robust_.size(), sweep_end = sweep_begin + sweep_.size();
  Evaluation e = ScoreRuns(batch, results, first, sweep_begin, objective_, constraints_);
  e.metrics.worst_run -= first;  // an index into this candidate's runs
  if (sweep_.empty()) return e;
  std::vector<double> frequencies, sweep_gains;
  bool sweep_finite = true;
  for (std::size_t i = sweep_begin; i < sweep_end; ++i) {
    frequencies.push_back(batch[i].reference.frequency);
    const ScenarioResult& r = results[i];
    const double g = r.diverged ? kNotMeasured : r.metrics.fundamental_gain;
    sweep_finite = sweep_finite && std::isfinite(g) && !r.diverged;
    sweep_gains.push_back(g);
  }
  e.nominal_bandwidth = BandwidthFromSweep(frequencies, sweep_gains);
  if (!sweep_finite) {
    e.cost = kInfeasibleCost;
    e.violation = kDivergedViolation;
    e.feasible = false;
    return e;
  }
  const double w = objective_.weights.bandwidth;
  if (w > 0.0 && required_bandwidth_ > 0.0) {
    const double bw = e.nominal_bandwidth;
    const double shortfall =
        bw > 0.0 ? std::max(0.0, required_bandwidth_ / bw - 1.0) : kInfeasibleCost;
    e.cost =
        std::min(e.cost + w * kPercent * std::min(shortfall, kInfeasibleCost), kInfeasibleCost);
  }
  return e;
}

}  // namespace piezotune
