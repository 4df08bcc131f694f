#include "piezotune/io/results_io.hpp"

#include <charconv>
#include <cstdio>
#include <span>
#include <string>

#include "piezotune/error.hpp"
#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/json_util.hpp"

namespace piezotune {

nlohmann::json MetricsToJson(const ScenarioMetrics& m) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [name, member] : kMetricFields) out[name] = NumberOrNull(m.*member);
  return out;
}

nlohmann::json ResultToJson(const ScenarioResult& r) {
  return {{"diverged", r.diverged},
          {"samples", r.samples},
          {"seed", r.seed},
          {"metrics", MetricsToJson(r.metrics)}};
}

namespace {

constexpr std::size_t kFlushBytes = std::size_t{1} << 20;
constexpr std::int64_t kProgressEvery = 1 << 16;  // rows between progress updates

const char* Header(TraceColumns columns) {
  return columns == TraceColumns::kTrace ? "t_s,xd_m,x_m,y_m,x1_hat_m,x2_hat_m_per_s,x_dot_m_per_s,"
                                           "x_dot_mean_m_per_s,u_cmd_V,u_applied_V,h_m,"
                                           "theta_hat_m,harmonic_p_m,harmonic_q_m"
                                         : "t_s,u_V,y_m";
}

int ValuesPerRow(TraceColumns columns) { return columns == TraceColumns::kTrace ? 14 : 3; }

void AppendNumber(std::string& out, double v) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), v);
  out.append(buffer, result.ptr);
}

std::string Gigabytes(double bytes) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.3g GB", bytes / 1e9);
  return text;
}

}  // namespace

CsvTraceWriter::CsvTraceWriter(const std::filesystem::path& path, TraceColumns columns,
                               std::string label, ProgressOptions progress)
    : file_(path),
      columns_(columns),
      label_(std::move(label)),
      progress_options_(std::move(progress)) {
  buffer_.reserve(kFlushBytes + 4096);
  buffer_ = Header(columns_);
  buffer_ += '\n';
}

CsvTraceWriter::~CsvTraceWriter() = default;

void CsvTraceWriter::Begin(std::int64_t planned_samples) {
  progress_ = std::make_unique<Progress>(label_, planned_samples, progress_options_);
}

void CsvTraceWriter::Append(const TraceRow& r) {
  const double all[] = {r.t,      r.xd,        r.x,          r.y,         r.x1_hat,
                        r.x2_hat, r.x_dot,     r.x_dot_mean, r.u_cmd,     r.u_applied,
                        r.h,      r.theta_hat, r.harmonic_p, r.harmonic_q};
  const double record[] = {r.t, r.u_applied, r.y};
  const std::span<const double> values = columns_ == TraceColumns::kTrace
                                             ? std::span<const double>(all)
                                             : std::span<const double>(record);
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) buffer_ += ',';
    AppendNumber(buffer_, values[i]);
  }
  buffer_ += '\n';
  if (buffer_.size() >= kFlushBytes) Flush();
  if (++rows_ % kProgressEvery == 0 && progress_) progress_->Update(rows_);
}

void CsvTraceWriter::Flush() {
  file_.Write(buffer_);
  buffer_.clear();
}

void CsvTraceWriter::Commit() {
  Flush();
  file_.Commit();
  if (progress_) {
    progress_->Update(rows_);
    progress_->Finish();
  }
}

ProgressTraceSink::ProgressTraceSink(std::string label, ProgressOptions progress)
    : label_(std::move(label)), options_(std::move(progress)) {}

void ProgressTraceSink::Begin(std::int64_t planned_samples) {
  progress_ = std::make_unique<Progress>(label_, planned_samples, options_);
}

ProgressTraceSink::~ProgressTraceSink() {
  if (progress_) progress_->Update(rows_);
}

void ProgressTraceSink::Append(const TraceRow&) {
  if (++rows_ % kProgressEvery == 0 && progress_) progress_->Update(rows_);
}

void CheckRunSize(const std::string& what, std::int64_t samples, const std::filesystem::path& trace,
                  const std::string& trace_option, TraceColumns columns) {
  if (samples > kMaxRunSamples)
    throw InputError(what + ": " + std::to_string(samples) + " samples; a run is limited to " +
                     std::to_string(kMaxRunSamples) +
                     " (shorten the duration or lengthen the sample time)");
  if (trace.empty()) return;
  const double bytes = static_cast<double>(samples) * ValuesPerRow(columns) * kTraceBytesPerValue;
  if (bytes > static_cast<double>(kMaxTraceBytes))
    throw InputError(trace_option + " " + trace.string() + ": the trace of " +
                     std::to_string(samples) + " samples would need about " + Gigabytes(bytes) +
                     ", more than the " + Gigabytes(static_cast<double>(kMaxTraceBytes)) +
                     " a trace is limited to");
  std::error_code ec;
  const std::filesystem::path folder = trace.has_parent_path() ? trace.parent_path() : ".";
  const std::filesystem::space_info space = std::filesystem::space(folder, ec);
  if (!ec && bytes > static_cast<double>(space.available))
    throw InputError(trace_option + " " + trace.string() + ": the trace of " +
                     std::to_string(samples) + " samples would need about " + Gigabytes(bytes) +
                     "; its folder has " + Gigabytes(static_cast<double>(space.available)) +
                     " free");
}

namespace {

void WriteAll(const std::filesystem::path& path, const Trace& trace, TraceColumns columns) {
  CsvTraceWriter writer(path, columns);
  for (std::size_t k = 0; k < trace.size(); ++k) writer.Append(trace.row(k));
  writer.Commit();
}

}  // namespace

void WriteTraceCsv(const std::filesystem::path& path, const Trace& trace) {
  WriteAll(path, trace, TraceColumns::kTrace);
}

void WriteRecordCsv(const std::filesystem::path& path, const Trace& trace) {
  WriteAll(path, trace, TraceColumns::kRecord);
}

}  // namespace piezotune
