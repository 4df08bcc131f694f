// The model's FRF against a record's (frf.hpp): comparisons, the misfit flag, FRF.json
// and the terminal text.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "piezotune/error.hpp"
#include "piezotune/identification/frf.hpp"
#include "piezotune/identification/record_model.hpp"
#include "piezotune/io/json_util.hpp"

namespace piezotune::identification {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Format(const char* format, double value) {
  if (!std::isfinite(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

nlohmann::json Numbers(const std::vector<double>& values) {
  nlohmann::json out = nlohmann::json::array();
  for (double v : values) out.push_back(NumberOrNull(v));
  return out;
}

nlohmann::json ResponseToJson(const std::vector<std::complex<double>>& h) {
  std::vector<double> re, im;
  for (const std::complex<double>& z : h) {
    re.push_back(z.real());
    im.push_back(z.imag());
  }
  return {{"real_m_per_v", re},
          {"imag_m_per_v", im},
          {"magnitude_db", Numbers(MagnitudeDb(h))},
          {"phase_deg", Numbers(UnwrappedPhaseDeg(h))}};
}

nlohmann::json ComparisonToJson(const FrfComparison& c) {
  return {{"fit_percent", NumberOrNull(c.fit_percent)},
          {"max_magnitude_error_db", NumberOrNull(c.max_magnitude_error_db)},
          {"max_magnitude_error_hz", NumberOrNull(c.max_magnitude_error_frequency)},
          {"max_phase_error_deg", NumberOrNull(c.max_phase_error_deg)},
          {"max_phase_error_hz", NumberOrNull(c.max_phase_error_frequency)}};
}

std::string ComparisonText(const FrfComparison& c) {
  return "fit " + Format("%.1f", c.fit_percent) + " %, max |magnitude error| " +
         Format("%.2f", c.max_magnitude_error_db) + " dB at " +
         Format("%.4g", c.max_magnitude_error_frequency) + " Hz, max |phase error| " +
         Format("%.1f", c.max_phase_error_deg) + " deg at " +
         Format("%.4g", c.max_phase_error_frequency) + " Hz";
}

}  // namespace

std::vector<bool> ComparedPoints(const FrfEstimate& e) {
  double peak = 0.0;
  for (double p : e.input_power) peak = std::max(peak, p);
  std::vector<bool> compared;
  for (std::size_t k = 0; k < e.coherence.size(); ++k)
    compared.push_back(e.coherence[k] > kCoherentThreshold &&
                       e.input_power[k] >= kExcitedPowerFraction * peak);
  return compared;
}

std::string ComparedPointsRule() {
  return "coherence above " + Format("%g", kCoherentThreshold) + ", input within " +
         Format("%g", -10.0 * std::log10(kExcitedPowerFraction)) + " dB of its peak";
}

FrfComparison CompareFrf(const FrfEstimate& measured, std::span<const std::complex<double>> model) {
  FrfComparison c;
  double error = 0.0, norm = 0.0;
  const std::vector<bool> compared = ComparedPoints(measured);
  for (std::size_t k = 0; k < measured.response.size(); ++k) {
    if (!compared[k]) continue;
    const std::complex<double> h = measured.response[k], m = model[k];
    ++c.coherent_points;
    error += std::norm(h - m);
    norm += std::norm(h);
    const double magnitude = std::abs(20.0 * std::log10(std::abs(m) / std::abs(h)));
    const double phase = std::abs(std::arg(m / h)) * 180.0 / std::numbers::pi;
    if (magnitude >= c.max_magnitude_error_db) {
      c.max_magnitude_error_db = magnitude;
      c.max_magnitude_error_frequency = measured.frequency[k];
    }
    if (phase >= c.max_phase_error_deg) {
      c.max_phase_error_deg = phase;
      c.max_phase_error_frequency = measured.frequency[k];
    }
  }
  if (c.coherent_points == 0) {
    c.fit_percent = c.max_magnitude_error_db = c.max_magnitude_error_frequency = kNaN;
    c.max_phase_error_deg = c.max_phase_error_frequency = kNaN;
  } else {
    c.fit_percent = 100.0 * (1.0 - std::sqrt(error / norm));
  }
  return c;
}

FrfModelCheck CheckFrfAgainstModel(const PlantParameters& parameters, int delay,
                                   const Record& record, const FrfPlan& plan,
                                   const FrfEstimate& measured) {
  FrfModelCheck check;
  check.linear =
      LinearResponse(parameters, plan.sample_time, record.intersample, delay, measured.frequency);
  RecordState state;
  state.delay = delay;
  const std::vector<double> simulated = SimulateRecord(parameters, state, record);
  check.simulated = EstimateFrf(record.u, simulated, plan).response;
  check.against_linear = CompareFrf(measured, check.linear);
  check.against_simulated = CompareFrf(measured, check.simulated);
  const FrfComparison& s = check.against_simulated;
  check.misfit = s.coherent_points > 0 && (s.max_magnitude_error_db > kMisfitMagnitudeDb ||
                                           s.max_phase_error_deg > kMisfitPhaseDeg);
  if (check.misfit)
    check.warning = record.file + ": the model's frequency response misses the measured one by " +
                    Format("%.2f", s.max_magnitude_error_db) + " dB at " +
                    Format("%.4g", s.max_magnitude_error_frequency) + " Hz and " +
                    Format("%.1f", s.max_phase_error_deg) + " deg at " +
                    Format("%.4g", s.max_phase_error_frequency) + " Hz (" + ComparedPointsRule() +
                    "; limits " + Format("%g", kMisfitMagnitudeDb) + " dB, " +
                    Format("%g", kMisfitPhaseDeg) +
                    " deg): a second mode or a delay the model lacks?";
  return check;
}

bool IsBroadband(const FrfEstimate& e) {
  const std::vector<bool> compared = ComparedPoints(e);
  return static_cast<std::size_t>(std::count(compared.begin(), compared.end(), true)) >=
         kMinBroadbandPoints;
}

FrfReport MeasureFrf(const Record& record, const FrfOptions& options,
                     const std::optional<PlantParameters>& model, int delay) {
  FrfReport r;
  r.file = record.file;
  r.plan = PlanFrf(record, options);
  r.measured = EstimateFrf(record.u, record.y, r.plan);
  if (model) r.model = CheckFrfAgainstModel(*model, delay, record, r.plan, r.measured);
  return r;
}

std::optional<FrfReport> BroadbandFrf(const Record& record, const PlantParameters& model,
                                      int delay) {
  FrfReport r;
  try {
    r = MeasureFrf(record, {}, std::nullopt, delay);
  } catch (const InputError&) {
    return std::nullopt;  // too short, too few samples, a constant input: no estimate
  }
  if (!IsBroadband(r.measured)) return std::nullopt;
  r.model = CheckFrfAgainstModel(model, delay, record, r.plan, r.measured);
  return r;
}

nlohmann::json FrfCheckToJson(const FrfModelCheck& c) {
  return {{"coherent_points", c.against_simulated.coherent_points},
          {"coherence_threshold", kCoherentThreshold},
          {"against_linear", ComparisonToJson(c.against_linear)},
          {"against_simulated", ComparisonToJson(c.against_simulated)},
          {"misfit", c.misfit},
          {"warning", c.warning}};
}

nlohmann::json FrfReportToJson(const FrfReport& r) {
  const FrfBode bode = BodeOf(r.measured);
  nlohmann::json out = {{"band_hz", {r.plan.from, r.plan.to}},
                        {"resolution_hz", r.plan.resolution},
                        {"sample_time_s", r.plan.sample_time},
                        {"segment_samples", r.plan.segment_length},
                        {"averages", r.plan.averages},
                        {"frequency_hz", r.measured.frequency},
                        {"magnitude_db", Numbers(bode.magnitude_db)},
                        {"phase_deg", Numbers(bode.phase_deg)},
                        {"coherence", r.measured.coherence},
                        {"magnitude_low_db", Numbers(bode.magnitude_low_db)},
                        {"magnitude_high_db", Numbers(bode.magnitude_high_db)},
                        {"phase_low_deg", Numbers(bode.phase_low_deg)},
                        {"phase_high_deg", Numbers(bode.phase_high_deg)},
                        {"response", ResponseToJson(r.measured.response)}};
  if (r.model) {
    out["model"] = {{"linear", ResponseToJson(r.model->linear)},
                    {"simulated", ResponseToJson(r.model->simulated)}};
    out["comparison"] = FrfCheckToJson(*r.model);
  }
  return out;
}

std::string FormatFrfReport(const FrfReport& r) {
  const std::vector<bool> compared = ComparedPoints(r.measured);
  const auto coherent = std::count(compared.begin(), compared.end(), true);
  std::string text = r.file + ": " + std::to_string(r.measured.frequency.size()) + " frequencies " +
                     Format("%.4g", r.plan.from) + " .. " + Format("%.4g", r.plan.to) +
                     " Hz, resolution " + Format("%.4g", r.plan.resolution) + " Hz, " +
                     std::to_string(r.plan.averages) + " averages of " +
                     std::to_string(r.plan.segment_length) + " samples; " +
                     std::to_string(coherent) + " compared (" + ComparedPointsRule() + ")\n";
  if (!r.model) return text;
  text += "  against the linear part:     " + ComparisonText(r.model->against_linear) + "\n";
  text += "  against the simulated model: " + ComparisonText(r.model->against_simulated) + "\n";
  return text;
}

}  // namespace piezotune::identification
