#include "piezotune/tuning/worst_case.hpp"

#include <algorithm>
#include <cmath>
#include <nlopt.hpp>
#include <stdexcept>

#include "piezotune/sim/feasibility.hpp"

namespace piezotune {

namespace {

constexpr double kInitialStepFraction = 0.5;  // BOBYQA's first step, of the box half width
// The box search of round r numbers its plants from r * kSearchPlantsPerRound (their
// noise streams), so no two searched plants share one.
constexpr std::uint64_t kSearchPlantsPerRound = 1000003;

struct SearchState {
  const TuningSpec* spec;
  const ScenarioFactory* factory;
  const Signal* reference;
  const Variant* variant;
  const GainSet* gains;
  const ObjectiveSpec* objective;
  const ColumnConstraints* constraints;
  std::uint64_t plant_index;
  int threads;
  int evaluations = 0;
  std::optional<PlantScore> worst;
  std::int64_t samples = 0;
};

double SearchBadness(unsigned n, const double* x, double* gradient, void* data) {
  (void)gradient;
  auto& s = *static_cast<SearchState*>(data);
  const std::vector<double> offsets(x, x + n);
  RobustPlant plant = BoxPlant(s.factory->nominal(), s.spec->robustness, offsets, "search");
  try {
    plant.parameters.Validate();
  } catch (const std::invalid_argument&) {
    return 0.0;
  }
  if (s.spec->infeasible == InfeasiblePolicy::kExclude) {
    const FeasibilityBound b = InverseVoltageBound(
        plant.parameters, *s.reference, s.spec->sample_time, DefaultDuration(*s.reference));
    if (!s.factory->saturation().contains(b.min_voltage, b.max_voltage)) return 0.0;
  }
  const std::uint64_t index = s.plant_index + static_cast<std::uint64_t>(s.evaluations);
  const std::vector<Scenario> runs =
      s.factory->ForPlant(plant.parameters, index, *s.reference, *s.variant, *s.gains);
  ++s.evaluations;
  const std::vector<ScenarioResult> results = RunBatch(runs, {s.threads});
  for (const ScenarioResult& r : results) s.samples += r.samples;
  PlantScore score{std::move(plant),
                   ScoreRuns(runs, results, 0, runs.size(), *s.objective, *s.constraints), 0.0,
                   index};
  score.badness = Badness(score.evaluation);
  if (!s.worst || score.badness > s.worst->badness) s.worst = score;
  return score.badness;
}

// The gains of one round and how they do on the whole set.
struct Candidate {
  GainSet gains;
  std::vector<double> x;
  Evaluation whole;
  std::string worst;
  double worst_badness = 0.0;
};

// Gains as the analysis found them: the whole set's evaluation, and the worst plant of the
// set or of the box search.
Candidate Scored(const GainSet& gains, const std::vector<double>& x, const WorstCaseResult& w) {
  const PlantScore* worst = nullptr;
  for (const PlantScore& p : w.plants)
    if (!worst || p.badness > worst->badness) worst = &p;
  Candidate c{gains, x, w.whole_set, worst ? worst->plant.label : "", worst ? worst->badness : 0.0};
  if (w.searched && w.searched->badness > c.worst_badness) {
    c.worst = w.searched->plant.label;
    c.worst_badness = w.searched->badness;
  }
  return c;
}

bool Better(const Candidate& a, const Candidate& b) {
  if (a.whole.feasible != b.whole.feasible) return a.whole.feasible;
  return Badness(a.whole) < Badness(b.whole);
}

}  // namespace

double Badness(const Evaluation& e) {
  return e.feasible ? e.cost : kInfeasibleCost * (1.0 + std::max(e.violation, 0.0));
}

WorstCaseResult AnalyzeWorstCase(const TuningSpec& spec, const ScenarioFactory& factory,
                                 const Signal& reference, const Variant& variant,
                                 const GainSet& gains, const std::vector<std::size_t>& plants,
                                 const ObjectiveSpec& objective,
                                 const ColumnConstraints& constraints,
                                 const WorstCaseSearch& search, int threads) {
  WorstCaseResult out;
  const std::vector<Scenario> runs = factory.Robust(reference, variant, gains, plants);
  const std::vector<ScenarioResult> results = RunBatch(runs, {threads});
  out.whole_set = ScoreRuns(runs, results, 0, runs.size(), objective, constraints);
  for (const ScenarioResult& r : results) out.samples += r.samples;
  const std::size_t per_plant = factory.runs_per_plant();
  for (std::size_t i = 0; i < plants.size(); ++i) {
    PlantScore score{
        factory.plants()[plants[i]],
        ScoreRuns(runs, results, i * per_plant, (i + 1) * per_plant, objective, constraints), 0.0,
        0};
    score.badness = Badness(score.evaluation);
    out.plants.push_back(std::move(score));
  }
  const RobustnessSpec& box = spec.robustness;
  if (search.evaluations <= 0 || box.kind != RobustnessKind::kBox || box.parameters.empty() ||
      box.percent <= 0.0)
    return out;
  // Start from the worst plant of the set that lies in the box (corners and draws).
  const PlantScore* start = nullptr;
  for (const PlantScore& p : out.plants)
    if (p.plant.offsets.size() == box.parameters.size() && (!start || p.badness > start->badness))
      start = &p;
  if (!start) return out;
  const unsigned n = static_cast<unsigned>(box.parameters.size());
  const double half = box.percent / 100.0;
  SearchState state{&spec,   &factory,   &reference,   &variant,
                    &gains,  &objective, &constraints, search.plant_index,
                    threads, 0,          std::nullopt, 0};
  nlopt::opt opt(nlopt::LN_BOBYQA, n);
  opt.set_lower_bounds(std::vector<double>(n, -half));
  opt.set_upper_bounds(std::vector<double>(n, half));
  opt.set_initial_step(std::vector<double>(n, kInitialStepFraction * half));
  opt.set_max_objective(&SearchBadness, &state);
  opt.set_maxeval(search.evaluations);
  std::vector<double> x = start->plant.offsets;
  double value = 0.0;
  try {
    opt.optimize(x, value);
  } catch (const nlopt::roundoff_limited&) {
    // The best point so far stands.
  }
  out.search_evaluations = state.evaluations;
  out.samples += state.samples;
  out.searched = state.worst;
  return out;
}

namespace {

// The worst plant of the set not yet active, or none.
const PlantScore* WorstOutside(const WorstCaseResult& w, const std::vector<std::size_t>& whole,
                               const std::vector<std::size_t>& active_plants) {
  const PlantScore* worst_outside = nullptr;
  for (std::size_t i = 0; i < w.plants.size(); ++i) {
    const PlantScore& p = w.plants[i];
    const bool is_active =
        std::find(active_plants.begin(), active_plants.end(), whole[i]) != active_plants.end();
    if (!is_active && (!worst_outside || p.badness > worst_outside->badness)) worst_outside = &p;
  }
  return worst_outside;
}

// The polished search's result becomes the column's, its counts added.
void Adopt(const ColumnOutcome& polished, ColumnOutcome& outcome) {
  outcome.evaluations += polished.evaluations;
  outcome.batch_seconds += polished.batch_seconds;
  outcome.samples += polished.samples;
  outcome.seconds += polished.seconds;
  outcome.local.evaluations += polished.local.evaluations;
  outcome.local.termination = polished.local.termination;
  outcome.interrupted = outcome.interrupted || polished.interrupted;
  outcome.gains = polished.gains;
  outcome.x = polished.x;
  outcome.best = polished.best;
  outcome.feasible = polished.feasible;
  outcome.candidates = polished.candidates;
}

// The kept candidate's gains and scores become the column's.
void Keep(const Candidate& kept, ColumnOutcome& outcome) {
  outcome.gains = kept.gains;
  outcome.x = kept.x;
  outcome.best = kept.whole;
  outcome.feasible = kept.whole.feasible;
  outcome.analysis.whole_set = kept.whole;
  outcome.analysis.worst_plant = kept.worst;
  outcome.analysis.worst_badness = kept.worst_badness;
}

}  // namespace

void WorstCaseRounds(const TuningSpec& spec, const ScenarioFactory& factory,
                     const SpecColumn& column, const Variant& variant,
                     const ColumnConstraints& constraints, const std::vector<std::size_t>& whole,
                     std::vector<std::size_t> active_plants, std::vector<Scenario> active,
                     const std::function<ColumnOutcome(const std::vector<Scenario>& active,
                                                       const ColumnOutcome& current)>& polish,
                     const std::function<bool()>& stopped,
                     const std::function<void(std::int64_t samples)>& progress,
                     const std::function<GainSet(const std::vector<double>& x)>& to_gains,
                     int threads, ColumnOutcome& outcome) {
  WorstCaseAnalysis& analysis = outcome.analysis;
  analysis.active_plants = active_plants.size();
  std::optional<Candidate> kept;
  const int rounds = spec.analysis.rounds;
  for (int round = 0; round <= rounds && !stopped(); ++round) {
    const bool last = round == rounds;  // the final gains on the whole set, no search
    const WorstCaseSearch search{last ? 0 : spec.analysis.search_evaluations,
                                 static_cast<std::uint64_t>(round) * kSearchPlantsPerRound};
    const WorstCaseResult w =
        AnalyzeWorstCase(spec, factory, column.reference, variant, outcome.gains, whole,
                         column.objective, constraints, search, threads);
    progress(w.samples);
    ++analysis.rounds;
    analysis.search_evaluations += w.search_evaluations;
    // The worst plant not yet active, and the search's plant.
    const PlantScore* worst_outside = WorstOutside(w, whole, active_plants);
    const Candidate candidate = Scored(outcome.gains, outcome.x, w);
    if (!kept || Better(candidate, *kept)) kept = candidate;
    if (last) break;
    // Significantly worse than what the active set saw at these gains?
    const double threshold = Badness(outcome.best) * (1.0 + spec.analysis.significance);
    bool grew = false;
    if (worst_outside && worst_outside->badness > threshold) {
      const std::size_t index = whole[static_cast<std::size_t>(worst_outside - w.plants.data())];
      active_plants.push_back(index);
      const std::vector<Scenario> more =
          factory.Robust(column.reference, variant, outcome.gains, {index});
      active.insert(active.end(), more.begin(), more.end());
      analysis.added.push_back(worst_outside->plant.label);
      grew = true;
    }
    if (w.searched &&
        w.searched->badness > std::max(threshold, worst_outside ? worst_outside->badness : 0.0)) {
      const std::vector<Scenario> more =
          factory.ForPlant(w.searched->plant.parameters, w.searched->run_index, column.reference,
                           variant, outcome.gains);
      active.insert(active.end(), more.begin(), more.end());
      analysis.added.push_back(w.searched->plant.label);
      grew = true;
    }
    if (!grew) break;
    analysis.active_plants = active.size() / factory.runs_per_plant();
    Adopt(polish(active, outcome), outcome);
  }
  if (!kept) return;
  // A batched search's other candidates, on the whole set: the best there is kept.
  for (const std::vector<double>& x : outcome.candidates) {
    if (stopped() || x == kept->x) continue;
    const GainSet gains = to_gains(x);
    const WorstCaseResult w =
        AnalyzeWorstCase(spec, factory, column.reference, variant, gains, whole, column.objective,
                         constraints, WorstCaseSearch{0, 0}, threads);
    progress(w.samples);
    const Candidate candidate = Scored(gains, x, w);
    if (Better(candidate, *kept)) kept = candidate;
  }
  Keep(*kept, outcome);
}

}  // namespace piezotune
