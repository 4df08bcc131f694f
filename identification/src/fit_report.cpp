#include "piezotune/identification/fit_report.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>

#include "piezotune/io/json_util.hpp"

namespace piezotune::identification {

namespace {

std::string Format(const char* format, double value) {
  if (!std::isfinite(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

std::string Pad(std::string s, std::size_t width) {
  if (s.size() < width) s.append(width - s.size(), ' ');
  return s;
}

std::string PadLeft(std::string s, std::size_t width) {
  if (s.size() < width) s.insert(0, width - s.size(), ' ');
  return s;
}

// A length in the unit that reads best: nm below 1 um, um below 1 mm.
std::string Length(double metres) {
  if (!std::isfinite(metres)) return "-";
  const double a = std::abs(metres);
  if (a < 1e-6) return Format("%.3g nm", metres * 1e9);
  if (a < 1e-3) return Format("%.4g um", metres * 1e6);
  return Format("%.4g m", metres);
}

std::string Method(Structure s) {
  if (s == Structure::kArmax)
    return "ARMAX by prediction-error minimisation (Ceres, autodiff through C(q)), ZOH pole map to "
           "a, b, dp";
  return "output-error least squares (Ceres Levenberg-Marquardt, DiscretePlant<Jet> autodiff), "
         "covariance sigma^2 (J^T J)^-1";
}

}  // namespace

int ModelInputDelay(const ModelFile& model, const std::string& path) {
  if (!model.fit_report.is_object() || !model.fit_report.contains("input_delay_samples")) return 0;
  const JsonView delay(model.fit_report.at("input_delay_samples"), path,
                       "/fit_report/input_delay_samples");
  const auto samples = static_cast<int>(delay.integer());
  if (samples < 0 || samples > kMaxInputDelay)
    delay.Fail("expected 0.." + std::to_string(kMaxInputDelay));
  return samples;
}

nlohmann::json FitMetricsToJson(const FitMetrics& m) {
  return {{"fit_percent", NumberOrNull(m.fit_percent)},
          {"rmse_m", NumberOrNull(m.rmse)},
          {"max_error_m", NumberOrNull(m.max_error)},
          {"samples", m.samples}};
}

nlohmann::json RecordFitToJson(const RecordFit& f) {
  return {{"file", f.file},
          {"role", f.held_out ? "held_out" : "fit"},
          {"samples", f.samples},
          {"sample_time_s", f.sample_time},
          {"offset_m", NumberOrNull(f.state.offset)},
          {"h0_m", NumberOrNull(f.state.h0)},
          {"input_delay_samples", f.state.delay},
          {"simulation", FitMetricsToJson(f.simulation)},
          {"one_step_prediction", FitMetricsToJson(f.one_step)}};
}

nlohmann::json ArmaxToJson(const ArmaxResult& a) {
  nlohmann::json std_errors = nlohmann::json::object();
  for (std::size_t i = 0; i < a.names.size(); ++i)
    std_errors[a.names[i]] = NumberOrNull(a.std_errors[i]);
  nlohmann::json records = nlohmann::json::array();
  for (std::size_t r = 0; r < a.simulation.size(); ++r)
    records.push_back({{"y_offset_m", a.y_offsets[r]},
                       {"simulation", FitMetricsToJson(a.simulation[r])},
                       {"one_step_prediction", FitMetricsToJson(a.one_step[r])}});
  const ContinuousDynamics& c = a.continuous;
  nlohmann::json continuous = {{"valid", c.valid}};
  if (c.valid) {
    continuous["a"] = c.a;
    continuous["b"] = c.b;
    continuous["dp"] = c.dp;
    continuous["a_std_error"] = NumberOrNull(c.a_std_error);
    continuous["b_std_error"] = NumberOrNull(c.b_std_error);
    continuous["dp_std_error"] = NumberOrNull(c.dp_std_error);
    continuous["dp_note"] =
        "small-signal static gain of the record (dp minus the hysteresis slope)";
  } else {
    continuous["reason"] = c.reason;
  }
  auto numbers = [](const std::vector<double>& v) {
    nlohmann::json out = nlohmann::json::array();
    for (double x : v) out.push_back(NumberOrNull(x));
    return out;
  };
  return {{"orders", a.orders.ToString()}, {"sample_time_s", a.polynomials.sample_time},
          {"a", numbers(a.polynomials.a)}, {"b_m_per_V", numbers(a.polynomials.b)},
          {"c", numbers(a.polynomials.c)}, {"std_errors", std_errors},
          {"noise_std_m", a.noise_std},    {"termination", a.termination},
          {"converged", a.converged},      {"iterations", a.iterations},
          {"continuous", continuous},      {"records", records}};
}

nlohmann::json FitReportToJson(const IdentificationResult& r) {
  nlohmann::json parameters = nlohmann::json::array();
  for (const ParameterEstimate& e : r.estimates) {
    nlohmann::json p = {
        {"name", e.name},
        {"unit", e.unit},
        {"value", e.value},
        {"initial", NumberOrNull(e.initial)},
        {"std_error", NumberOrNull(e.std_error)},
        {"std_error_white", NumberOrNull(e.std_error_white)},
        {"relative_std_error",
         NumberOrNull(e.value != 0.0 ? e.std_error / std::abs(e.value) : kNotAvailable)},
        {"free", e.free},
        {"identifiable", e.identifiable}};
    if (e.record >= 0) p["record"] = e.record;
    if (!e.note.empty()) p["note"] = e.note;
    parameters.push_back(p);
  }
  nlohmann::json records = nlohmann::json::array();
  for (const RecordFit& f : r.records) records.push_back(RecordFitToJson(f));
  nlohmann::json delay_costs = nlohmann::json::array();
  for (double c : r.delay_costs) delay_costs.push_back(NumberOrNull(c));
  nlohmann::json doc = {
      {"structure", StructureName(r.structure)},
      {"method", Method(r.structure)},
      {"start", r.start},
      {"input_delay_samples", r.delay},
      {"delay_costs", delay_costs},
      {"solver",
       {{"termination", r.solver.termination},
        {"converged", r.solver.converged},
        {"iterations", r.solver.iterations},
        {"initial_cost", NumberOrNull(r.solver.initial_cost)},
        {"final_cost", NumberOrNull(r.solver.final_cost)},
        {"cost_unit", "0.5 * sum of squared residuals in um^2"}}},
      {"residual_std_m", NumberOrNull(r.residual_std)},
      {"residual_correlation_factor", NumberOrNull(r.residual_correlation_factor)},
      {"std_error_method",
       "sandwich (J'J)^-1 S (J'J)^-1, S the Bartlett long-run covariance of the scores (bandwidth "
       "sqrt(N)); "
       "std_error_white = sigma^2 (J'J)^-1 with sigma^2 = SSR/(N-p); "
       "(J'J)^-1 by SVD of the column-equilibrated J"},
      {"num_residuals", r.num_residuals},
      {"num_estimated", r.num_estimated},
      {"parameters", parameters},
      {"correlation", {{"parameters", r.correlation_names}, {"matrix", r.correlation}}},
      {"identifiability", r.identifiability},
      {"not_identifiable", r.not_identifiable},
      {"records", records},
  };
  if (r.armax) doc["armax"] = ArmaxToJson(*r.armax);
  return doc;
}

namespace {

// Structure, records, start, solver and the residual level.
std::string SummaryLines(const IdentificationResult& r) {
  std::string out;
  std::size_t fit_records = 0, samples = 0;
  for (const RecordFit& f : r.records)
    if (!f.held_out) {
      ++fit_records;
      samples += f.samples;
    }
  out += "structure ";
  out += StructureName(r.structure) + ": " + std::to_string(fit_records) + " fitting record(s), " +
         std::to_string(samples) + " samples, input delay " + std::to_string(r.delay) +
         " samples\n";
  out += "start: ";
  out += r.start + "\n";
  out += "solver: ";
  out += r.solver.termination + " (" + std::to_string(r.solver.iterations) + " iterations)\n";
  // The one line that differs between runs; model.json holds no timing.
  if (r.solver.seconds > 0.0) out += "solver time: " + Format("%.3g", r.solver.seconds) + " s\n";
  out += "residual std: ";
  out += Length(r.residual_std);
  if (std::isfinite(r.residual_correlation_factor))
    out += "; standard errors allow for residual correlation: x" +
           Format("%.2f", r.residual_correlation_factor) + " the white-noise ones";
  out += "\n\n";
  return out;
}

// One row per unknown, then the identifiability verdict.
std::string ParameterTable(const IdentificationResult& r) {
  std::string out = Pad("parameter", 12) + PadLeft("value", 14) + "  " + Pad("unit", 5) +
                    PadLeft("std error", 12) + PadLeft("rel.", 10) + "  status\n";
  for (const ParameterEstimate& e : r.estimates) {
    std::string status =
        !e.free ? "held" : (e.identifiable ? "estimated" : "NOT IDENTIFIABLE: " + e.note);
    if (e.free && e.identifiable && !e.note.empty()) status += " (" + e.note + ")";
    // Relative errors of the plant's parameters only: offsets and h0 are near zero.
    const double relative =
        e.record < 0 && e.value != 0.0 ? 100.0 * e.std_error / std::abs(e.value) : kNotAvailable;
    out += Pad(e.name, 12) + PadLeft(Format("%.6g", e.value), 14) + "  " + Pad(e.unit, 5) +
           PadLeft(Format("%.2g", e.std_error), 12) + PadLeft(Format("%.2g%%", relative), 10) +
           "  " + status + "\n";
  }
  out += '\n';
  out += r.identifiability;
  out += '\n';
  return out;
}

// The lower triangle of the correlation matrix; empty without estimated unknowns.
std::string CorrelationTable(const IdentificationResult& r) {
  if (r.correlation_names.empty()) return "";
  std::string out = "\ncorrelation of the estimated parameters:\n";
  out += Pad("", 12);
  for (const auto& n : r.correlation_names) out += PadLeft(n.substr(0, 9), 10);
  out += "\n";
  for (std::size_t i = 0; i < r.correlation_names.size(); ++i) {
    out += Pad(r.correlation_names[i], 12);
    for (std::size_t j = 0; j < r.correlation_names.size(); ++j)
      out += PadLeft(j <= i ? Format("%.3f", r.correlation[i][j]) : "", 10);
    out += "\n";
  }
  return out;
}

// The fit of each record, fitting and held-out.
std::string RecordTable(const IdentificationResult& r) {
  std::string out = "\n";
  out += Pad("record", 40) + Pad("role", 9) + PadLeft("samples", 8) + PadLeft("sim fit", 10) +
         PadLeft("sim RMSE", 11) + PadLeft("sim max", 11) + PadLeft("1-step fit", 12) +
         PadLeft("1-step RMSE", 13) + "\n";
  for (const RecordFit& f : r.records) {
    std::string name = f.file;
    if (name.size() > 38) name = "..." + name.substr(name.size() - 35);
    out += Pad(name, 40) + Pad(f.held_out ? "held-out" : "fit", 9) +
           PadLeft(std::to_string(f.samples), 8) +
           PadLeft(Format("%.3f%%", f.simulation.fit_percent), 10) +
           PadLeft(Length(f.simulation.rmse), 11) + PadLeft(Length(f.simulation.max_error), 11) +
           PadLeft(Format("%.3f%%", f.one_step.fit_percent), 12) +
           PadLeft(Length(f.one_step.rmse), 13) + "\n";
  }
  out +=
      "(sim: free-run simulation from the input alone; 1-step: one-step-ahead prediction from the "
      "measured outputs)\n";
  return out;
}

// The ARMAX coefficients with their standard errors, and the fit of each record.
std::string ArmaxLines(const ArmaxResult& a) {
  std::string out = "\nARMAX ";
  out += a.orders.ToString() + ": ";
  for (std::size_t i = 0; i < a.names.size(); ++i) {
    const double v = i < a.polynomials.a.size() ? a.polynomials.a[i]
                     : i < a.polynomials.a.size() + a.polynomials.b.size()
                         ? a.polynomials.b[i - a.polynomials.a.size()]
                         : a.polynomials.c[i - a.polynomials.a.size() - a.polynomials.b.size()];
    out += a.names[i] + " = " + Format("%.8g", v) + " (" + Format("%.2g", a.std_errors[i]) + ")  ";
  }
  out += "\n";
  for (std::size_t i = 0; i < a.simulation.size(); ++i)
    out += "  record " + std::to_string(i) + ": ARMAX simulation fit " +
           Format("%.3f%%", a.simulation[i].fit_percent) + ", one-step fit " +
           Format("%.3f%%", a.one_step[i].fit_percent) + "\n";
  if (!a.continuous.valid) out += "  no continuous dynamics: " + a.continuous.reason + "\n";
  return out;
}

// "the output column was read as "y" in nm (a.csv): is the unit right?", naming each
// fitting record's output column and the length unit it was read in.
std::string OutputUnitQuestion(const IdentificationResult& r) {
  std::vector<std::string> read;
  for (const RecordFit& f : r.records)
    if (!f.held_out)
      read.push_back("\"" + f.output_column + "\" in " + f.output_unit + " (" + f.file + ")");
  std::string list;
  for (std::size_t i = 0; i < read.size(); ++i)
    list += (i == 0 ? "" : i + 1 == read.size() ? " and " : ", ") + read[i];
  return read.size() == 1 ? "the output column was read as " + list + ": is the unit right?"
                          : "the output columns were read as " + list + ": are the units right?";
}

}  // namespace

std::string FormatFitReport(const IdentificationResult& r) {
  std::string out = SummaryLines(r) + ParameterTable(r) + CorrelationTable(r) + RecordTable(r);
  if (r.armax && r.structure == Structure::kArmax) out += ArmaxLines(*r.armax);
  return out;
}

std::vector<std::string> PlausibilityWarnings(const IdentificationResult& r) {
  // Ranges of piezo actuators (stacks, benders, cantilevers): wide enough for any real
  // one, narrow enough to catch data read in the wrong unit (a factor 1e3 or 1e6).
  constexpr double kMinGain = 1e-10, kMaxGain = 1e-3;          // dp [m/V]
  constexpr double kMinRange = 1e-6, kMaxRange = 1e-3;         // dp * max |U| [m]
  constexpr double kMinResonance = 10.0, kMaxResonance = 1e6;  // [Hz]
  constexpr double kMaxDamping = 2.0;                          // zeta [-]
  constexpr double kMinFitPercent = 50.0;                      // free-run fit [%]
  std::vector<std::string> out;
  const PlantParameters& q = r.parameters;
  const double resonance = q.natural_frequency() / (2.0 * std::numbers::pi);  // [Hz]
  const double damping = q.damping_ratio();
  const double range = q.dp * q.U.scale();  // the static deflection at the amplifier's limit
  if (!(q.dp >= kMinGain && q.dp <= kMaxGain))
    out.push_back("dp = " + Format("%.3g", q.dp) +
                  " m/V is outside the range of piezo actuators (" + Format("%.0e", kMinGain) +
                  ".." + Format("%.0e", kMaxGain) + " m/V); " + OutputUnitQuestion(r));
  else if (!(range >= kMinRange && range <= kMaxRange))
    out.push_back("the identified range dp*U = " + Length(range) +
                  " (dp = " + Format("%.3g", q.dp) + " m/V, U = " + Format("%g", q.U.scale()) +
                  " V) is outside " + Format("%g um", kMinRange * 1e6) + ".." +
                  Format("%g mm", kMaxRange * 1e3) + ", the range of piezo actuators; " +
                  OutputUnitQuestion(r));
  // a and b held: by the structure or --fix, or because identify found them not
  // identifiable (its note says why, e.g. a resonance above every record's Nyquist
  // frequency, which the identifiability test already checks).
  std::string why;
  bool resonance_held = false;
  for (const ParameterEstimate& e : r.estimates) {
    if (e.record >= 0 || (e.name != "a" && e.name != "b") || (e.free && e.identifiable)) continue;
    resonance_held = true;
    if (why.empty() && !e.note.empty()) why = " (" + e.note + ")";
  }
  if (resonance_held) {
    out.push_back("a and b were not identified (held at their start values): the resonance " +
                  Format("%.4g", resonance) + " Hz and damping " + Format("%.3g", damping) +
                  " are assumed, not measured" + why +
                  "; record a step or chirp that excites them");
  } else {
    if (!(resonance >= kMinResonance && resonance <= kMaxResonance))
      out.push_back("resonance " + Format("%.4g", resonance) +
                    " Hz is outside the range of piezo actuators (" +
                    Format("%.0f", kMinResonance) +
                    " Hz..1 MHz): check the time unit of the records (--time-unit)");
    if (damping > kMaxDamping)
      out.push_back("damping ratio " + Format("%.3g", damping) + " is above " +
                    Format("%.0f", kMaxDamping) +
                    ": implausible for a piezo actuator; the records may not excite the resonance");
  }
  for (const RecordFit& f : r.records)
    if (!f.held_out && std::isfinite(f.simulation.fit_percent) &&
        f.simulation.fit_percent < kMinFitPercent)
      out.push_back(f.file + ": free-run fit " + Format("%.3g", f.simulation.fit_percent) +
                    " % is below 50 %: the model explains little of this record");
  return out;
}

ModelFile ToModelFile(const IdentificationResult& r, std::vector<SourceFile> sources,
                      std::string description) {
  ModelFile m;
  m.parameters = r.parameters;
  m.covariance = r.covariance;
  m.fit_report = FitReportToJson(r);
  m.sources = std::move(sources);
  if (r.structure != Structure::kArmax && !r.records.empty())
    m.input_delay = InputDelay{r.delay, r.records.front().sample_time};
  m.warnings = PlausibilityWarnings(r);
  m.description = std::move(description);
  return m;
}

}  // namespace piezotune::identification
