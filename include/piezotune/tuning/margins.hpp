#pragma once
// How much slack a gain-table column has (docs/robust-tuning.md "Margins"): how far the
// spec's setting can move, one perturbation at a time, before the column fails a
// requirement of its row. Each perturbation is a grid whose point 0 is the spec's own
// setting; every grid point is an ordinary spec (MarginSetting), so `verify` on that spec
// gives the verdict the margin search saw:
//   delay        e extra samples on every delay of the robust set (delays + e),
//                e = 0, 1, ..., kMaxMeasurementDelay - max delay
//   gain_low     the actuator gain k (the spec's actuator_gain, WithActuatorGain) below 1,
//   gain_high    and above 1: -i kGainStepDb and +i kGainStepDb dB, i = 0..kMaxGainDb/step
//   uncertainty  the scale s of the robust set's uncertainty: the box's half width
//                (percent) or the covariance's scale times s, s = 1 + i kScaleStep up to the
//                spec's bound (kMaxBoxPercent, kMaxCovarianceScale); the scaled set has its
//                own corners, draws and feasibility exclusions
//   noise        the sensor noise std: the spec's, then sigma_0 2^(i/4) (sigma_0 the spec's,
//                or 1 nm if it has none), i up to kNoiseGridPoints - 1
// The verdict at a point is AssessColumn's `meets` (every check of the column met, no run
// diverged: verify's rows of the column all pass), over the scaled setting's robust set.
// The margin is the value at the last point before the first failing one; the first
// failure is found by FirstFailure, a scan in strides and a bisection within the first
// failing stride. The delay's stride is 1 sample, so its margin is exact; the others are
// exact unless the verdict changes more than once within one stride (kGainStrideDb,
// kScaleStride, kNoiseStride). A column that fails at the spec's own setting has no margin.
// For delay and gain, also the first point at which the loop is unstable: a run diverges,
// or the worst error exceeds kUnstableErrorPercent.

#include <cstdint>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "piezotune/io/model_file.hpp"
#include "piezotune/tuning/assessment.hpp"
#include "piezotune/tuning/scenario_set.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune {

inline constexpr double kGainStepDb = 0.1, kMaxGainDb = 20.0;  // [dB]
inline constexpr int kGainStride = 10;                         // points: 1 dB
inline constexpr double kScaleStep = 0.05;                     // [-]
inline constexpr int kScaleStride = 5;                         // points: 0.25
inline constexpr int kNoiseGridPoints = 49, kNoiseStride = 4;  // 2^(1/4) steps to 2^12; x2
inline constexpr double kNoiseGridFloor = 1e-9;                // sigma_0 without a spec noise [m]
inline constexpr double kUnstableErrorPercent = 100.0;         // [%]

enum class MarginKind { kDelay, kGainLow, kGainHigh, kUncertainty, kNoise };
inline constexpr MarginKind kMarginKinds[] = {MarginKind::kDelay, MarginKind::kGainLow,
                                              MarginKind::kGainHigh, MarginKind::kUncertainty,
                                              MarginKind::kNoise};
std::string ToString(MarginKind kind);  // "delay", "gain_low", ...
std::string UnitOf(MarginKind kind);    // "samples", "dB", "", "m"

// The grid of a margin on a spec: its points (0 is the spec's own setting; 0 points: the
// margin does not apply, an uncertainty margin of a nominal set) and each point's value.
int MarginGridPoints(const TuningSpec& spec, MarginKind kind);
double MarginGridValue(const TuningSpec& spec, MarginKind kind, int i);
int MarginStride(MarginKind kind);
// The spec at point i of the grid: an ordinary spec (SpecToJson writes it).
TuningSpec MarginSetting(const TuningSpec& spec, MarginKind kind, int i);

// The first index in [0, n) at which `passes` fails, or n when none does, scanning
// stride, 2 stride, ... (and n - 1) after 0, then bisecting between the last passing probe
// and the first failing one. Each index is asked at most once.
int FirstFailure(int n, int stride, const std::function<bool(int)>& passes);

// Why a grid point fails or is unstable: a requirement ("diverged_runs" when a run
// diverged, "max_error_percent" above kUnstableErrorPercent for an instability), what its
// worst plant (and delay, for the error) achieved, and the bound.
struct MarginCause {
  std::string requirement, plant;
  double achieved = std::numeric_limits<double>::quiet_NaN();
  double required = std::numeric_limits<double>::quiet_NaN();
};

// What a column does at one grid point.
struct MarginPoint {
  bool meets = false;
  bool stable = false;      // no run diverged, worst error <= kUnstableErrorPercent
  MarginCause failure;      // the failing check farthest from its bound; empty when it meets
  MarginCause instability;  // set when not stable
  std::size_t runs = 0;
  std::int64_t samples = 0;
};

// One margin of a column. Values in the margin's unit (gain: dB, negative for gain_low).
struct Margin {
  MarginKind kind = MarginKind::kDelay;
  bool applies = true;                                        // the grid has points
  double margin = std::numeric_limits<double>::quiet_NaN();   // NaN: fails at the spec's setting
  double failure = std::numeric_limits<double>::quiet_NaN();  // first failing value; NaN: none
  bool beyond_grid = false;  // every point passed: the margin is at least the grid's end
  double step = 0.0;         // the grid's resolution at the margin (the next point's distance)
  MarginCause limit;         // why the point at `failure` fails (what limits the margin)
  bool stability_searched = false;                             // delay and gain
  double unstable = std::numeric_limits<double>::quiet_NaN();  // first unstable value; NaN: none
  MarginCause unstable_cause;  // why the point at `unstable` is unstable
  int evaluations = 0;
};

struct ColumnMargins {
  std::string column;
  std::vector<Margin> margins;  // in kMarginKinds' order
  // The grids' origins: the spec's sensor noise [m] and actuator gain (gain margins are
  // relative to it).
  double noise_std = 0.0, actuator_gain = 1.0;
  std::size_t runs = 0;
  std::int64_t samples = 0;
  double seconds = 0.0;
  const Margin& of(MarginKind kind) const;
  // The gain margin both ways: min(-gain_low, gain_high) [dB]; NaN when either is.
  double gain_margin_db() const;
};

// Every margin of one column of `spec` (with `gains` and `variant`) on `model`.
ColumnMargins ComputeMargins(const TuningSpec& spec, const ModelFile& model,
                             const std::string& model_file, const SpecColumn& column,
                             const GainSet& gains, const Variant& variant, int threads);
// The spec with `column` as its only column (a margin's factory computes no other bounds).
TuningSpec OneColumnSpec(const TuningSpec& spec, const SpecColumn& column);
// The verdict at one setting (a MarginSetting spec) on `factory` (built from it, or
// WithSetting of the spec's), as ComputeMargins judges it; stability_only: without the
// sweep, so only `stable` is the full verdict's.
MarginPoint EvaluateMarginPoint(const TuningSpec& setting, const ScenarioFactory& factory,
                                const SpecColumn& column, const GainSet& gains,
                                const Variant& variant, int threads, bool stability_only = false);

// The column's margin requirements (min_delay_margin_samples, min_gain_margin_db,
// min_uncertainty_scale, min_noise_std) as checks (lower bounds), each with the plant
// that limits the margin as its worst plant.
std::vector<RequirementCheck> MarginChecks(const ColumnRequirements& requirements,
                                           const ColumnMargins& margins);

// The margins for people, a line each: the margin, what fails one grid point beyond it
// (requirement, achieved, required, plant), and where the loop turns unstable.
std::string MarginsText(const ColumnMargins& margins);
// One value of a margin's grid: "+2 samples", "-0.1 dB", "x1.40", "80 nm".
std::string MarginValueText(MarginKind kind, double value);
// "max_error_percent 2.63 (required 2) at corner ..., delay 1".
std::string MarginCauseText(const MarginCause& cause);

nlohmann::json MarginsToJson(const ColumnMargins& margins);

}  // namespace piezotune
