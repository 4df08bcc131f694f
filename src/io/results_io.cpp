#include "piezotune/io/results_io.hpp"

#include <charconv>
#include <string>

#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/json_util.hpp"

namespace piezotune {

nlohmann::json MetricsToJson(const ScenarioMetrics& m) {
  return {{"max_error_m", NumberOrNull(m.max_error)},
          {"max_error_percent", NumberOrNull(m.max_error_percent)},
          {"rms_error_m", NumberOrNull(m.rms_error)},
          {"rms_error_percent", NumberOrNull(m.rms_error_percent)},
          {"max_abs_u_cmd_V", NumberOrNull(m.max_abs_u_cmd)},
          {"max_abs_u_applied_V", NumberOrNull(m.max_abs_u_applied)},
          {"saturated_fraction", NumberOrNull(m.saturated_fraction)},
          {"observer_convergence_time_s", NumberOrNull(m.observer_convergence_time)},
          {"observer_position_rms_percent", NumberOrNull(m.observer_position_rms_percent)},
          {"observer_velocity_rms_percent", NumberOrNull(m.observer_velocity_rms_percent)},
          {"rise_time_s", NumberOrNull(m.rise_time)},
          {"settling_time_s", NumberOrNull(m.settling_time)},
          {"overshoot_percent", NumberOrNull(m.overshoot_percent)},
          {"final_error_m", NumberOrNull(m.final_error)},
          {"fundamental_gain", NumberOrNull(m.fundamental_gain)},
          {"fundamental_phase_rad", NumberOrNull(m.fundamental_phase)}};
}

nlohmann::json ResultToJson(const ScenarioResult& r) {
  return {{"diverged", r.diverged}, {"samples", r.samples}, {"seed", r.seed},
          {"metrics", MetricsToJson(r.metrics)}};
}

namespace {

void AppendNumber(std::string& out, double v) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), v);
  out.append(buffer, result.ptr);
}

void WriteColumns(const std::filesystem::path& path, const char* header,
                  std::initializer_list<const std::vector<double>*> columns) {
  std::string out = header;
  out += '\n';
  const std::size_t n = (*columns.begin())->size();
  out.reserve(out.size() + n * columns.size() * 14);
  for (std::size_t i = 0; i < n; ++i) {
    bool first = true;
    for (const auto* c : columns) {
      if (!first) out += ',';
      first = false;
      AppendNumber(out, (*c)[i]);
    }
    out += '\n';
  }
  WriteFileAtomically(path, out);
}

}  // namespace

void WriteTraceCsv(const std::filesystem::path& path, const Trace& t) {
  WriteColumns(path,
               "t_s,xd_m,x_m,y_m,x1_hat_m,x2_hat_m_per_s,x_dot_m_per_s,x_dot_mean_m_per_s,u_cmd_V,u_applied_V,h_m,"
               "theta_hat_m",
               {&t.t, &t.xd, &t.x, &t.y, &t.x1_hat, &t.x2_hat, &t.x_dot, &t.x_dot_mean, &t.u_cmd, &t.u_applied,
                &t.h, &t.theta_hat});
}

void WriteRecordCsv(const std::filesystem::path& path, const Trace& t) {
  WriteColumns(path, "t_s,u_V,y_m", {&t.t, &t.u_applied, &t.y});
}

}  // namespace piezotune
