#pragma once
// The scenario sets a tuning run simulates (docs/design.md sections 6 and 9). The robust set
// is a list of plants: the nominal model (optionally), every corner of a +-% box on the
// chosen parameters (2^p, in binary order: bit i of the corner index set means parameter
// i at +%), then draws from the box or from the model's covariance; each plant runs at
// every measurement delay of the spec, with `noise_seeds` sensor noise realisations.
// For every reference the factory knows the feasibility bound of each plant
// (sim/feasibility.hpp); with the spec's "infeasible": "exclude", plants whose bound
// exceeds U are left out of that reference's runs (judged at actuator gain 1: the spec's
// actuator_gain scales each run's plant, WithActuatorGain, not the set). In every scenario the
// plant is the drawn truth and the model (what the observer and controller know) is the
// nominal one; both use the spec's saturation U. All draws come from seeded Random streams: same
// spec and seed, same set.

#include <cstdint>
#include <string>
#include <vector>

#include "piezotune/io/model_file.hpp"
#include "piezotune/sim/feasibility.hpp"
#include "piezotune/sim/scenario.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune {

struct RobustPlant {
  PlantParameters parameters;
  std::string label;            // "nominal", "corner dp -10 %, A +10 %, ...", "draw 3", ...
  std::vector<double> offsets;  // box plants: relative offset per box parameter
};

// A plant of the box at relative offsets (fractions of the nominal value, one per box
// parameter, in the spec's order), labelled with its offsets in %.
RobustPlant BoxPlant(const PlantParameters& nominal, const RobustnessSpec& robustness,
                     const std::vector<double>& offsets, const std::string& kind);

// Draws the robust set. Throws InputError (naming `model_file`) if the spec asks for
// covariance draws and the model has no usable covariance.
std::vector<RobustPlant> SamplePlants(const ModelFile& model, const std::string& model_file,
                                      const RobustnessSpec& robustness,
                                      const VoltageRange& saturation, std::uint64_t seed);

// The feasibility bounds of the robust set's plants for one reference.
struct ReferenceFeasibility {
  std::vector<FeasibilityBound> bounds;  // per plant
  std::vector<double> excess;            // per plant: volts by which the bound leaves U [V]
  std::vector<std::size_t> included;     // plants whose runs this reference uses
  std::vector<std::size_t> infeasible;   // plants whose bound exceeds U (excess > 0)
  std::size_t worst = 0;                 // plant with the highest excess
};

class ScenarioFactory {
 public:
  // threads: for the feasibility bounds computed at construction (0: all).
  ScenarioFactory(const TuningSpec& spec, const ModelFile& model, const std::string& model_file,
                  int threads = 0);

  // These plants and bounds with the sensor, the delays and the actuator gain of `setting`,
  // a spec that differs from this factory's only in those: what a factory built from
  // `setting` would be, without computing the bounds again (the margins' delay, gain and
  // noise grids).
  ScenarioFactory WithSetting(const TuningSpec& setting) const;

  const PlantParameters& nominal() const { return nominal_; }
  const std::vector<RobustPlant>& plants() const { return plants_; }
  const std::vector<int>& delays() const { return delays_; }
  int noise_seeds() const { return noise_seeds_; }
  const VoltageRange& saturation() const { return nominal_.U; }
  // Runs per plant: delays x noise seeds.
  std::size_t runs_per_plant() const {
    return delays_.size() * static_cast<std::size_t>(noise_seeds_);
  }

  // The bounds of every plant for `reference` (run length DefaultDuration); computed at
  // construction for the spec's columns and step test, on demand for others.
  ReferenceFeasibility Feasibility(const Signal& reference) const;

  // Closed-loop runs of `reference` for the plants `plants` (indices into plants(); by
  // default those the reference's feasibility includes), plant-major, then delay, then
  // noise seed; run length DefaultDuration(reference). The run of plant p, delay d and
  // noise seed n has seed Random::Derive(seed, (p*delays + d)*noise_seeds + n), so a run
  // does not depend on which other plants are in the set.
  std::vector<Scenario> Robust(const Signal& reference, const Variant& variant,
                               const GainSet& gains) const;
  std::vector<Scenario> Robust(const Signal& reference, const Variant& variant,
                               const GainSet& gains, const std::vector<std::size_t>& plants) const;
  // The runs of one plant outside the set (the worst-case search), each delay and
  // noise seed, with seeds from a stream of their own (`index` numbers the plant).
  std::vector<Scenario> ForPlant(const PlantParameters& plant, std::uint64_t index,
                                 const Signal& reference, const Variant& variant,
                                 const GainSet& gains) const;
  // The nominal plant with the first noise seed only.
  std::vector<Scenario> Nominal(const Signal& reference, const Variant& variant,
                                const GainSet& gains) const;
  // One sine per sweep frequency, for each plant of `plants` (robust; every delay; by
  // default every plant) or the nominal plant only (the first delay); plant-major, then
  // delay, then frequency.
  std::vector<Scenario> Sweep(const Signal& sweep, bool robust, const Variant& variant,
                              const GainSet& gains) const;
  std::vector<Scenario> Sweep(const Signal& sweep, bool robust, const Variant& variant,
                              const GainSet& gains, const std::vector<std::size_t>& plants) const;

 private:
  Scenario Base(const PlantParameters& plant, const Signal& reference, const Variant& variant,
                const GainSet& gains, int delay, std::uint64_t seed) const;
  ReferenceFeasibility ComputeFeasibility(const Signal& reference) const;

  double sample_time_;
  MeasurementModel measurement_;
  std::vector<int> delays_;
  std::uint64_t seed_;
  int noise_seeds_;
  bool exclude_infeasible_;
  double actuator_gain_;  // applied to each run's plant, not to the feasibility bounds
  int threads_;
  PlantParameters nominal_;
  std::vector<RobustPlant> plants_;
  std::vector<std::pair<std::string, ReferenceFeasibility>> feasibility_;  // by reference text
};

// Total samples a set of scenarios simulates (the cost unit of progress and ETA).
std::int64_t CountSamples(const std::vector<Scenario>& scenarios);

}  // namespace piezotune
