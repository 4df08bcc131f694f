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

// Worst and mean of a metric where +inf means "never within the run": the mean
// counts such a run with its whole length, so it stays finite and comparable.
struct WorstMean {
  double worst = -kInf, sum = 0.0;
  int count = 0;
  void Add(double value, double run_length) {
    if (std::isnan(value)) return;
    worst = std::max(worst, value);
    sum += std::isinf(value) ? run_length : value;
    ++count;
  }
  double Worst() const { return count > 0 ? worst : kNotMeasured; }
  double Mean() const { return count > 0 ? sum / count : kNotMeasured; }
};

}  // namespace

AggregateMetrics AggregateRuns(const std::vector<Scenario>& scenarios,
                               const std::vector<ScenarioResult>& results, std::size_t begin,
                               std::size_t end) {
  AggregateMetrics a;
  WorstMean error, settling, convergence, overshoot;
  for (std::size_t i = begin; i < end; ++i) {
    const ScenarioResult& r = results[i];
    const ScenarioMetrics& m = r.metrics;
    ++a.runs;
    a.max_abs_u_cmd = std::max(a.max_abs_u_cmd, m.max_abs_u_cmd);
    if (r.diverged || !std::isfinite(m.max_error_percent) || !std::isfinite(m.max_abs_u_cmd)) {
      ++a.diverged;
      continue;
    }
    const double length = scenarios[i].duration;
    error.Add(m.max_error_percent, length);
    settling.Add(m.settling_time, length);
    convergence.Add(m.observer_convergence_time, length);
    overshoot.Add(m.overshoot_percent, length);
  }
  if (a.diverged > 0) {
    a.worst_error_percent = a.mean_error_percent = kInf;
    a.worst_settling_time = a.mean_settling_time = kInf;
    a.worst_observer_convergence = a.mean_observer_convergence = kInf;
    return a;
  }
  a.worst_error_percent = error.Worst();
  a.mean_error_percent = error.Mean();
  a.worst_settling_time = settling.Worst();
  a.mean_settling_time = settling.Mean();
  a.worst_observer_convergence = convergence.Worst();
  a.mean_observer_convergence = convergence.Mean();
  a.worst_overshoot_percent = overshoot.Worst();
  a.mean_overshoot_percent = overshoot.Mean();
  return a;
}

ColumnObjective::ColumnObjective(std::vector<Scenario> robust, std::vector<Scenario> sweep,
                                 ObjectiveSpec objective, double u_max, double required_bandwidth,
                                 int threads)
    : robust_(std::move(robust)), sweep_(std::move(sweep)), objective_(objective),
      u_max_(u_max), required_bandwidth_(required_bandwidth), threads_(threads) {
  for (const auto* set : {&robust_, &sweep_})
    for (const Scenario& s : *set) samples_ += s.num_samples();
}

Evaluation ColumnObjective::Evaluate(const GainSet& gains) const {
  std::vector<Scenario> batch;
  batch.reserve(robust_.size() + sweep_.size());
  for (const auto* set : {&robust_, &sweep_})
    for (Scenario s : *set) {
      s.gains = gains;
      batch.push_back(std::move(s));
    }
  const auto start = std::chrono::steady_clock::now();
  const std::vector<ScenarioResult> results = RunBatch(batch, {threads_});
  Evaluation e;
  e.batch_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  e.metrics = AggregateRuns(batch, results, 0, robust_.size());

  bool sweep_finite = true;
  if (!sweep_.empty()) {
    std::vector<double> frequencies, sweep_gains;
    for (std::size_t i = robust_.size(); i < batch.size(); ++i) {
      frequencies.push_back(batch[i].reference.frequency);
      const ScenarioResult& r = results[i];
      const double g = r.diverged ? kNotMeasured : r.metrics.fundamental_gain;
      sweep_finite = sweep_finite && std::isfinite(g) && !r.diverged;
      sweep_gains.push_back(g);
    }
    e.nominal_bandwidth = BandwidthFromSweep(frequencies, sweep_gains);
  }
  if (!e.metrics.finite() || !sweep_finite || !std::isfinite(e.metrics.max_abs_u_cmd)) {
    e.cost = kInfeasibleCost;
    e.violation = kDivergedViolation;
    e.feasible = false;
    return e;
  }
  const bool worst = objective_.aggregate == Aggregate::kWorstCase;
  const AggregateMetrics& m = e.metrics;
  auto finite_or = [](double v, double fallback) { return std::isfinite(v) ? v : fallback; };
  double longest = 0.0;
  for (const Scenario& s : robust_) longest = std::max(longest, s.duration);
  const ObjectiveWeights& w = objective_.weights;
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
    if (!std::isnan(t)) cost += w.observer_convergence * kMillisecondsPerSecond * finite_or(t, longest);
  }
  if (w.overshoot > 0.0) {
    // Measured on step references only; the term is absent elsewhere.
    const double p = worst ? m.worst_overshoot_percent : m.mean_overshoot_percent;
    if (!std::isnan(p)) cost += w.overshoot * p;
  }
  if (w.voltage > 0.0) cost += w.voltage * kPercent * m.max_abs_u_cmd / u_max_;
  if (w.bandwidth > 0.0 && required_bandwidth_ > 0.0) {
    const double bw = e.nominal_bandwidth;
    const double shortfall = bw > 0.0 ? std::max(0.0, required_bandwidth_ / bw - 1.0) : kInfeasibleCost;
    cost += w.bandwidth * kPercent * std::min(shortfall, kInfeasibleCost);
  }
  e.cost = std::min(cost, kInfeasibleCost);
  e.violation = std::min(m.max_abs_u_cmd / u_max_ - 1.0, kDivergedViolation);
  e.feasible = e.violation <= 0.0;
  return e;
}

}  // namespace piezotune
