#pragma once
// The scenario sets a tuning run simulates (DESIGN sections 6 and 9). The robust set
// is a list of plants: the nominal model (optionally) plus draws from a +-% box on
// chosen parameters or from the model's covariance, each run with `noise_seeds` sensor
// noise realisations. In every scenario the plant is the drawn truth and the model
// (what the observer and controller know) is the nominal one; both use the spec's
// saturation U. All draws come from seeded Random streams: same spec and seed, same set.

#include <cstdint>
#include <string>
#include <vector>

#include "piezotune/io/model_file.hpp"
#include "piezotune/io/spec_file.hpp"
#include "piezotune/sim/scenario.hpp"

namespace piezotune {

// Draws the robust set. Throws InputError (naming `model_file`) if the spec asks for
// covariance draws and the model has no usable covariance.
std::vector<PlantParameters> SamplePlants(const ModelFile& model, const std::string& model_file,
                                          const RobustnessSpec& robustness, double saturation,
                                          std::uint64_t seed);

class ScenarioFactory {
 public:
  ScenarioFactory(const TuningSpec& spec, const ModelFile& model, const std::string& model_file);

  const PlantParameters& nominal() const { return nominal_; }
  const std::vector<PlantParameters>& plants() const { return plants_; }
  int noise_seeds() const { return noise_seeds_; }

  // One closed-loop run of `reference` per plant and noise seed (the robust set), run
  // length DefaultDuration(reference). Scenario i has seed Random::Derive(seed, i).
  std::vector<Scenario> Robust(const Signal& reference, const Variant& variant,
                               const GainSet& gains) const;
  // The nominal plant with the first noise seed only.
  std::vector<Scenario> Nominal(const Signal& reference, const Variant& variant,
                                const GainSet& gains) const;
  // One sine per sweep frequency, for each plant of the robust set (robust) or the
  // nominal plant only; plant-major order.
  std::vector<Scenario> Sweep(const Signal& sweep, bool robust, const Variant& variant,
                              const GainSet& gains) const;

 private:
  Scenario Base(const PlantParameters& plant, const Signal& reference, const Variant& variant,
                const GainSet& gains, std::uint64_t seed) const;

  double sample_time_;
  MeasurementModel measurement_;
  std::uint64_t seed_;
  int noise_seeds_;
  PlantParameters nominal_;
  std::vector<PlantParameters> plants_;
};

// Total samples a set of scenarios simulates (the cost unit of progress and ETA).
std::int64_t CountSamples(const std::vector<Scenario>& scenarios);

}  // namespace piezotune
