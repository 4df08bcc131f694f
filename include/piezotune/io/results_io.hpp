#pragma once
// Simulation results to files: metrics as JSON, traces as CSV (SI units, columns
// named with their unit suffix so the CSV reader reads them back without flags).

#include <filesystem>

#include <nlohmann/json.hpp>

#include "piezotune/sim/simulator.hpp"

namespace piezotune {

// Every metric by name with its unit in the key where it has one (max_error_m, ...);
// metrics that were not measured or are infinite are null.
nlohmann::json MetricsToJson(const ScenarioMetrics& metrics);
nlohmann::json ResultToJson(const ScenarioResult& result);

// t_s, xd_m, x_m, y_m, x1_hat_m, x2_hat_m_per_s, x_dot_m_per_s (sampled x'(t_k)),
// x_dot_mean_m_per_s ((x_{k+1} - x_k)/Ts), u_cmd_V, u_applied_V,
// h_m, theta_hat_m; written atomically.
void WriteTraceCsv(const std::filesystem::path& path, const Trace& trace);

// Open-loop record t_s, u_V, y_m (the applied voltage and the measured output).
void WriteRecordCsv(const std::filesystem::path& path, const Trace& trace);

}  // namespace piezotune
