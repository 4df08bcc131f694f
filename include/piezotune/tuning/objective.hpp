#pragma once
// One objective evaluation of the tuner = ONE RunBatch call over a column's scenario
// set (docs/design.md "Tuning"): the column's reference on every plant and noise seed of the
// robust set (plus, when the column's objective weighs bandwidth, a harmonic sweep on
// the nominal plant in the same batch).
//
//   cost = w_error*E + w_observer*O[ms] + w_settling*S[ms] + w_overshoot*P[%]
//          + w_voltage*100*max|u_cmd|/U_max
//          + w_bandwidth*100*max(0, required/achieved - 1)
// with E the steady-state error ScenarioMetrics::max_error_percent, O the observer
// convergence time, S the 2% settling time and P the overshoot, each aggregated over the robust set
// as the spec says (worst case or mean); a run that never settles or never converges
// counts its whole run length.
//   violation = max over runs of max|u_cmd| / U_max - 1     (feasible iff <= 0)
//               (a range [u_min, u_max]: the volts u_cmd leaves it by / its half-width)
//               and, for a column with a step reference and max_overshoot_percent P_max,
//               max over runs of overshoot / P_max - 1 (overshoot / 100 % if P_max = 0)
// The hard constraint |u_cmd| <= U_max is left to the optimiser (never clamped). A
// diverged run or a non-finite metric makes the point infeasible with violation
// kDivergedViolation and cost kInfeasibleCost, never an exception.

#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "piezotune/sim/batch.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune {

inline constexpr double kInfeasibleCost = 1e4;     // cost of a diverged point [cost units]
inline constexpr double kDivergedViolation = 1e2;  // violation of a diverged point [-]
inline constexpr double kMaxErrorForCost = 1e4;    // errors above this are capped [%]

// Metrics of one set of runs, aggregated.
struct AggregateMetrics {
  int runs = 0, diverged = 0;
  double worst_error_percent = kNotMeasured;  // max over runs [%]
  double mean_error_percent = kNotMeasured;   // [%]
  double max_abs_u_cmd = 0.0;                 // max over runs [V]
  double min_u_cmd =
      std::numeric_limits<double>::infinity();  // signed extremes of u_cmd over runs [V]
  double max_u_cmd = -std::numeric_limits<double>::infinity();
  // Volts by which u_cmd left `range` (<= 0: it stayed inside).
  double range_excess(const VoltageRange& range) const {
    return range.excess(min_u_cmd, max_u_cmd);
  }
  double worst_settling_time = kNotMeasured;         // [s], +inf if a run never settles
  double mean_settling_time = kNotMeasured;          // [s]
  double worst_overshoot_percent = kNotMeasured;     // [%]
  double mean_overshoot_percent = kNotMeasured;      // [%]
  double worst_observer_convergence = kNotMeasured;  // [s], +inf if never
  double mean_observer_convergence = kNotMeasured;   // [s]
  // Steady-state RMS of x1_hat - x [% of scale] and x2_hat - (x_{k+1}-x_k)/Ts [% of the
  // peak reference rate], worst over the runs.
  double worst_position_estimate_rms_percent = kNotMeasured;
  double worst_velocity_estimate_rms_percent = kNotMeasured;
  std::size_t worst_run = 0;  // index of the run with the largest error (or the first diverged)
  bool finite() const { return runs > 0 && diverged == 0; }
};

// Each field of AggregateMetrics once, as f(name, field) (const or not): the checkpoint's
// encoding (tuning/checkpoint.hpp) is derived from it.
template <class Metrics, class F>
void VisitFields(Metrics& m, F&& f) {
  f("runs", m.runs);
  f("diverged", m.diverged);
  f("worst_error_percent", m.worst_error_percent);
  f("mean_error_percent", m.mean_error_percent);
  f("max_abs_u_cmd", m.max_abs_u_cmd);
  f("min_u_cmd", m.min_u_cmd);
  f("max_u_cmd", m.max_u_cmd);
  f("worst_settling_time", m.worst_settling_time);
  f("mean_settling_time", m.mean_settling_time);
  f("worst_overshoot_percent", m.worst_overshoot_percent);
  f("mean_overshoot_percent", m.mean_overshoot_percent);
  f("worst_observer_convergence", m.worst_observer_convergence);
  f("mean_observer_convergence", m.mean_observer_convergence);
  f("worst_position_estimate_rms_percent", m.worst_position_estimate_rms_percent);
  f("worst_velocity_estimate_rms_percent", m.worst_velocity_estimate_rms_percent);
  f("worst_run", m.worst_run);
}

// The aggregate of runs added one at a time, in order (a batch in parts: AggregateRuns of
// the whole, bit for bit). `index` is the run's number in the whole (worst_run).
class RunAggregator {
 public:
  void Add(const Scenario& scenario, const ScenarioResult& result, std::size_t index);
  AggregateMetrics Result() const;

 private:
  // Worst and mean of a metric where +inf means "never within the run": the mean
  // counts such a run with its whole length, so it stays finite and comparable.
  struct WorstMean {
    double worst = -std::numeric_limits<double>::infinity(), sum = 0.0;
    int count = 0;
    void Add(double value, double run_length);
    double Worst() const { return count > 0 ? worst : kNotMeasured; }
    double Mean() const { return count > 0 ? sum / count : kNotMeasured; }
  };
  AggregateMetrics a_;
  WorstMean error_, settling_, convergence_, overshoot_, position_estimate_, velocity_estimate_;
};

AggregateMetrics AggregateRuns(const std::vector<Scenario>& scenarios,
                               const std::vector<ScenarioResult>& results, std::size_t begin,
                               std::size_t end);

struct Evaluation {
  double cost = kInfeasibleCost;
  double violation = kDivergedViolation;
  bool feasible = false;  // no divergence, finite metrics and violation <= 0
  AggregateMetrics metrics;
  double nominal_bandwidth = kNotMeasured;  // [Hz], when the objective weighs bandwidth
  double batch_seconds = 0.0;               // wall time inside RunBatch
};

// Each field of Evaluation once (its metrics' through theirs), as f(name, field).
template <class E, class F>
void VisitEvaluationFields(E& e, F&& f) {
  f("cost", e.cost);
  f("violation", e.violation);
  f("feasible", e.feasible);
  VisitFields(e.metrics, f);
  f("nominal_bandwidth", e.nominal_bandwidth);
  f("batch_seconds", e.batch_seconds);
}

// The hard constraints of a column's runs.
struct ColumnConstraints {
  VoltageRange u_range = 10.0;  // u_min <= u_cmd <= u_max (+-U: max |u_cmd| <= U) [V]
  std::optional<double> max_overshoot_percent;  // step references only [%]
};

// A column's hard constraints as the spec sets them: the spec's u_range and, for a column
// whose reference is a step, its max_overshoot_percent.
ColumnConstraints ConstraintsOfColumn(const TuningSpec& spec, const SpecColumn& column);

// One hard constraint on a set of runs: the runs' value against the limit, and its violation
// normalised by the limit (<= 0: met), as the search weighs it (the header's formula).
struct ConstraintCheck {
  enum class Kind {
    kMaxAbsU,    // max |u_cmd| <= U [V] (requirements.max_abs_u)
    kURange,     // u_min <= u_cmd <= u_max (requirements.u_range); achieved: volts outside [V]
    kOvershoot,  // worst overshoot <= max_overshoot_percent [%]
  } kind;
  double limit = 0.0, achieved = 0.0, violation = 0.0;
};

// The constraints that apply to aggregated runs with finite metrics: u_cmd's, then the
// overshoot's when it is constrained and measured.
std::vector<ConstraintCheck> CheckConstraints(const AggregateMetrics& metrics,
                                              const ColumnConstraints& constraints);

// Cost and violation of the runs [begin, end) of a batch, without the bandwidth term
// (which needs the sweep): what Evaluate computes for the column's robust runs, and what
// the worst-case analysis computes for the runs of one plant.
Evaluation ScoreRuns(const std::vector<Scenario>& batch, const std::vector<ScenarioResult>& results,
                     std::size_t begin, std::size_t end, const ObjectiveSpec& objective,
                     const ColumnConstraints& constraints);

class ColumnObjective {
 public:
  // robust: the column's scenarios (gains are replaced on each evaluation); sweep: the
  // nominal sweep scenarios (empty unless the objective weighs bandwidth).
  ColumnObjective(std::vector<Scenario> robust, std::vector<Scenario> sweep,
                  ObjectiveSpec objective, ColumnConstraints constraints, double required_bandwidth,
                  int threads);

  Evaluation Evaluate(const GainSet& gains) const;
  // Several candidates in ONE RunBatch (candidate-major): element i is what Evaluate of
  // candidates[i] gives, bit for bit, except batch_seconds (the batch's wall time, shared).
  std::vector<Evaluation> EvaluateMany(const std::vector<GainSet>& candidates) const;
  const ObjectiveSpec& objective() const { return objective_; }
  const ColumnConstraints& constraints() const { return constraints_; }
  int threads() const { return threads_; }
  std::int64_t samples_per_evaluation() const { return samples_; }
  const std::vector<Scenario>& robust() const { return robust_; }

 private:
  // The evaluation of the candidate whose runs start at batch[first].
  Evaluation Score(const std::vector<Scenario>& batch, const std::vector<ScenarioResult>& results,
                   std::size_t first) const;

  std::vector<Scenario> robust_, sweep_;
  ObjectiveSpec objective_;
  ColumnConstraints constraints_;
  double required_bandwidth_;
  int threads_;
  std::int64_t samples_ = 0;
};

}  // namespace piezotune
