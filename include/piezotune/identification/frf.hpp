#pragma once
// The measured frequency response (FRF) of a record, input u [V] to output y [m], and its
// comparison with the model's (docs/workflow.md, "Check the model in the frequency domain").
//
// Estimator: Welch-averaged H1. The record is cut into segments of L samples with 50 %
// overlap (hop floor(L/2)), each segment's mean removed and a Hann window applied; with
// U_i, Y_i the segments' discrete Fourier transforms (Eigen's FFT),
//   H1(f) = sum_i conj(U_i) Y_i / sum_i |U_i|^2,
//   coherence(f) = |sum_i conj(U_i) Y_i|^2 / (sum_i |U_i|^2 sum_i |Y_i|^2)   in [0, 1],
// at the bins f_k = k / (L Ts) inside the band [from, to]. L = ceil(1 / (resolution Ts)).
// The 95 % band is the normal approximation of the random error of H1 (Bendat & Piersol,
// Random Data, "Statistical errors in frequency response estimates"):
//   eps = sqrt(1 - coherence) / (sqrt(coherence) sqrt(2 n_d)),   n_d the number of segments,
//   |H| (1 -+ 1.96 eps)   and   phase -+ 1.96 eps [rad],
// valid when eps is small (coherence near 1 or many segments); where 1 - 1.96 eps <= 0 the
// band has no lower magnitude bound. The phase is unwrapped along frequency.
//
// The model's responses at the same bins: the linear part (v -> x, creep included, h = 0),
// the exact sampled response at the record's Ts for its inter-sample behaviour,
//   zoh: C (zI - Phi)^-1 Gamma_v,   foh: C (zI - Phi)^-1 (Gamma_v + (z - 1) Gamma_ramp,v),
//   z = exp(j 2 pi f Ts), times z^-d for an input delay of d samples (discrete_plant.hpp);
// and the describing function of the whole model at the record's amplitude: the model
// simulated on the record's own input (SimulateRecord) and estimated by the same segments.

#include <complex>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "piezotune/io/csv.hpp"
#include "piezotune/model/plant_parameters.hpp"
#include "piezotune/sim/bode.hpp"

namespace piezotune::identification {

inline constexpr int kMinFrfAverages = 4;            // fewer segments is "too short"
inline constexpr double kCoherentThreshold = 0.9;    // points compared: coherence above it
inline constexpr double kConfidenceQuantile = 1.96;  // 95 % two-sided, normal
inline constexpr double kMisfitMagnitudeDb = 2.0;    // flag: |magnitude error| above [dB]
inline constexpr double kMisfitPhaseDeg = 10.0;      // flag: |phase error| above [deg]
inline constexpr std::size_t kMinBroadbandPoints =
    10;  // excited coherent bins of a broadband record
// A bin is excited when its input power sum_i |U_i|^2 is at least this fraction of the
// band's largest: a sine's leakage is not, a multisine's tones and a chirp's sweep are.
inline constexpr double kExcitedPowerFraction = 1e-2;

// The longest segment of the default resolution without a band [samples]: 32768
// frequencies, where a long record's finest resolution would take segments of millions of
// samples (and their spectra's memory) for a resolution nobody asked for.
inline constexpr std::size_t kMaxDefaultSegment = std::size_t{1} << 16;

// What to estimate. A band of 0, 0 is the default: from the resolution to the last bin
// below the Nyquist frequency. A resolution of 0 is the default: half the band's lower
// edge, never finer than the record allows with kMinFrfAverages segments; without a band
// the finest the record allows, in segments of at most kMaxDefaultSegment samples.
struct FrfOptions {
  double from = 0.0, to = 0.0;  // band [Hz]
  double resolution = 0.0;      // frequency resolution df [Hz]

  void Validate() const;  // throws InputError naming the field
};

// The segmentation of one record, as used.
struct FrfPlan {
  double sample_time = 0.0;     // [s]
  double from = 0.0, to = 0.0;  // band [Hz]
  double resolution = 0.0;      // 1 / (L Ts) [Hz]
  std::size_t segment_length = 0, hop = 0;
  int averages = 0;
  std::size_t first_bin = 0, last_bin = 0;  // bins from .. to, inclusive
};

// Checks the record (InputError naming its file: at least two samples, uniform and
// increasing time, an input that is not constant) and the options against it (a band top
// below the Nyquist frequency, at least kMinFrfAverages segments, a bin in the band).
FrfPlan PlanFrf(const Record& record, const FrfOptions& options);

struct FrfEstimate {
  std::vector<double> frequency;               // [Hz]
  std::vector<std::complex<double>> response;  // H1 [m/V]
  std::vector<double> coherence;               // [-]
  std::vector<double> input_power;             // sum_i |U_i|^2 [V^2], for the excited bins
  int averages = 0;
};

// H1 and coherence of y over u (equal lengths, as planned) at the plan's bins.
FrfEstimate EstimateFrf(std::span<const double> u, std::span<const double> y, const FrfPlan& plan);

// Magnitude [dB re 1 m/V], phase unwrapped along frequency [deg] and the 95 % band.
struct FrfBode {
  std::vector<double> magnitude_db, phase_deg;
  std::vector<double> magnitude_low_db, magnitude_high_db;  // low: -inf where unbounded
  std::vector<double> phase_low_deg, phase_high_deg;
};
FrfBode BodeOf(const FrfEstimate& estimate);
// Magnitude and unwrapped phase of any response: MagnitudeDb, UnwrappedPhaseDeg (sim/bode.hpp).

// The linear part's exact sampled response at `frequency` [Hz] (see above).
std::vector<std::complex<double>> LinearResponse(const PlantParameters& parameters,
                                                 double sample_time, Intersample intersample,
                                                 int delay, std::span<const double> frequency);

// A model response against the measured one over the points compared: coherence above
// kCoherentThreshold at an excited bin (input power at least kExcitedPowerFraction of the
// band's largest; with few averages a bin the input does not reach can read coherent by
// chance, or through the quantiser, which follows the input): fit % = 100 (1 - ||H_meas - H_model||
// / ||H_meas||) over the complex points, the largest |20 log10 |H_model / H_meas|| [dB] and
// |arg(H_model / H_meas)| [deg] with the frequency of each. NaN throughout when there is no
// coherent point.
struct FrfComparison {
  std::size_t coherent_points = 0;  // the points compared
  double fit_percent = 0.0;
  double max_magnitude_error_db = 0.0, max_magnitude_error_frequency = 0.0;  // [dB], [Hz]
  double max_phase_error_deg = 0.0, max_phase_error_frequency = 0.0;         // [deg], [Hz]
};
FrfComparison CompareFrf(const FrfEstimate& measured, std::span<const std::complex<double>> model);
// The points CompareFrf compares, one flag per frequency.
std::vector<bool> ComparedPoints(const FrfEstimate& estimate);
// Which points those are, as text: "coherence above 0.9, input within 20 dB of its peak".
std::string ComparedPointsRule();

// The model against one record: both responses, both comparisons and the misfit flag
// (against the simulated model: magnitude error above kMisfitMagnitudeDb or phase error
// above kMisfitPhaseDeg), with its warning.
struct FrfModelCheck {
  std::vector<std::complex<double>> linear, simulated;
  FrfComparison against_linear, against_simulated;
  bool misfit = false;
  std::string warning;  // "" unless misfit
};
FrfModelCheck CheckFrfAgainstModel(const PlantParameters& parameters, int delay,
                                   const Record& record, const FrfPlan& plan,
                                   const FrfEstimate& measured);

// True when the estimate has at least kMinBroadbandPoints points to compare (coherent and
// excited, as CompareFrf's): the record is broadband enough for validate and the report.
bool IsBroadband(const FrfEstimate& estimate);

// One record's FRF as `piezotune frf` and validate report it: the plan, the estimate and,
// given a model, its check.
struct FrfReport {
  std::string file;
  FrfPlan plan;
  FrfEstimate measured;
  std::optional<FrfModelCheck> model;
};
FrfReport MeasureFrf(const Record& record, const FrfOptions& options,
                     const std::optional<PlantParameters>& model, int delay);

// The record's FRF at the default band and resolution against the model, when it can be
// estimated (PlanFrf accepts the record) and the record IsBroadband; else nullopt. What
// validate and the report show for each record.
std::optional<FrfReport> BroadbandFrf(const Record& record, const PlantParameters& model,
                                      int delay);

// FRF.json's content (docs/formats.md, "FRF.json"), the record's file and checksum aside:
// frequency_hz, magnitude_db, phase_deg, coherence, the 95 % band, the plan and, with a
// model, "model" (both responses as real/imag [m/V] and Bode) and "comparison".
nlohmann::json FrfReportToJson(const FrfReport& report);
// {"coherent_points", "coherence_threshold", "against_linear": {...},
//  "against_simulated": {...}, "misfit", "warning"}: FRF.json's and validate's.
nlohmann::json FrfCheckToJson(const FrfModelCheck& check);
// The estimate's plan in a line, then the comparison in two ("against the linear part:
// fit 97.1 %, max |magnitude error| 0.31 dB at 988 Hz, ...").
std::string FormatFrfReport(const FrfReport& report);

}  // namespace piezotune::identification
