#pragma once
// What a gain-table column achieves in a spec's setting, and whether it meets the
// column's requirements (the numbers `tune` prints and stores, and `verify` checks).
// RunBatch calls per column, kPlantsPerBatch plants each, over: the column's reference on
// the robust set, the spec's step test on the robust set, and the spec's harmonic sweep on
// the robust set
// (every plant at every delay; with "infeasible": "exclude", the plants whose
// feasibility bound for that reference exceeds U are left out and listed).
// Every number is the worst case over the robust set:
//   error      max steady-state error of the column's reference [%]
//   max |u|    max |u_cmd| over the column's reference runs [V] (what the tuner constrains)
//   settling   2% settling time of the step test [s] (a step column: its own runs)
//   bandwidth  the lowest -3 dB frequency over the plants (BandwidthFromSweep) [Hz],
//              +inf when the gain stays above -3 dB up to the sweep's last frequency
//   peaking    the largest fundamental gain of the sweep over the plants [dB]
//   velocity estimate  steady-state RMS of x2_hat - (x_{k+1}-x_k)/Ts [% of peak rate]
// The step test and the sweep show what the column's gains do on other references;
// only the requirements the spec gives the column are checked.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "piezotune/tuning/objective.hpp"
#include "piezotune/tuning/scenario_set.hpp"

namespace piezotune {

struct RequirementCheck {
  // "max_error_percent", "max_abs_u" (or "u_range_excess" [V], required 0, for a range
  // that is not +-U), "settling_time", "max_overshoot_percent", "min_bandwidth"
  std::string name;
  double required = 0.0;
  double achieved = kNotMeasured;
  bool upper_bound = true;  // achieved <= required (else achieved >= required)
  bool met = false;
  // Plants of the robust set where the check is measured, and of those, how many meet it
  // on their own (every delay and noise seed of the plant): the share of the set that a
  // worst case hides.
  int plants = 0, plants_met = 0;
  // The plant farthest from the requirement (the highest ratio; the error's: with its delay).
  std::string worst_plant{};
  // achieved/required for upper bounds, required/achieved for lower bounds: <= 1 meets.
  double ratio() const;
};

// A plant of the robust set and its feasibility bound for a reference.
struct PlantBound {
  std::string plant;
  double bound = 0.0;                           // peak |u| [V]
  double min_voltage = 0.0, max_voltage = 0.0;  // the range it needs [V]
};

struct ColumnAssessment {
  std::string name;
  GainSet gains;
  Variant variant;
  AggregateMetrics reference;               // the column's own reference, robust set
  AggregateMetrics step;                    // the step test, robust set
  std::string worst_plant;                  // plant and delay of the largest reference error
  std::string step_worst_plant;             // of the step test's (a sine column's; first diverged)
  double bandwidth = kNotMeasured;          // worst over the robust set [Hz]
  double nominal_bandwidth = kNotMeasured;  // nominal plant [Hz]
  double peaking_db = kNotMeasured;         // max sweep gain over the robust set [dB]
  // The time after which |x - xd| stays within the column's max_error_percent, worst over
  // the robust set [s] (+inf: a run never stays within it); measured only with that requirement.
  double error_convergence = kNotMeasured;
  // A sine column's floor for any controller aligned to one compensated delay d_c: the error
  // a pure misalignment of max |d - d_c| samples over the set's delays leaves,
  // 2 sin(pi f |d - d_c| Ts) in % of the amplitude (docs/design.md "The internal model of the
  // period").
  double misalignment_floor = kNotMeasured;
  // Feasibility bound of the column's reference: nominal, the worst plant, and the
  // plants above U (excluded from the runs with "infeasible": "exclude").
  double nominal_bound = kNotMeasured;  // [V]
  PlantBound worst_bound;
  std::vector<PlantBound> infeasible;
  bool excluded = false;     // the infeasible plants were left out
  std::size_t runs = 0;      // closed-loop runs simulated for this assessment
  std::int64_t samples = 0;  // controller samples simulated (diverged runs stop early)
  std::vector<RequirementCheck> checks;
  bool meets = false;  // every check met (and nothing diverged)
  // Max ratio over the checks other than max_abs_u/u_range_excess (the hard constraint, counted in
  // `meets`); 0 without such checks; +inf if any run diverged.
  double score() const;
};

// Plants per RunBatch of an assessment: memory stays bounded for any robust set (a
// covariance set of 10,000 draws runs 40 batches per column).
inline constexpr std::size_t kPlantsPerBatch = 256;

// kFull: everything above. kVerdict: only the runs the checks and `meets` read (no sweep
// unless a requirement reads it, no error convergence): the margins' evaluations
// (tuning/margins.hpp), whose checks and `meets` equal kFull's.
enum class AssessmentScope { kFull, kVerdict };

ColumnAssessment AssessColumn(const TuningSpec& spec, const ScenarioFactory& factory,
                              const SpecColumn& column, const GainSet& gains,
                              const Variant& variant, int threads,
                              AssessmentScope scope = AssessmentScope::kFull);

nlohmann::json AssessmentToJson(const ColumnAssessment& assessment);
// The feasibility part of an assessment, as stored in a gain table's column.
nlohmann::json FeasibilityToJson(const ColumnAssessment& assessment,
                                 const VoltageRange& saturation);

// "plant label, delay d" of run `run` of factory.Robust(reference, ..., plants).
std::string RunLabel(const ScenarioFactory& factory, const std::vector<std::size_t>& plants,
                     std::size_t run);

}  // namespace piezotune
