#pragma once
// The analysis step of robust tuning (tuner.hpp): at fixed gains, how bad is each plant
// of the robust set, and which plant of the box is worst? The whole set is one RunBatch
// call (every plant at every delay and noise seed), scored per plant with the column's
// own objective and constraints (ScoreRuns). The box search maximises Badness over the
// box's relative offsets with NLopt's BOBYQA, starting from the worst plant of the set
// that lies in the box; plants outside the feasible part of the box (bound > U, with
// "infeasible": "exclude") or invalid ones score 0 and so are never chosen.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "piezotune/tuning/objective.hpp"
#include "piezotune/tuning/scenario_set.hpp"
#include "piezotune/tuning/tuner.hpp"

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
  std::int64_t samples = 0;  // controller samples simulated (set and search)
};

struct WorstCaseSearch {
  int evaluations = 0;            // 0: no box search
  std::uint64_t plant_index = 0;  // numbers the search's plants (their noise stream)
};

WorstCaseResult AnalyzeWorstCase(const TuningSpec& spec, const ScenarioFactory& factory,
                                 const Signal& reference, const Variant& variant,
                                 const GainSet& gains, const std::vector<std::size_t>& plants,
                                 const ObjectiveSpec& objective,
                                 const ColumnConstraints& constraints,
                                 const WorstCaseSearch& search, int threads);

// The cost by which the analysis ranks plants: the cost if feasible, else
// kInfeasibleCost * (1 + violation), so any violation ranks above any cost.
double Badness(const Evaluation& evaluation);

// The analysis rounds of one column (tuner.hpp), after `outcome` was tuned on `active`
// (the runs of the plants `active_plants`): up to spec.analysis.rounds times, analyse the
// whole set `whole` at the gains, grow the active set by the worst plant not yet in it
// and by the box search's plant when they are significantly worse, and `polish` (retune
// on the grown set from the current decision vector, or from each of a batched search's
// candidates). Then keep the round's gains that do best on the whole set, or the final
// candidate (outcome.candidates, decision vectors mapped by `to_gains`) that does better
// there, and fill outcome.analysis. `stopped` ends the rounds early (the outcome keeps what
// it has); `progress` is told the samples each analysis ran.
void WorstCaseRounds(const TuningSpec& spec, const ScenarioFactory& factory,
                     const SpecColumn& column, const Variant& variant,
                     const ColumnConstraints& constraints, const std::vector<std::size_t>& whole,
                     std::vector<std::size_t> active_plants, std::vector<Scenario> active,
                     const std::function<ColumnOutcome(const std::vector<Scenario>& active,
                                                       const ColumnOutcome& current)>& polish,
                     const std::function<bool()>& stopped,
                     const std::function<void(std::int64_t samples)>& progress,
                     const std::function<GainSet(const std::vector<double>& x)>& to_gains,
                     int threads, ColumnOutcome& outcome);

}  // namespace piezotune
