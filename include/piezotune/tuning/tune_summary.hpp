#pragma once
// The text `piezotune tune` prints: the setting, the tuned (and baseline) columns with
// their requirements, the robustness of each column, the timing, and the plants no
// controller can track. Formatting only; the numbers come from Tune().

#include <iosfwd>
#include <string>

#include "piezotune/io/model_file.hpp"
#include "piezotune/tuning/scenario_set.hpp"
#include "piezotune/tuning/spec_file.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune {

struct TuneSummaryOptions {
  bool interrupted = false;
  std::string delay_source;  // ApplyModelDelay's text, "" when the spec gave the delay
  int threads = 0;           // for the baseline's assessment
};

// "12 of 16 starts agree within 1% (cost 3.1 best, 9.7 worst of 16 feasible)", and a
// warning when fewer than kMinAgreeingStarts agree.
std::string AgreementText(const SearchAgreement& a);
// A column's tracking against what limits it: the worst error beside a sine column's
// misalignment floor, and the time after which every run stays within the requirement
// ("" when neither is measured).
std::string TrackingText(double worst_error_percent, double floor_percent, double convergence_s,
                         double required_percent);
// "81 plants (nominal, the 64 corners and 16 draws of the +-10% box) x delays {0, 1}
// samples x 1 noise seed".
std::string RobustSetText(const TuningSpec& spec, const ScenarioFactory& factory);
// v with `digits` decimals; "-" for NaN, "inf" for infinity.
std::string FixedText(double v, int digits);
// The significant digits a requirement is printed with: every decimal a spec can hold in a
// double (DBL_DIG), so that it reads back as the number the spec gave.
inline constexpr int kRequirementDigits = 15;
// A requirement as the spec wrote it, also in a scaled unit: 0.05 -> "0.05", 7.5e-3 s in ms
// -> "7.5" (kRequirementDigits, no trailing zeros).
std::string RequirementText(double v);

// "lyapunov, n=none, observer paper, implicit N=1".
std::string VariantText(const Variant& variant);

// Setting, variants searched, the tuned table, robustness, and the baseline (assessed
// here in the spec's setting) when the spec names one.
void PrintTuneSummary(std::ostream& out, const TuningSpec& spec, const ModelFile& model,
                      const std::string& spec_path, const std::string& model_path,
                      const TuneResult& result, const TuneSummaryOptions& options);
// Why a column has no gains: interrupted before it found feasible ones, or none found that
// meet the hard constraint its least violating point violates most (CheckConstraints'
// normalised violation: max |u_cmd|, the u_cmd range, or a step column's overshoot), with
// that point's value and the limit; or runs that diverged.
std::string ColumnWithoutGainsText(const TuningSpec& spec, const ColumnOutcome& column,
                                   bool interrupted);
// Wall time, evaluations and samples per second, per column (tune --time).
void PrintTuneTiming(std::ostream& out, const TuneResult& result);
// The plants whose feasibility bound exceeds U (a refused tune, "infeasible": "error").
void PrintInfeasiblePlants(std::ostream& out, const TuningSpec& spec, const TuneResult& result);

}  // namespace piezotune
