#pragma once
// What `piezotune tune` and piezotune.tune() both need around Tune: the evaluation
// budget, the share of the work done and its progress text, and whether the outcome
// has a gain table to write.
#include <cstdint>
#include <string>

#include "piezotune/tuning/spec_file.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune {

// The objective evaluations a tune plans: the global and the local stage's budgets (those
// of the stages it runs) for every column and every variant searched.
std::int64_t PlannedEvaluations(const TuningSpec& spec);

// The share of the work done, 0..1 (0 before the total is known). Work is counted in
// simulated samples, so a 1 Hz run weighs ten 10 Hz runs and an estimate of the time left
// is honest.
double WorkShare(const TuneProgress& progress);

// "evaluations 120, best cost (* infeasible so far) 1Hz 0.31 | 10Hz 0.42*".
std::string ProgressText(const TuneProgress& progress);

// Whether the outcome has a gain table to write: the winning variant is feasible in every
// column, or the run was stopped early (`stopped`) with a feasible column, whose table is
// marked incomplete. A complete run with an infeasible column is a negative verdict.
bool HasGainTable(const TuneResult& result, bool stopped);

}  // namespace piezotune
