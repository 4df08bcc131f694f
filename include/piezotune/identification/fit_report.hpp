#pragma once
// The fit report: the "fit_report" object of model.json and its text form for the
// terminal. Numbers are SI; what is not available (a held parameter's standard error,
// a fit % of a constant record) is null.
//
//   {"structure": "joint", "method": "...", "start": "...",
//    "input_delay_samples": 0, "delay_costs": [...],
//    "solver": {"termination", "converged", "iterations", "initial_cost", "final_cost"},
//    "residual_std_m", "num_residuals", "num_estimated",
//    "parameters": [{"name", "unit", "record", "value", "initial", "std_error",
//                    "relative_std_error", "free", "identifiable", "note"}],
//    "correlation": {"parameters": [...], "matrix": [[...]]},
//    "identifiability": "...", "not_identifiable": [...],
//    "records": [{"file", "role": "fit" | "held_out", "samples", "sample_time_s",
//                 "offset_m", "h0_m", "input_delay_samples",
//                 "simulation": {"fit_percent", "rmse_m", "max_error_m"},
//                 "one_step_prediction": {...}}],
//    "armax": {...}}                                  (structure armax or ARMAX start)

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "piezotune/identification/grey_box.hpp"
#include "piezotune/io/model_file.hpp"

namespace piezotune::identification {

nlohmann::json FitMetricsToJson(const FitMetrics& metrics);
nlohmann::json RecordFitToJson(const RecordFit& fit);
nlohmann::json ArmaxToJson(const ArmaxResult& armax);
nlohmann::json FitReportToJson(const IdentificationResult& result);

// Readable report: parameters with standard errors, verdict, correlations, per-record
// scores with free-run simulation and one-step prediction in separate columns.
std::string FormatFitReport(const IdentificationResult& result);

// What a control engineer must be told about a result before trusting it, one sentence
// each: a fitted value outside the range of piezo actuators (dp outside 0.1 nm/V..1 mm/V,
// else the static range dp*max|U| outside 1 um..1 mm, both naming each fitting record's
// output column and the length unit it was read in; a resonance outside 10 Hz..1 MHz; a
// damping ratio above 2), a and b held at their start values (the resonance is assumed,
// not measured; with the identifiability note, e.g. a resonance above every record's
// Nyquist frequency), and a free-run fit below 50 % on a fitting record. Empty for a
// plausible, fully identified model.
std::vector<std::string> PlausibilityWarnings(const IdentificationResult& result);

// The input delay [samples] the identification chose (the fit report's
// input_delay_samples), else 0; InputError naming `path` and the JSON path when it is
// not an integer in 0..kMaxInputDelay.
int ModelInputDelay(const ModelFile& model, const std::string& path);

// model.json content of a result: parameters, covariance, fit report, sources, the input
// delay (grey-box structures) and the plausibility warnings.
ModelFile ToModelFile(const IdentificationResult& result, std::vector<SourceFile> sources,
                      std::string description);

}  // namespace piezotune::identification
