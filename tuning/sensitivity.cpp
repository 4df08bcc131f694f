#include "piezotune/tuning/sensitivity.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>

#include "piezotune/io/json_util.hpp"
#include "piezotune/io/units.hpp"

namespace piezotune {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Num(double v, const char* format) {
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

nlohmann::json ArrayOrNulls(const std::vector<double>& values) {
  nlohmann::json out = nlohmann::json::array();
  for (const double v : values) out.push_back(NumberOrNull(v));
  return out;
}

// The column's reference held at zero: a sine keeps its period (the internal model's).
Signal ZeroReference(const Signal& reference) {
  Signal zero;
  if (reference.kind == SignalKind::kSine) {
    zero.kind = SignalKind::kSine;
    zero.frequency = reference.frequency;
  } else {
    zero.kind = SignalKind::kStep;
  }
  return zero;
}

// The runs S is measured on: the column's robust runs at the first noise seed (the
// sensitivity runs have no noise, so the other seeds would repeat them), or the nominal one.
std::vector<Scenario> BaseRuns(const ScenarioFactory& factory, const SpecColumn& column,
                               const GainSet& gains, const Variant& variant, bool nominal_only,
                               std::vector<std::string>& labels, std::vector<std::size_t>& plant) {
  const Signal zero = ZeroReference(column.reference);
  if (nominal_only) {
    labels = {"nominal, delay " + std::to_string(factory.delays().front())};
    plant = {0};
    return factory.Nominal(zero, variant, gains);
  }
  const std::vector<std::size_t> plants = factory.Feasibility(column.reference).included;
  const std::vector<Scenario> all = factory.Robust(zero, variant, gains, plants);
  std::vector<Scenario> runs;
  const std::size_t per_plant = factory.runs_per_plant();
  const auto seeds = static_cast<std::size_t>(factory.noise_seeds());
  for (std::size_t i = 0; i < all.size(); i += seeds) {
    runs.push_back(all[i]);
    plant.push_back(plants[i / per_plant]);
    labels.push_back(factory.plants()[plant.back()].label + ", delay " +
                     std::to_string(all[i].measurement.delay));
  }
  return runs;
}

// The peak and the worst run of a filled curve.
void FindPeak(SensitivityCurve& c) {
  c.peak_db = -std::numeric_limits<double>::infinity();
  for (std::size_t r = 0; r < c.s.size(); ++r) {
    for (std::size_t f = 0; f < c.frequency_hz.size(); ++f) {
      const double magnitude = std::abs(c.s[r][f]);
      const double db =
          std::isnan(magnitude) ? std::numeric_limits<double>::infinity() : Db(magnitude);
      if (db > c.peak_db) {
        c.peak_db = db;
        c.peak_frequency_hz = c.frequency_hz[f];
        c.worst = r;
      }
    }
  }
}

nlohmann::json Response(const std::vector<std::complex<double>>& s) {
  const std::vector<std::complex<double>> t = SOrT(s, true);
  return {{"s_magnitude_db", ArrayOrNulls(MagnitudeDb(s))},
          {"s_phase_deg", ArrayOrNulls(UnwrappedPhaseDeg(s))},
          {"t_magnitude_db", ArrayOrNulls(MagnitudeDb(t))},
          {"t_phase_deg", ArrayOrNulls(UnwrappedPhaseDeg(t))}};
}

nlohmann::json CurveToJson(const SensitivityCurve& c) {
  std::vector<double> s_min, s_max, t_min, t_max;
  SensitivityBand(c, false, s_min, s_max);
  SensitivityBand(c, true, t_min, t_max);
  nlohmann::json out = {{"amplitude_m", c.amplitude},
                        {"frequency_hz", c.frequency_hz},
                        {"peak_db", NumberOrNull(c.peak_db)},
                        {"peak_frequency_hz", NumberOrNull(c.peak_frequency_hz)},
                        {"worst_run", c.runs.empty() ? "" : c.runs[c.worst]},
                        {"runs", c.runs.size()},
                        {"diverged_runs", c.diverged},
                        {"s_min_db", ArrayOrNulls(s_min)},
                        {"s_max_db", ArrayOrNulls(s_max)},
                        {"t_min_db", ArrayOrNulls(t_min)},
                        {"t_max_db", ArrayOrNulls(t_max)}};
  if (!c.s.empty()) {
    out["nominal"] = Response(c.s.front());
    out["nominal_run"] = c.runs.front();
    out["worst"] = Response(c.s[c.worst]);
  }
  return out;
}

}  // namespace

std::vector<std::complex<double>> SOrT(const std::vector<std::complex<double>>& s,
                                       bool complementary) {
  if (!complementary) return s;
  std::vector<std::complex<double>> t;
  t.reserve(s.size());
  for (const std::complex<double>& v : s) t.push_back(1.0 - v);
  return t;
}

void SensitivityBand(const SensitivityCurve& curve, bool complementary, std::vector<double>& lo,
                     std::vector<double>& hi) {
  const std::size_t n = curve.frequency_hz.size();
  lo.assign(n, kNaN);
  hi.assign(n, kNaN);
  for (std::size_t f = 0; f < n; ++f) {
    for (const std::vector<std::complex<double>>& run : curve.s) {
      const double db = Db(std::abs(complementary ? 1.0 - run[f] : run[f]));
      if (std::isnan(db)) continue;
      lo[f] = std::isnan(lo[f]) ? db : std::min(lo[f], db);
      hi[f] = std::isnan(hi[f]) ? db : std::max(hi[f], db);
    }
  }
}

std::vector<double> SensitivityFrequencies(const TuningSpec& spec) {
  if (spec.sensitivity_sweep) return spec.sensitivity_sweep->frequencies();
  Signal sweep;
  sweep.kind = SignalKind::kSweep;
  sweep.to = kSensitivityTopOfNyquist * 0.5 / spec.sample_time;
  sweep.from = std::min(spec.sweep.from, 0.1 * sweep.to);
  sweep.points = kSensitivityPoints;
  return sweep.frequencies();
}

std::vector<Scenario> SensitivityScenarios(const std::vector<Scenario>& runs, double frequency,
                                           double amplitude) {
  Signal d;
  d.kind = SignalKind::kSine;
  d.amplitude = amplitude;
  d.frequency = frequency;
  std::vector<Scenario> out = runs;
  for (Scenario& s : out) {
    s.output_disturbance = d;
    s.measurement.noise_std = 0.0;
    s.duration = std::max(kSensitivityMinSeconds, kSensitivityPeriods / frequency);
  }
  return out;
}

const SensitivityCurve& ColumnSensitivity::worst_curve() const {
  return *std::max_element(
      curves.begin(), curves.end(),
      [](const SensitivityCurve& a, const SensitivityCurve& b) { return a.peak_db < b.peak_db; });
}

ColumnSensitivity ComputeSensitivity(const TuningSpec& spec, const ScenarioFactory& factory,
                                     const SpecColumn& column, const GainSet& gains,
                                     const Variant& variant, const BatchOptions& batch,
                                     bool nominal_only) {
  const auto start = std::chrono::steady_clock::now();
  ColumnSensitivity out;
  out.column = column.name;
  std::vector<std::string> labels;
  std::vector<std::size_t> plant;
  const std::vector<Scenario> runs =
      BaseRuns(factory, column, gains, variant, nominal_only, labels, plant);
  const std::vector<double> frequencies = SensitivityFrequencies(spec);
  const double scale = column.reference.scale();
  std::vector<Scenario> all;
  for (const double amplitude : {scale, kSmallAmplitudeFraction * scale})
    for (const double f : frequencies)
      for (Scenario& s : SensitivityScenarios(runs, f, amplitude)) all.push_back(std::move(s));
  const std::vector<ScenarioResult> results = RunBatch(all, batch);
  std::size_t k = 0;
  for (const double amplitude : {scale, kSmallAmplitudeFraction * scale}) {
    SensitivityCurve c;
    c.amplitude = amplitude;
    c.frequency_hz = frequencies;
    c.runs = labels;
    c.plant = plant;
    c.s.assign(runs.size(), std::vector<std::complex<double>>(frequencies.size()));
    std::vector<bool> diverged(runs.size(), false);
    for (std::size_t f = 0; f < frequencies.size(); ++f) {
      for (std::size_t r = 0; r < runs.size(); ++r, ++k) {
        const ScenarioResult& result = results[k];
        out.samples += result.samples;
        const ScenarioMetrics& m = result.metrics;
        if (result.diverged || std::isnan(m.fundamental_gain)) {
          c.s[r][f] = {kNaN, kNaN};
          diverged[r] = true;
        } else {
          c.s[r][f] = 1.0 + std::polar(m.fundamental_gain, m.fundamental_phase);
        }
      }
    }
    c.diverged = static_cast<std::size_t>(std::count(diverged.begin(), diverged.end(), true));
    FindPeak(c);
    out.curves.push_back(std::move(c));
  }
  out.runs = all.size();
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::vector<RequirementCheck> SensitivityChecks(const ColumnRequirements& requirements,
                                                const ColumnSensitivity& sensitivity) {
  if (!requirements.max_sensitivity_db) return {};
  const SensitivityCurve& worst = sensitivity.worst_curve();
  RequirementCheck check;
  check.name = "max_sensitivity_db";
  check.required = *requirements.max_sensitivity_db;
  check.achieved = worst.peak_db;
  check.upper_bound = true;
  check.met = worst.peak_db <= check.required;
  check.worst_plant = worst.runs.empty() ? "" : worst.runs[worst.worst];
  // A plant meets the bound when every run of it (each delay, both amplitudes) does.
  std::map<std::size_t, bool> plants;
  for (const SensitivityCurve& c : sensitivity.curves) {
    for (std::size_t r = 0; r < c.runs.size(); ++r) {
      bool met = true;
      for (const std::complex<double>& v : c.s[r]) met = met && Db(std::abs(v)) <= check.required;
      auto [plant, fresh] = plants.emplace(c.plant[r], true);
      plant->second = plant->second && met;
    }
  }
  check.plants = static_cast<int>(plants.size());
  for (const auto& [plant, met] : plants) check.plants_met += met ? 1 : 0;
  return {check};
}

std::string SensitivityText(const ColumnSensitivity& sensitivity) {
  std::ostringstream out;
  out << "  " << sensitivity.column << ": peak |S|";
  for (std::size_t i = 0; i < sensitivity.curves.size(); ++i) {
    const SensitivityCurve& c = sensitivity.curves[i];
    out << (i == 0 ? " " : "; ") << Num(c.peak_db, "%.2f") << " dB at "
        << Num(c.peak_frequency_hz, "%.4g") << " Hz";
    if (!c.runs.empty()) out << " (" << c.runs[c.worst] << ")";
    out << " at " << FormatQuantity(c.amplitude, Quantity::kLength);
    if (c.diverged > 0) out << ", " << c.diverged << " runs diverged";
  }
  out << "\n";
  const SensitivityCurve& worst = sensitivity.worst_curve();
  if (!worst.frequency_hz.empty() && worst.peak_frequency_hz == worst.frequency_hz.back())
    out << "    the peak is at the last frequency: |S| may peak above it (the spec's sweep sets "
           "the frequencies)\n";
  return out.str();
}

nlohmann::json SensitivityToJson(const ColumnSensitivity& sensitivity) {
  nlohmann::json curves = nlohmann::json::array();
  for (const SensitivityCurve& c : sensitivity.curves) curves.push_back(CurveToJson(c));
  return {{"peak_db", NumberOrNull(sensitivity.peak_db())},
          {"curves", curves},
          {"runs", sensitivity.runs},
          {"samples", sensitivity.samples},
          {"seconds", sensitivity.seconds}};
}

}  // namespace piezotune
