#include "piezotune/tuning/tune_run.hpp"

#include <algorithm>

namespace piezotune {

std::int64_t PlannedEvaluations(const TuningSpec& spec) {
  return static_cast<std::int64_t>(spec.algorithm.column_budget()) *
         static_cast<std::int64_t>(spec.columns.size() * spec.variants_to_search().size());
}

double WorkShare(const TuneProgress& p) {
  return p.work_total > 0 ? static_cast<double>(p.work_done) / static_cast<double>(p.work_total)
                          : 0.0;
}

std::string ProgressText(const TuneProgress& p) {
  return "evaluations " + std::to_string(p.evaluations) + ", best cost (* infeasible so far) " +
         p.detail;
}

bool HasGainTable(const TuneResult& result, bool stopped) {
  if (result.refused) return false;
  const VariantOutcome& winner = result.variants[static_cast<std::size_t>(result.winner)];
  if (winner.feasible) return true;
  return stopped && std::any_of(winner.columns.begin(), winner.columns.end(),
                                [](const ColumnOutcome& c) { return c.feasible; });
}

}  // namespace piezotune
