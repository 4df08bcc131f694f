#pragma once
// The self-contained HTML report: one file, no external resource, that
// opens offline. Plots are gnuplot SVGs inlined into the page (report/plot.hpp).
//
// Sections:
//  - Model: parameters with standard errors (square roots of model.json's covariance
//    diagonal), the correlation matrix, derived figures (resonance, damping, hysteresis
//    saturation), the fit report, and the hysteresis loop y(u) of the model under a
//    quasi-static sine of amplitude U.
//  - Records (--data): for each record the measured vs simulated output, the residual,
//    and its loop y against u, measured and modelled. The simulation is the model's
//    free run on the record's input (SimulateScenario, LoopMode::kOpenLoop, from rest),
//    plus the constant output offset that fits the record best (least squares), as
//    `validate` scores it (its default, --refit offset); the offset is stated.
//  - Frequency response (--data records that are broadband, identification/frf.hpp): the
//    measured FRF with its 95 % band against the model's linear part and the model
//    simulated on the record's input and estimated the same way, magnitude and phase; the
//    coherence; the frequency-domain fit and the misfit warning.
//  - Gain table: gains, variant, Ts, U; per column, the closed loop on the model
//    (ScenarioForColumn): tracking xd and x, the error, the command and applied voltage
//    with the +-U lines, the observer's estimates against the true x and x'; the step
//    response with the 10%/90% levels, the 2% band and the settling time marked; the
//    closed-loop magnitude of the harmonic sweep (ExpandSweep + RunBatch +
//    BandwidthFromSweep) with the -3 dB line and the bandwidth.
//  - Verification (with a spec): the rows of `verify`.
//  - Margins (when `verify` found them: VerifyOptions::margins, or a spec that requires a
//    margin): per column a chart of one panel per margin with the requirement's line, and
//    what limits each margin and where the loop turns unstable (docs/report.md).
//  - Sensitivity (when `verify` measured it: VerifyOptions::sensitivity, or a spec that
//    bounds max_sensitivity_db): per column the Bode plots of S and T over the robust set.
// Long traces are downsampled for drawing (min/max per bucket, report/plot.hpp); the
// metrics are computed by the simulator on every sample.

#include <optional>
#include <string>
#include <vector>

#include "piezotune/io/csv.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/io/progress.hpp"
#include "piezotune/report/verify.hpp"
#include "piezotune/sim/measurement.hpp"
#include "piezotune/sim/metrics.hpp"
#include "piezotune/sim/signal.hpp"

namespace piezotune::report {

struct ReportInputs {
  std::string model_path;
  ModelFile model;
  std::string gains_path;  // empty: no gain-table sections
  std::optional<GainTable> gains;
  std::string spec_path;  // empty: no verification section
  std::optional<VerifyResult> verification;
  MeasurementModel measurement;    // sensor of the closed-loop runs (the spec's, else ideal)
  std::vector<Record> records;     // --data
  std::vector<std::string> notes;  // said at the top with the model's warnings
};

struct ReportOptions {
  std::size_t max_points = 1600;  // per drawn series: smooth at 620 px, a few MB per report
  int threads = 0;                // RunBatch threads (0: all); the report does not depend on it
  // The step of the step responses and the sweep of the magnitude plots (docs/design.md,
  // "Scenarios and metrics"); `report --spec` uses the spec's step test and sweep. A step
  // column's step response is of its own reference.
  std::string step = "step:height=5e-05";
  std::string sweep = "sweep:from=1,to=1000,points=16,amplitude=5e-05";
  ProgressOptions progress;  // stderr progress of the simulations and the drawing
};

// A record against the model: the free run on the record's input from rest
// (SimulateScenario, LoopMode::kOpenLoop, the input as the spline through the samples),
// plus the least-squares constant offset; fit % = 100 (1 - ||y - y_hat|| / ||y - mean y||).
struct RecordComparison {
  std::vector<double> y_hat;  // model output incl. offset [m], one per sample
  double offset = 0.0;        // [m]
  double fit_percent = kNotMeasured, rmse = kNotMeasured,
         max_error = kNotMeasured;  // [%], [m], [m]
  bool diverged = false;
};
RecordComparison CompareRecord(const PlantParameters& model, const Record& record);

// Builds the HTML page. Throws InputError for unusable inputs and std::runtime_error if
// gnuplot is missing or fails.
std::string BuildReport(const ReportInputs& inputs, const ReportOptions& options = {});

}  // namespace piezotune::report
