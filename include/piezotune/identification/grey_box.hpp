#pragma once
// Identification of the plant from recorded data (docs/design.md, "Identification"):
// ARMAX dynamics and grey-box output-error fits of the continuous model through the core's exact
// sampled-data plant, in Ceres, with standard errors, correlations and the unknowns the
// data cannot determine.
//
// Output error. Residuals r_k = (y_k - y_hat_k) / L over every sample of every fitting
// record (L = LengthUnit of the records, parameterization.hpp), y_hat the free-run
// simulation of record_model.hpp evaluated with DiscretePlant<ceres::Jet> inside a
// DynamicAutoDiffCostFunction, one parameter block per unknown (coordinates in
// parameterization.hpp). Unknowns: the plant's a b dp A B C [tau_i k_i], shared by all
// records, and per record its output offset and its Bouc-Wen state h0 before the record.
//
// Structures (the unknowns before `fixed`):
//   armax       ARMAX(na,nb,nc,nk) by prediction error (armax.hpp) on the fitting records,
//               then a, b, dp by the ZOH pole map; the other parameters are kept.
//   dynamics    a, b, dp, offset, h0                (A, B, C, creep held)
//   hysteresis  dp, A, B, C, creep, offset, h0       (a, b held)
//   joint       all of them
// Held unknowns keep their initial values: the plant's from `initial` (--model) or,
// without it, from the automatic start; offset and h0 at 0.
//
// Automatic start (no `initial`): a, b from ARMAX(2,2,2,1) on the fitting record with the
// shortest sample time when it gives under-damped poles and a free-run fit of at least
// kArmaxStartMinFit, else the seed paper's values. Then, since h = A*g(v; B, C) with
// dg/dv = 1 - B s g - C |g| is linear in A, for each (B, C) of a small grid dp, A and the
// offsets follow from one linear least-squares fit of y = dp L[v] - A L[g] + offset (L the
// linear dynamics, from DiscretePlant), and the best grid point starts the nonlinear fit.
// Creep elements start at tau log-spaced over the records' length and k = 0.05 dp.
//
// Input delay: every delay 0..max_delay samples is fitted; the smallest cost wins.
//
// Uncertainty. (J^T J)^-1 from the SVD of the column-equilibrated J (EquilibratedInverse,
// include/piezotune/internal/identification/covariance.hpp), so no unit of the record's numbers
// changes the relative standard errors. The white-noise covariance sigma^2 (J^T J)^-1, sigma^2 =
// SSR / (N - p), is reported as std_error_white; the reported std_error is the sandwich (J^T J)^-1
// S (J^T J)^-1 with S the Bartlett (Newey-West) long-run covariance of the scores g_k = J_k' r_k,
// bandwidth ceil(sqrt(N)) samples in each record, which equals the former for white residuals and
// stays right when they are correlated: a 50 nm quantiser holds its error for tens of samples near
// the turning points of a slow sine, and model error on real data is correlated over a cycle. Both
// are mapped to SI by the delta method. An unknown is "not identifiable from these records" when
//  - (a, b) the model's resonance 1/(2 pi sqrt(a)) is above the Nyquist frequency of
//    every fitting record: the samples alias it, whatever the fit makes of a, b;
//  - the column-scaled J^T J is numerically singular (an eigenvalue below kRankTolerance
//    of the largest) along a direction it dominates;
//  - its standard error exceeds its own scale: |value| for a, b, dp, A, B, tau; B for C;
//    dp for k; the record's output spread for an offset; A/(B+C) for h0.
// Such unknowns are held: a and b of an unresolved resonance at their initial values
// (what the fit made of them is aliasing) with the fit repeated, the others where the fit
// left them (the data are indifferent along their direction, so the fit stays the same).
// The covariance is the conditional one of the rest. When a or b is among them the report
// says that the dynamics are not identifiable from these records. A B pressed against
// B > |C| is reported in its note.

#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "piezotune/identification/armax.hpp"
#include "piezotune/identification/fit_metrics.hpp"
#include "piezotune/identification/record_model.hpp"
#include "piezotune/io/csv.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/model/plant_parameters.hpp"

namespace piezotune::identification {

// Eigenvalue ratio of the column-scaled J^T J below which a direction is numerically
// absent: J^T J is formed in double, so about sqrt(machine epsilon) of the scaled columns.
inline constexpr double kRankTolerance = 1e-10;
inline constexpr double kArmaxStartMinFit = 90.0;  // [%] free-run fit to trust ARMAX's a, b

enum class Structure { kArmax, kDynamics, kHysteresis, kJoint };
std::string StructureName(Structure structure);
// "armax" | "dynamics" | "hysteresis" | "joint"; throws InputError naming `what`.
Structure ParseStructure(std::string_view text, std::string_view what);

struct IdentificationOptions {
  Structure structure = Structure::kJoint;
  // Unknowns held at their initial values: a b dp A B C tau1 k1 ... offset h0.
  std::vector<std::string> fixed;
  std::optional<PlantParameters> initial;  // start and held values; none: automatic
  int num_creep = 0;                       // creep elements to fit when `initial` is unset
  int max_delay = 0;                       // input delays 0..max_delay are tried [samples]
  ArmaxOrders armax;                       // structure armax
  int max_iterations = 200;
  // Threads for the independent parts (start grid, one fit per delay); every Ceres solve
  // runs on one thread, so the result is bit-identical for any count. 0: all cores.
  int threads = 0;

  void Validate() const;  // throws InputError naming the option
};

inline constexpr double kNotAvailable = std::numeric_limits<double>::quiet_NaN();

struct ParameterEstimate {
  std::string name, unit;
  int record = -1;                         // -1: plant parameter; else the fitting record's index
  double value = 0.0;                      // SI
  double initial = 0.0;                    // SI
  double std_error = kNotAvailable;        // SI, sandwich form; NaN when held or not identifiable
  double std_error_white = kNotAvailable;  // SI, sigma^2 (J'J)^-1 (white residuals assumed)
  bool free = false;                       // estimated (not held by structure or --fix)
  bool identifiable = true;                // false: held at `initial` because the data cannot tell
  std::string note;                        // why not identifiable
};

struct RecordFit {
  std::string file;
  std::string output_column, output_unit;  // as read (Record's): "position", "nm"
  bool held_out = false;
  std::size_t samples = 0;
  double sample_time = 0.0;  // [s]
  RecordState state;         // fitted (fit records) or refitted (held-out) offset, h0
  FitMetrics simulation;     // free-run
  FitMetrics one_step;       // one-step-ahead prediction
};

struct SolverReport {
  std::string termination;  // Ceres' message
  bool converged = false;
  int iterations = 0;
  double initial_cost = 0.0, final_cost = 0.0;  // 0.5 sum r^2 [um^2]
  double seconds = 0.0;
};

struct IdentificationResult {
  Structure structure = Structure::kJoint;
  PlantParameters parameters;
  std::vector<ParameterEstimate> estimates;    // plant unknowns, then offset/h0 per record
  ParameterCovariance covariance;              // SI, identifiable free plant unknowns
  std::vector<std::string> correlation_names;  // identifiable free unknowns
  std::vector<std::vector<double>> correlation;
  std::vector<std::string> not_identifiable;
  std::string identifiability;  // one-line verdict
  double residual_std = 0.0;    // sigma [m]
  // sqrt(trace Cov_sandwich / trace Cov_white) over the estimated unknowns [-]: 1 for
  // white residuals, above 1 when they are correlated (quantisation, model error).
  double residual_correlation_factor = kNotAvailable;
  std::size_t num_residuals = 0;
  int num_estimated = 0;            // p in sigma^2 = SSR / (N - p)
  int delay = 0;                    // chosen input delay [samples]
  std::vector<double> delay_costs;  // final cost for each delay tried
  std::vector<RecordFit> records;   // fitting records, then held-out ones
  SolverReport solver;
  std::optional<ArmaxResult> armax;  // structure armax, or the automatic start
  std::string start;                 // how the start was found
};

// Fits the plant to `fit` and scores it on `fit` and `held_out` (held-out records get
// their offset and h0 refitted with the plant held, unless those are in `fixed`).
// Throws InputError on bad options or unusable records.
IdentificationResult Identify(std::span<const Record> fit, std::span<const Record> held_out,
                              const IdentificationOptions& options);

struct ValidationOptions {
  bool refit_offset = true;  // fit the output (the sensor's) offset on the record (else 0)
  bool refit_h0 = false;     // fit the initial Bouc-Wen state (else 0)
  int delay = 0;             // input delay [samples]
};

// Scores a model on one record: free-run simulation and one-step prediction, the plant
// held. The offset alone is fitted exactly (the mean of y - x over the record: the output
// is linear in it); with h0, both by the output-error fit.
RecordFit ValidateRecord(const PlantParameters& parameters, const Record& record,
                         const ValidationOptions& options);

}  // namespace piezotune::identification
