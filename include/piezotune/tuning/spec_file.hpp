#pragma once
// spec.json, the tuning specification (docs/design.md sections 9 and 10): what `tune` searches
// and what `verify` checks. SI units throughout.
//
//   {"schema": "piezotune.spec", "version": 1,
//    "sample_time": 2e-4, "saturation": 10,                      Ts [s], U [V] or [u_min, u_max]
//    "measurement": {"quantization": 50e-9, "noise_std": 20e-9, "delay": [0, 1]},  [m], [samples]
//                  (delay: one value or a list; every listed delay is in the robust set)
//    "infeasible": "error" | "exclude",     plants whose feasibility bound exceeds U:
//                  exit 1 / tune over the feasible part and record the excluded plants
//    "actuator_gain": 1,                      optional: the amplifier applies k times the
//                  saturated command in every run (WithActuatorGain); the robust set and
//                  its exclusions are those of its plants at k = 1 (the gain margin's setting)
//    "variant": {...},                        as in gains.json (VariantFromJson); absent:
//                                             kDefaultTunedVariant
//    "variant_candidates": [{...}, ...],      optional: overrides of "variant" to search
//    "search_variants": false,                tune all candidates and keep the best
//    "references": [                          one gain-table column each
//      {"name": "1Hz", "reference": "sine:amplitude=5e-05,frequency=1",
//       "requirements": {"max_error_percent": 1},
//       "objective": {...}},                  optional per-column override of "objective"
//      {"name": "step", "reference": "step:height=5e-05,duration=0.1",
//       "requirements": {"settling_time": 7.5e-3, "min_bandwidth": 72},
//       "variant": {...}}],                   optional: this column's own variant, patched
//                                             over "variant" (then no variant search); a
//                                             step column without it in a spec without
//                                             "variant": kDefaultStepVariant
//    "robustness": {"kind": "box", "percent": 10, "parameters": ["a","b","dp","A","B","C"],
//                   "samples": 16, "include_nominal": true, "noise_seeds": 1,
//                   "corners": true},        box: all 2^p corners join the set (p <= 6: 64)
//                  (or "kind": "nominal", or "kind": "covariance" with "samples" and
//                   "scale": the number of standard deviations, drawn from model.json)
//    "objective": {"aggregate": "worst_case" | "mean",
//                  "weights": {"error": 1, "observer_convergence": 0,
//                              "settling_time": 0, "overshoot": 0, "voltage": 0,
//                              "bandwidth": 0}},
//    "bounds": {"beta": [lo, hi], "alpha": [lo, hi], "lambda1": [lo, hi],
//               "lambda2": [lo, hi], "gamma": [lo, hi],      gains (searched in log10)
//               "lambda1_equals_lambda2": false, "theta_max": [lo, hi] | null,
//               "harmonic_gain": [1e-4, 1e2], "harmonic_phase": [-3.14, 3.14]},  [1/s], [rad]
//    "algorithm": {"global": "cmaes", "global_evaluations": 1600, "population": 0, "starts": 8,
//                  "local": "cobyla", "local_evaluations": 150,
//                  "local_step": 0.3, "xtol": 1e-3},          log10 units
//    "analysis": {"rounds": 3, "initial_plants": 3, "significance": 0.05,
//                 "search_evaluations": 40},  worst-case analysis (tuner.hpp)
//    "seed": 1,
//    "start": "center" | "baseline",         where the search starts (see StartPoint)
//    "requirements": {"max_abs_u": 10},       max |u_cmd| over every run [V], or
//                    {"u_range": [0, 10]},     u_min <= u_cmd <= u_max (default: saturation)
//    "sweep": "sweep:from=1,to=1000,points=25,amplitude=5e-05",   bandwidth sweep
//    "step_test": "step:height=5e-05,duration=0.1",   settling of every non-step column
//    "sensitivity_sweep": "sweep:from=1,to=2000,points=30",   frequencies of S and T (optional)
//    "baseline": {"file": "paper_table2.json", "variant": "table" | "spec"}}
//
// Column requirements: max_error_percent (steady-state error of the column's own
// reference, worst case over the robust set), settling_time [s] (2% settling with the
// column's gains of its own reference when that is a step, else of the step test),
// max_overshoot_percent (of that step; also a hard constraint of the tuner on the
// column's own runs when its reference is a step),
// min_bandwidth [Hz] (-3 dB point of the sweep with the column's gains), max_peaking_db
// (the largest gain of that sweep over every plant, in dB) and
// max_velocity_estimate_error_percent (steady-state RMS of x2_hat - (x_{k+1}-x_k)/Ts in %
// of the reference's peak rate). The bandwidth and settling of a column are measured with
// that column's gains; a spec that wants them for steps gives a step column and puts
// the requirements there. Objective weights: cost = error*E[%] +
// observer_convergence*O[ms] + settling_time*S[ms] + overshoot*P[%] + voltage*100*max|u|/U +
// bandwidth*100*max(0, required/achieved - 1), each aggregated over the robust set.

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "piezotune/control/gain_set.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/sim/measurement.hpp"
#include "piezotune/sim/signal.hpp"

namespace piezotune {

inline constexpr const char* kSpecSchema = "piezotune.spec";
inline constexpr int kSpecSchemaVersion = 1;

// The spec's bounds (TuningSpec::Validate states each in its message).
inline constexpr int kMaxEvaluations = 1000000;  // per stage and column, also the population
inline constexpr int kMaxStarts = 256;           // lockstep searches per column
inline constexpr int kMaxSamples = 100000;       // robust draws, and plants of an active set
inline constexpr int kMaxNoiseSeeds = 1000;      // sensor-noise realisations per plant
inline constexpr double kMaxBoxPercent = 99.0;   // half width of the box [% of nominal]
inline constexpr double kMinCovarianceScale = 1e-6,
                        kMaxCovarianceScale = 10.0;  // [standard deviations]
inline constexpr int kMaxAnalysisRounds = 100;
inline constexpr double kMaxSignificance = 10.0;
inline constexpr double kMinLocalStep = 1e-6, kMaxLocalStep = 10.0;  // [log10 units]
inline constexpr double kMaxXtol = 1.0;                              // [log10 units]
inline constexpr double kMaxSensitivityDb = 40.0;  // max_sensitivity_db: |S| <= 100
inline constexpr double kMaxPeakingDb = 1000.0;    // |max_peaking_db|
inline constexpr double kMinActuatorGain = 1e-3, kMaxActuatorGain = 1e3;  // actuator_gain [-]
// The parameters a box may perturb.
inline constexpr const char* kBoxParameters[] = {"a", "b", "dp", "A", "B", "C"};

enum class Aggregate { kWorstCase, kMean };
enum class RobustnessKind { kNominal, kBox, kCovariance };
// Global stages: isres and orig_direct_l take the |u| constraint natively; direct_l,
// crs2 and mlsl_lds run inside an augmented Lagrangian (NLopt AUGLAG).
// multistart: `starts` local searches (the local algorithm) from a Latin hypercube of the
// log-gain box (and the baseline), run in lockstep so that each round of theirs is one
// simulator batch of all their points (tuner.hpp).
// cmaes: `starts` CMA-ES instances (population `population`, 0: 4 + 3 ln n) with IPOP
// restarts, in lockstep: one batch per generation of all of them.
enum class GlobalAlgorithm {
  kNone,
  kIsres,
  kOrigDirectL,
  kDirectL,
  kCrs2,
  kMlslLds,
  kMultistart,
  kCmaes
};
// Local polish: cobyla natively; bobyqa, sbplx, neldermead inside AUGLAG.
enum class LocalAlgorithm { kNone, kCobyla, kBobyqa, kSbplx, kNelderMead };

std::string ToString(Aggregate v);
std::string ToString(RobustnessKind v);
std::string ToString(GlobalAlgorithm v);
std::string ToString(LocalAlgorithm v);

struct ObjectiveWeights {
  double error = 1.0;                 // per % of steady-state error
  double observer_convergence = 0.0;  // per ms of observer convergence
  double settling_time = 0.0;         // per ms of 2% settling (step references)
  double overshoot = 0.0;             // per % of overshoot (step references)
  double voltage = 0.0;               // per % of U used by max |u_cmd|
  double bandwidth = 0.0;             // per % of bandwidth missing (nominal sweep)
};

template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, ObjectiveWeights>&&...) void VisitFields(F&& f,
                                                                                         P&... p) {
  f("error", p.error...);
  f("observer_convergence", p.observer_convergence...);
  f("settling_time", p.settling_time...);
  f("overshoot", p.overshoot...);
  f("voltage", p.voltage...);
  f("bandwidth", p.bandwidth...);
}

struct ObjectiveSpec {
  Aggregate aggregate = Aggregate::kWorstCase;
  ObjectiveWeights weights;
};

struct ColumnRequirements {
  std::optional<double> max_error_percent;                    // [%]
  std::optional<double> settling_time;                        // [s]
  std::optional<double> max_overshoot_percent;                // [%]
  std::optional<double> min_bandwidth;                        // [Hz]
  std::optional<double> max_peaking_db;                       // [dB]
  std::optional<double> max_velocity_estimate_error_percent;  // [%]
  // The margins (tuning/margins.hpp) a column must have: extra delay [samples], the
  // actuator gain's range [dB] both ways, the uncertainty box's scale [-], sensor noise [m].
  std::optional<double> min_delay_margin_samples;
  std::optional<double> min_gain_margin_db;
  std::optional<double> min_uncertainty_scale;
  std::optional<double> min_noise_std;
  // The peak of the loop's sensitivity |S| over the frequencies, both amplitudes and the
  // robust set (tuning/sensitivity.hpp) [dB].
  std::optional<double> max_sensitivity_db;
  bool empty() const;       // no requirement set
  bool any_margin() const;  // a margin is required
};

template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, ColumnRequirements>&&...) void VisitFields(
    F&& f, P&... p) {
  f("max_error_percent", p.max_error_percent...);
  f("settling_time", p.settling_time...);
  f("max_overshoot_percent", p.max_overshoot_percent...);
  f("min_bandwidth", p.min_bandwidth...);
  f("max_peaking_db", p.max_peaking_db...);
  f("max_velocity_estimate_error_percent", p.max_velocity_estimate_error_percent...);
  f("min_delay_margin_samples", p.min_delay_margin_samples...);
  f("min_gain_margin_db", p.min_gain_margin_db...);
  f("min_uncertainty_scale", p.min_uncertainty_scale...);
  f("min_noise_std", p.min_noise_std...);
  f("max_sensitivity_db", p.max_sensitivity_db...);
}

struct SpecColumn {
  std::string name;
  Signal reference;  // the run length is DefaultDuration(reference)
  ColumnRequirements requirements;
  ObjectiveSpec objective;  // the spec's objective unless overridden
  bool objective_overridden = false;
  std::optional<Variant> variant;  // the column's own variant (no variant search)
};

struct RobustnessSpec {
  RobustnessKind kind = RobustnessKind::kNominal;
  double percent = 0.0;                 // box: half width in % of each nominal value
  std::vector<std::string> parameters;  // box: which of a, b, dp, A, B, C
  int samples = 0;                      // box / covariance draws
  double scale = 1.0;                   // covariance: standard deviations (draws of scale*N(0, P))
  bool include_nominal = true;          // the nominal plant is scenario 0
  int noise_seeds = 1;                  // sensor-noise realisations per plant
  bool corners = true;                  // box: every corner of the box joins the set
};

// What tune does with plants whose feasibility bound exceeds U (sim/feasibility.hpp).
enum class InfeasiblePolicy { kError, kExclude };
std::string ToString(InfeasiblePolicy v);

// The worst-case analysis after a column is tuned (tuner.hpp).
struct AnalysisSpec {
  int rounds = 3;               // analysis + retune rounds at most (0: tune on the whole set)
  int initial_plants = 3;       // hardest plants (highest bound) in the first active set
  double significance = 0.05;   // a plant joins when its cost exceeds the set's by this fraction
  int search_evaluations = 40;  // NLopt evaluations of the box search per round
};

template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, AnalysisSpec>&&...) void VisitFields(F&& f,
                                                                                     P&... p) {
  f("rounds", p.rounds...);
  f("initial_plants", p.initial_plants...);
  f("significance", p.significance...);
  f("search_evaluations", p.search_evaluations...);
}

struct Range {
  double lower = 0.0, upper = 0.0;
};

struct GainBounds {
  Range beta{1e0, 1e6}, alpha{1e1, 1e10}, lambda1{1e0, 1e6}, lambda2{1e0, 1e6}, gamma{1e-4, 1e4};
  bool lambda1_equals_lambda2 = false;
  std::optional<Range> theta_max;  // [m]; unset: no bound (theta_max = inf)
  // The internal model of the period, for a column whose variant has harmonics > 0: its
  // adaptation gain [1/s] (log10) and each harmonic's phase [rad] (linear). Unset: the defaults.
  std::optional<Range> harmonic_gain, harmonic_phase;
  Range harmonic_gain_or_default() const { return harmonic_gain.value_or(Range{1e-4, 1e2}); }
  Range harmonic_phase_or_default() const {
    return harmonic_phase.value_or(Range{-std::numbers::pi, std::numbers::pi});
  }
};

struct AlgorithmSpec {
  GlobalAlgorithm global = GlobalAlgorithm::kCmaes;
  int global_evaluations = 1600;
  int population = 0;  // isres/crs2 population, 0: NLopt's default
  int starts =
      8;  // cmaes: instances; multistart: local searches (global_evaluations / starts each)
  LocalAlgorithm local = LocalAlgorithm::kCobyla;
  int local_evaluations = 150;
  double local_step = 0.3;  // initial step of the polish [log10 units]
  double xtol = 1e-3;       // absolute tolerance on the decision vector [log10 units]

  // The evaluations one column's search plans: the budgets of the stages it runs.
  int column_budget() const {
    return (global == GlobalAlgorithm::kNone ? 0 : global_evaluations) +
           (local == LocalAlgorithm::kNone ? 0 : local_evaluations);
  }
};

template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, AlgorithmSpec>&&...) void VisitFields(F&& f,
                                                                                      P&... p) {
  f("global", p.global...);
  f("global_evaluations", p.global_evaluations...);
  f("population", p.population...);
  f("starts", p.starts...);
  f("local", p.local...);
  f("local_evaluations", p.local_evaluations...);
  f("local_step", p.local_step...);
  f("xtol", p.xtol...);
}

// The variant a spec without "variant" tunes (docs/formats.md "The default variant and
// search"): data/paper_spec.json's, the winner of its variant search: the Lyapunov law with
// the reference's nominal term and the hysteresis feed-forward, the paper observer
// discretised implicitly, the feedback terms aligned with the reference half a sample back.
// A spec that wants another form, the paper's own law among them, writes "variant".
inline constexpr Variant kDefaultTunedVariant{.control_law = ControlLawForm::kLyapunov,
                                              .nominal_term = NominalTerm::kReference,
                                              .hysteresis_feedforward = true,
                                              .observer_model = ObserverModel::kPaper,
                                              .discretization = ObserverDiscretization::kImplicit,
                                              .substeps = 1,
                                              .delay_compensation = DelayCompensation::kAligned,
                                              .compensated_delay = 0.5,
                                              .harmonics = 0};
// A step column's variant made from a spec's: without the nominal term (through which the
// reference's jump rings the resonance), as paper_spec's step column.
constexpr Variant StepVariantOf(Variant v) {
  v.nominal_term = NominalTerm::kNone;
  return v;
}
// A step column's own variant in a spec without "variant", when it gives none.
inline constexpr Variant kDefaultStepVariant = StepVariantOf(kDefaultTunedVariant);

// Where each column's search starts: the centre of the (log10) bounds, or the
// baseline table's column of the same name (clamped into the bounds), which is then
// evaluated first, seeds the global stage's first population (isres, crs2; DIRECT
// ignores a start point) and competes for the polish start like any other point.
enum class StartPoint { kCenter, kBaseline };
std::string ToString(StartPoint v);

struct BaselineSpec {
  std::filesystem::path file;     // resolved against the spec's folder
  std::string file_text;          // as written in the spec
  std::filesystem::path folder;   // the spec's folder ("": the working folder)
  bool use_spec_variant = false;  // "spec": the spec's variant, "table": the table's
};

struct TuningSpec {
  std::string file;  // where it was read from ("" if built in code)
  std::string description;
  double sample_time = 2e-4;  // Ts [s]
  VoltageRange saturation =
      10.0;  // U [V] (+-U) or [u_min, u_max], the amplifier's range in every scenario
  MeasurementModel measurement;  // its delay is the first of `delays`
  std::vector<int> delays{0};    // measurement delays in the robust set [samples]
  bool delays_given = false;     // the spec's file gave measurement.delay
  InfeasiblePolicy infeasible = InfeasiblePolicy::kError;
  // The applied voltage is actuator_gain times sat(u) in every run's plant (a drift of the
  // amplifier the model does not know); feasibility and exclusions are judged at 1.
  double actuator_gain = 1.0;
  AnalysisSpec analysis;
  Variant variant = kDefaultTunedVariant;
  std::vector<Variant> variant_candidates;  // empty: just `variant`
  bool search_variants = false;
  std::vector<SpecColumn> columns;
  RobustnessSpec robustness;
  ObjectiveSpec objective;
  GainBounds bounds;
  AlgorithmSpec algorithm;  // its defaults: data/paper_spec.json's search
  std::uint64_t seed = 1;   // the robust set's draws and noise, and the search unless search_seed
  // The search's own random stream (its design, CMA-ES and restarts; `tune --seed`): another
  // value searches the same problem again. Unset: `seed`.
  std::optional<std::uint64_t> search_seed;
  StartPoint start = StartPoint::kCenter;
  VoltageRange u_range =
      10.0;      // required range of u_cmd [V]: +-max_abs_u or u_range (default: saturation)
  Signal sweep;  // bandwidth sweep
  // The frequencies of the loop's S and T (tuning/sensitivity.hpp); unset: from the sweep's
  // first frequency to 0.4 / Ts.
  std::optional<Signal> sensitivity_sweep;
  Signal step_test;  // step for the settling of every column whose reference is not a step
  std::optional<BaselineSpec> baseline;
  // One line per default the reader chose that the user should know of (the variant, a step
  // column's variant, the search): "variant: not in the spec; using ...". tune prints them.
  std::vector<std::string> defaults_applied;

  std::uint64_t search_stream_seed() const { return search_seed.value_or(seed); }
  // The variants `tune` searches: the candidates if searching, else `variant`.
  std::vector<Variant> variants_to_search() const;
  // Checks what SpecFromJson checks, for a spec built in code: throws
  // InputError naming the field ("TuningSpec::algorithm.global_evaluations =
  // -5. Violated constraint: ..."). Tune() calls it.
  void Validate() const;
  const SpecColumn& column(const std::string& name) const;  // throws InputError
};

// When the spec gives no measurement delay (delays_given false) and the model carries
// the input delay identify found, that delay becomes the spec's, in controller samples
// (rounded to the nearest sample). Returns how the delay was set, for the setting line
// ("1 sample, from m.json's identified input delay 0.2 ms"), or "" when unchanged.
// Throws InputError when the converted delay exceeds the kMaxMeasurementDelay samples the sensor
// model holds.
std::string ApplyModelDelay(TuningSpec& spec, const ModelFile& model,
                            const std::string& model_file);

// The spec's baseline table (spec.baseline set), its columns matched to the spec's by name.
// Throws InputError naming /baseline/file when the file does not exist (the path as written,
// and for a relative one the spec's folder it was looked for in) or when none of its columns
// has the name of one of the spec's (both lists).
GainTable ReadBaseline(const TuningSpec& spec);

// Reads and validates; throws InputError "<file>: <JSON path>: <what>".
TuningSpec ReadSpecFile(const std::filesystem::path& path);
TuningSpec SpecFromJson(const nlohmann::json& doc, const std::string& file,
                        const std::filesystem::path& folder = {});
nlohmann::json SpecToJson(const TuningSpec& spec);
// The bandwidth sweep and the step test of a spec that gives none (paper_spec's).
Signal DefaultSweep();
Signal DefaultStepTest();
// Validates by reading the JSON back, then writes atomically.
void WriteSpecFile(const std::filesystem::path& path, const TuningSpec& spec);

}  // namespace piezotune
