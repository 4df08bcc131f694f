#pragma once
// Simulation results to files: metrics as JSON, traces as CSV (SI units, columns
// named with their unit suffix so the CSV reader reads them back without flags).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/progress.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune {

// Every metric's name, with its unit in the name where it has one, in ScenarioMetrics'
// order: the keys of MetricsToJson and of the Python batch's arrays.
inline constexpr std::pair<const char*, double ScenarioMetrics::*> kMetricFields[] = {
    {"max_error_m", &ScenarioMetrics::max_error},
    {"max_error_percent", &ScenarioMetrics::max_error_percent},
    {"rms_error_m", &ScenarioMetrics::rms_error},
    {"rms_error_percent", &ScenarioMetrics::rms_error_percent},
    {"max_abs_u_cmd_V", &ScenarioMetrics::max_abs_u_cmd},
    {"max_abs_u_applied_V", &ScenarioMetrics::max_abs_u_applied},
    {"min_u_cmd_V", &ScenarioMetrics::min_u_cmd},
    {"max_u_cmd_V", &ScenarioMetrics::max_u_cmd},
    {"saturated_fraction", &ScenarioMetrics::saturated_fraction},
    {"observer_convergence_time_s", &ScenarioMetrics::observer_convergence_time},
    {"observer_position_rms_percent", &ScenarioMetrics::observer_position_rms_percent},
    {"observer_velocity_rms_percent", &ScenarioMetrics::observer_velocity_rms_percent},
    {"rise_time_s", &ScenarioMetrics::rise_time},
    {"settling_time_s", &ScenarioMetrics::settling_time},
    {"overshoot_percent", &ScenarioMetrics::overshoot_percent},
    {"final_error_m", &ScenarioMetrics::final_error},
    {"fundamental_gain", &ScenarioMetrics::fundamental_gain},
    {"fundamental_phase_rad", &ScenarioMetrics::fundamental_phase}};

// Every metric by its name above; metrics that were not measured or are infinite are null.
nlohmann::json MetricsToJson(const ScenarioMetrics& metrics);
nlohmann::json ResultToJson(const ScenarioResult& result);

// The CSV columns of a run:
//  kTrace:  t_s, xd_m, x_m, y_m, x1_hat_m, x2_hat_m_per_s, x_dot_m_per_s (sampled x'(t_k)),
//           x_dot_mean_m_per_s ((x_{k+1} - x_k)/Ts), u_cmd_V, u_applied_V, h_m, theta_hat_m,
//           harmonic_p_m, harmonic_q_m (the internal model's first harmonic)
//  kRecord: t_s, u_V, y_m (an open-loop record: the applied voltage and the measured output)
enum class TraceColumns { kTrace, kRecord };

// Streams a run's rows to a CSV file as they are simulated: memory is a 1 MiB buffer,
// whatever the length. The file is an AtomicFile: Commit() puts it in place; a run that
// throws or is interrupted leaves the target as it was. Shows progress of the rows
// written under `label` (ProgressMode::kSilent for none).
class CsvTraceWriter final : public TraceSink {
 public:
  CsvTraceWriter(const std::filesystem::path& path, TraceColumns columns,
                 std::string label = "trace",
                 ProgressOptions progress = ProgressForCommand(/*quiet=*/true));
  ~CsvTraceWriter() override;
  void Begin(std::int64_t planned_samples) override;
  void Append(const TraceRow& row) override;
  void Commit();
  std::int64_t rows() const { return rows_; }

 private:
  void Flush();
  AtomicFile file_;
  TraceColumns columns_;
  std::string label_;
  ProgressOptions progress_options_;
  std::unique_ptr<Progress> progress_;
  std::string buffer_;
  std::int64_t rows_ = 0;
};

// Progress of a run's samples without a file (simulate without --trace).
class ProgressTraceSink final : public TraceSink {
 public:
  ProgressTraceSink(std::string label, ProgressOptions progress);
  ~ProgressTraceSink() override;
  void Begin(std::int64_t planned_samples) override;
  void Append(const TraceRow& row) override;

 private:
  std::string label_;
  ProgressOptions options_;
  std::unique_ptr<Progress> progress_;
  std::int64_t rows_ = 0;
};

// Limits of one run, checked before it starts: at most kMaxRunSamples samples, and a trace
// file of at most kMaxTraceBytes that fits in the free space of its folder. Sizes are
// estimated at kTraceBytesPerValue per CSV value.
inline constexpr std::int64_t kMaxRunSamples = 1'000'000'000;
inline constexpr std::int64_t kMaxTraceBytes = std::int64_t{8} << 30;  // 8 GiB
inline constexpr std::int64_t kTraceBytesPerValue = 20;                // "-1.2345678901234e-05,"

// Throws InputError "<what>: <n> samples ..." or "<option> <path>: the trace would need
// about X GB ..." when a run of `samples` (with a trace of `columns` at `trace`, or none
// if empty) exceeds the limits above.
void CheckRunSize(const std::string& what, std::int64_t samples, const std::filesystem::path& trace,
                  const std::string& trace_option, TraceColumns columns);

// A whole trace in memory to a file, through CsvTraceWriter (written atomically).
void WriteTraceCsv(const std::filesystem::path& path, const Trace& trace);
void WriteRecordCsv(const std::filesystem::path& path, const Trace& trace);

}  // namespace piezotune
