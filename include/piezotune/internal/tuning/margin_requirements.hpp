#pragma once
// The last step of Tune (tuning/tuner.hpp, "Margin requirements"): the margins of the
// winner's columns, and the margin requirements as hard constraints of their columns.

#include <atomic>
#include <string>

#include "piezotune/io/model_file.hpp"
#include "piezotune/tuning/scenario_set.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune {

struct MarginContext {
  const TuningSpec& spec;
  const ModelFile& model;
  const std::string& model_file;
  const ScenarioFactory& factory;  // the spec's
  int threads = 0;
  const std::atomic<bool>* stop = nullptr;
};

// For every column of the winner whose spec requires a margin (and every column when
// all_columns): its margins into winner.margins. A column that misses a required margin is
// retuned once on WidenedForMargins' setting and takes those gains if they meet every
// margin requirement; if still missed, the column is infeasible (margin_failure). The
// margin checks join the column's assessment. Then a column whose spec bounds the peak of
// its sensitivity (max_sensitivity_db, tuning/sensitivity.hpp) and misses it is infeasible
// (margin_failure; no repair). winner.feasible and result.feasible follow.
void MarginsOfWinner(const MarginContext& context, bool all_columns, TuneResult& result);

}  // namespace piezotune
