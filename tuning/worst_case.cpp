#include "piezotune/tuning/worst_case.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <nlopt.hpp>

#include "piezotune/sim/feasibility.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune {

namespace {

constexpr double kInitialStepFraction = 0.5;  // BOBYQA's first step, of the box half width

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
  if (s.spec->infeasible == InfeasiblePolicy::kExclude &&
      InverseVoltageBound(plant.parameters, *s.reference, s.spec->sample_time, DefaultDuration(*s.reference))
              .peak_voltage > s.factory->saturation())
    return 0.0;
  const std::uint64_t index = s.plant_index + static_cast<std::uint64_t>(s.evaluations);
  const std::vector<Scenario> runs = s.factory->ForPlant(plant.parameters, index, *s.reference, *s.variant, *s.gains);
  ++s.evaluations;
  const std::vector<ScenarioResult> results = RunBatch(runs, {s.threads});
  PlantScore score{std::move(plant), ScoreRuns(runs, results, 0, runs.size(), *s.objective, *s.constraints), 0.0,
                   index};
  score.badness = Badness(score.evaluation);
  if (!s.worst || score.badness > s.worst->badness) s.worst = score;
  return score.badness;
}

}  // namespace

WorstCaseResult AnalyzeWorstCase(const TuningSpec& spec, const ScenarioFactory& factory,
                                 const Signal& reference, const Variant& variant,
                                 const GainSet& gains, const std::vector<std::size_t>& plants,
                                 const ObjectiveSpec& objective, const ColumnConstraints& constraints,
                                 const WorstCaseSearch& search, int threads) {
  WorstCaseResult out;
  const std::vector<Scenario> runs = factory.Robust(reference, variant, gains, plants);
  const std::vector<ScenarioResult> results = RunBatch(runs, {threads});
  out.whole_set = ScoreRuns(runs, results, 0, runs.size(), objective, constraints);
  const std::size_t per_plant = factory.runs_per_plant();
  for (std::size_t i = 0; i < plants.size(); ++i) {
    PlantScore score{factory.plants()[plants[i]],
                     ScoreRuns(runs, results, i * per_plant, (i + 1) * per_plant, objective, constraints), 0.0, 0};
    score.badness = Badness(score.evaluation);
    out.plants.push_back(std::move(score));
  }
  const RobustnessSpec& box = spec.robustness;
  if (search.evaluations <= 0 || box.kind != RobustnessKind::kBox || box.parameters.empty() || box.percent <= 0.0)
    return out;
  // Start from the worst plant of the set that lies in the box (corners and draws).
  const PlantScore* start = nullptr;
  for (const PlantScore& p : out.plants)
    if (p.plant.offsets.size() == box.parameters.size() && (!start || p.badness > start->badness)) start = &p;
  if (!start) return out;
  const unsigned n = static_cast<unsigned>(box.parameters.size());
  const double half = box.percent / 100.0;
  SearchState state{&spec, &factory, &reference, &variant, &gains, &objective, &constraints,
                    search.plant_index, threads, 0, std::nullopt};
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
  out.searched = state.worst;
  return out;
}

}  // namespace piezotune
