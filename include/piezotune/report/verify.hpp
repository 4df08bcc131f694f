#pragma once
// `verify`: does a gain table still meet its spec on a model? One row per column and
// requirement.
//
// Every column of the gain table is assessed by the tuner's own AssessColumn (tuning/
// assessment.hpp) on the spec's robust set (ScenarioFactory, tuning/scenario_set.hpp):
// the spec column of the same name gives the reference and the requirements, the gain
// table gives the gains and the variant, the spec gives the sensor, U and the robust
// set, so verify and tune judge a table by the same simulations. Ts is the table's (what
// the target runs); a spec Ts that differs is noted. Rows: each requirement the spec
// sets for the column, plus max |u_cmd| <= the spec's limit for every column, plus a
// "diverged_runs = 0" row when any run diverged. A spec column the table lacks is a
// failing "column_present" row. A table column the spec lacks is bad input.
//
// Units in rows: max_error_percent [%], max_abs_u [V], settling_time [s],
// min_bandwidth [Hz], max_peaking_db [dB], max_velocity_estimate_error_percent [%],
// feasibility_bound [V] (a plant above U that the spec does not exclude), diverged_runs
// and column_present [-], and the margins a column requires (min_delay_margin_samples
// [samples], min_gain_margin_db [dB], min_uncertainty_scale [-], min_noise_std [m]), and
// max_sensitivity_db [dB], the peak of the loop's |S| (tuning/sensitivity.hpp).

#include <cstdint>
#include <string>
#include <vector>

#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/io/progress.hpp"
#include "piezotune/tuning/margins.hpp"
#include "piezotune/tuning/sensitivity.hpp"
#include "piezotune/tuning/spec_file.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune::report {

struct VerifyRow {
  std::string column;       // gain-table column
  std::string requirement;  // "max_error_percent", "max_abs_u_V", "settling_time_s", ...
  std::string comparison;   // "<=" (achieved must not exceed) or ">=" (must reach)
  std::string unit;         // of required and achieved ("%", "V", "s", "Hz")
  double required = 0.0;
  double achieved = 0.0;  // worst case over the robust set; +inf (or -inf) when diverged
  double margin = 0.0;    // positive when met: required - achieved (<=), achieved - required (>=)
  bool pass = false;
  // Plants where the requirement is measured, and how many of them meet it on their own
  // (every delay and noise seed): the share of the set behind the worst case.
  int plants = 0, plants_met = 0;
  std::string limited_by{};  // a margin row: the plant (and delay) at the margin's first failure
};

struct VerifyResult {
  std::vector<VerifyRow> rows;
  bool all_pass = false;
  std::size_t scenarios = 0;       // closed-loop runs simulated
  std::int64_t samples = 0;        // controller samples simulated
  std::size_t plants = 0;          // plants in the robust set
  int noise_seeds = 0;             // sensor-noise realisations per plant
  std::size_t delays = 1;          // measurement delays per plant
  double seconds = 0.0;            // wall time of the simulations
  std::vector<std::string> notes;  // e.g. a Ts that differs between table and spec
  // Per column: the worst plant (and delay) of the error, and the feasibility bound with
  // the plants above U (left out of the runs when the spec says "infeasible": "exclude").
  // Also the observer's health: worst steady-state RMS of x1_hat - x [% of the scale]
  // and of x2_hat - (x_{k+1}-x_k)/Ts [% of the peak reference rate].
  struct ColumnRobustness {
    std::string column, worst_plant;
    nlohmann::json feasibility;
    double position_estimate_rms_percent = 0.0, velocity_estimate_rms_percent = 0.0;
    // The worst error, a sine column's misalignment floor and the time after which every
    // run stays within max_error_percent (ColumnAssessment; NaN: not measured).
    double worst_error_percent = 0.0, misalignment_floor_percent = 0.0, error_convergence_s = 0.0,
           required_error_percent = 0.0;
  };
  std::vector<ColumnRobustness> robustness;
  // What the table says of each column's search: how many of its starts agree (a batched
  // search's tables only; a column with too few is warned of).
  struct ColumnSearch {
    std::string column;
    SearchAgreement agreement;
  };
  std::vector<ColumnSearch> searches;
  // Per column, with --margins or when the spec requires a margin of it (tuning/margins.hpp).
  std::vector<ColumnMargins> margins;
  double margin_seconds = 0.0;  // wall time of the margins' simulations
  // Per column, with --sensitivity or when the spec bounds max_sensitivity_db: S and T of
  // the loop over the robust set (tuning/sensitivity.hpp).
  std::vector<ColumnSensitivity> sensitivity;
  double sensitivity_seconds = 0.0;

  std::vector<const VerifyRow*> failures() const;
};

struct VerifyOptions {
  int threads = 0;  // RunBatch threads (0: all); the verdict does not depend on it
  // Every column's margins (else only those of columns whose spec requires one); the margin
  // requirements are rows: min_delay_margin_samples [samples], min_gain_margin_db [dB],
  // min_uncertainty_scale [-], min_noise_std [m].
  bool margins = false;
  // Every column's sensitivity S and T (else only of columns whose spec sets
  // max_sensitivity_db, a row [dB]).
  bool sensitivity = false;
  ProgressOptions progress;
};

// Throws InputError for a table column the spec does not know.
VerifyResult VerifyGainTable(const ModelFile& model, const std::string& model_file,
                             const GainTable& table, const TuningSpec& spec,
                             const VerifyOptions& options = {});

// The rows as a fixed-width table for people (settling in ms) and as JSON (SI).
std::string VerifyTable(const VerifyResult& result);
nlohmann::json VerifyToJson(const VerifyResult& result);

}  // namespace piezotune::report
