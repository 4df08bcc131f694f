#pragma once
// The closed loop's sensitivity S and complementary sensitivity T in the frequency domain
// (docs/robust-tuning.md "Sensitivity"), as describing functions measured by simulation
// through the one closed loop: a stepped sine d = a sin(2 pi f t) at the plant's output (the
// sensor reads x + d: Scenario::output_disturbance), the reference held at zero (a sine
// column's at amplitude 0, so that its internal model keeps the reference's period), the
// spec's sensor (delays, quantiser) without its noise. Over the last whole periods of each run
// (a quarter of it), the fundamental of x gives X1 / D1, and
//   S = (X1 + D1) / D1 = 1 + X1 / D1   (the measured output over the disturbance)
//   T = -X1 / D1 = 1 - S               (the tip's response to it, sign reversed)
// which in a linear loop are 1 / (1 + L) and L / (1 + L) at the plant's output (MATLAB's
// getSensitivity / getCompSensitivity there). Every frequency x plant x delay of the robust
// set (the column's reference's exclusions) runs in one RunBatch, at the reference's
// amplitude and at kSmallAmplitudeFraction of it. The peak of |S| over the frequencies and the
// set bounds the classical margins (|S| <= Ms: gain margin >= Ms / (Ms - 1), phase margin >=
// 2 asin(1 / (2 Ms))): the stand-in for a disk margin that `max_sensitivity_db` bounds.

#include <complex>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "piezotune/io/model_file.hpp"
#include "piezotune/sim/batch.hpp"
#include "piezotune/sim/bode.hpp"
#include "piezotune/tuning/assessment.hpp"
#include "piezotune/tuning/scenario_set.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune {

inline constexpr double kSmallAmplitudeFraction = 0.1;  // of the reference's amplitude
// A stepped sine's run: max(kSensitivityMinSeconds, kSensitivityPeriods periods) [s].
inline constexpr double kSensitivityMinSeconds = 0.5;
inline constexpr double kSensitivityPeriods = 16.0;
// Without a sensitivity_sweep in the spec: kSensitivityPoints log-spaced frequencies from the
// bandwidth sweep's first (at most a tenth of the top) to kSensitivityTopOfNyquist of the
// Nyquist frequency (2 kHz at Ts = 0.2 ms), where |S| of a sampled loop peaks.
inline constexpr int kSensitivityPoints = 30;
inline constexpr double kSensitivityTopOfNyquist = 0.8;

// The frequencies S and T are measured at: the spec's sensitivity_sweep's, else the default
// above [Hz].
std::vector<double> SensitivityFrequencies(const TuningSpec& spec);

// The stepped sine at `frequency` [Hz] of amplitude `amplitude` [m] on each of `runs` (a
// column's robust runs): the output disturbance, the reference at zero, no sensor noise, and
// the run length above.
std::vector<Scenario> SensitivityScenarios(const std::vector<Scenario>& runs, double frequency,
                                           double amplitude);

// S over the frequencies for each run of one amplitude; T = 1 - S.
struct SensitivityCurve {
  double amplitude = 0.0;  // of the injected sine [m]
  std::vector<double> frequency_hz;
  std::vector<std::string> runs;                     // plant and delay, per run
  std::vector<std::size_t> plant;                    // per run: its plant (factory.plants())
  std::vector<std::vector<std::complex<double>>> s;  // [run][frequency]; NaN where it diverged
  std::size_t worst = 0;          // the run with the highest peak |S| (the first diverged)
  double peak_db = kNotMeasured;  // max |S| over frequencies and runs [dB]; +inf: diverged
  double peak_frequency_hz = kNotMeasured;
  std::size_t diverged = 0;  // runs that diverged at some frequency
};

struct ColumnSensitivity {
  std::string column;
  std::vector<SensitivityCurve> curves;  // at the reference's amplitude, then the small one
  std::size_t runs = 0;
  std::int64_t samples = 0;
  double seconds = 0.0;
  // The curve with the highest peak |S|, and that peak [dB].
  const SensitivityCurve& worst_curve() const;
  double peak_db() const { return worst_curve().peak_db; }
};

// S and T of one column (`gains`, `variant`) over `factory`'s robust set (nominal_only: the
// nominal plant at the first delay only).
ColumnSensitivity ComputeSensitivity(const TuningSpec& spec, const ScenarioFactory& factory,
                                     const SpecColumn& column, const GainSet& gains,
                                     const Variant& variant, const BatchOptions& batch,
                                     bool nominal_only = false);

// The column's max_sensitivity_db as a check (an upper bound on the peak of |S| over both
// amplitudes), the worst plant its run; nothing when the column does not bound it.
std::vector<RequirementCheck> SensitivityChecks(const ColumnRequirements& requirements,
                                                const ColumnSensitivity& sensitivity);

// One run's S, or (complementary) its T = 1 - S: their Bode plots are MagnitudeDb and
// UnwrappedPhaseDeg (sim/bode.hpp) of it.
std::vector<std::complex<double>> SOrT(const std::vector<std::complex<double>>& s,
                                       bool complementary);
// The lowest and highest |S| (or |T|) over the curve's runs at each frequency [dB] (NaN where
// every run diverged).
void SensitivityBand(const SensitivityCurve& curve, bool complementary, std::vector<double>& lo,
                     std::vector<double>& hi);

// "peak |S| 4.1 dB at 251 Hz (corner ..., delay 1) at 50 um; 3.9 dB at 251 Hz at 5 um".
std::string SensitivityText(const ColumnSensitivity& sensitivity);

// Per curve: amplitude_m, frequency_hz, peak_db, peak_frequency_hz, worst_run, diverged_runs,
// the band over the runs (s_min_db, s_max_db, t_min_db, t_max_db per frequency), and S and T of
// the nominal run and of the worst run (magnitude_db, phase_deg per frequency).
nlohmann::json SensitivityToJson(const ColumnSensitivity& sensitivity);

}  // namespace piezotune
