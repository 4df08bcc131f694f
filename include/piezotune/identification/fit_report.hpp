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

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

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

// model.json content of a result: parameters, covariance, fit report, sources.
ModelFile ToModelFile(const IdentificationResult& result, std::vector<SourceFile> sources,
                      std::string description);

}  // namespace piezotune::identification
