#pragma once
// The analysis step of robust tuning (tuner.hpp): at fixed gains, how bad is each plant
// of the robust set, and which plant of the box is worst? The whole set is one RunBatch
// call (every plant at every delay and noise seed), scored per plant with the column's
// own objective and constraints (ScoreRuns). The box search maximises Badness over the
// box's relative offsets with NLopt's BOBYQA, starting from the worst plant of the set
// that lies in the box; plants outside the feasible part of the box (bound > U, with
// "infeasible": "exclude") or invalid ones score 0 and so are never chosen.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "piezotune/tuning/objective.hpp"
#include "piezotune/tuning/scenario_set.hpp"

namespace piezotune {

struct PlantScore {
  RobustPlant plant;
  Evaluation evaluation;
  double badness = 0.0;
  std::uint64_t run_index = 0;  // searched plants: the ForPlant index of their runs
};

struct WorstCaseResult {
  Evaluation whole_set;                // every plant of `plants` together
  std::vector<PlantScore> plants;      // per plant, in the order of `plants`
  std::optional<PlantScore> searched;  // the box search's worst plant, if it searched
  int search_evaluations = 0;
};

struct WorstCaseSearch {
  int evaluations = 0;             // 0: no box search
  std::uint64_t plant_index = 0;   // numbers the search's plants (their noise stream)
};

WorstCaseResult AnalyzeWorstCase(const TuningSpec& spec, const ScenarioFactory& factory,
                                 const Signal& reference, const Variant& variant,
                                 const GainSet& gains, const std::vector<std::size_t>& plants,
                                 const ObjectiveSpec& objective, const ColumnConstraints& constraints,
                                 const WorstCaseSearch& search, int threads);

}  // namespace piezotune
