#include "piezotune/tuning/scenario_set.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <stdexcept>

#include "piezotune/error.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/cluster.hpp"
#include "piezotune/sim/feasibility.hpp"
#include "piezotune/sim/random.hpp"

namespace piezotune {

namespace {

constexpr std::uint64_t kPlantStream = 0x504c414e54ULL;   // "PLANT": the robust-set draws
constexpr std::uint64_t kSearchStream = 0x5345415243ULL;  // "SEARC": worst-case search plants
constexpr int kMaxDrawAttempts = 1000;  // redraws of a sample that violates Validate()
// Relative size of a negative covariance eigenvalue still taken as round-off.
constexpr double kEigenvalueTolerance = 1e-9;

double* Field(PlantParameters& p, const std::string& name) {
  if (name == "a") return &p.a;
  if (name == "b") return &p.b;
  if (name == "dp") return &p.dp;
  if (name == "A") return &p.A;
  if (name == "B") return &p.B;
  if (name == "C") return &p.C;
  return nullptr;
}

bool Valid(const PlantParameters& p) {
  try {
    p.Validate();
    return true;
  } catch (const std::invalid_argument&) {
    return false;
  }
}

std::vector<RobustPlant> BoxDraws(const PlantParameters& nominal, const RobustnessSpec& r,
                                  Random& random) {
  std::vector<RobustPlant> out;
  const double half = r.percent / 100.0;
  for (int i = 0; i < r.samples; ++i) {
    for (int attempt = 0;; ++attempt) {
      if (attempt == kMaxDrawAttempts)
        throw InputError("robustness box of +-" + FormatNumber(r.percent) +
                         "% gives no valid plant (PlantParameters::Validate) in " +
                         std::to_string(kMaxDrawAttempts) + " draws");
      std::vector<double> offsets;
      for (std::size_t j = 0; j < r.parameters.size(); ++j)
        offsets.push_back(half * (2.0 * random.Uniform() - 1.0));
      RobustPlant p = BoxPlant(nominal, r, offsets, "draw " + std::to_string(i + 1));
      if (Valid(p.parameters)) {
        out.push_back(std::move(p));
        break;
      }
    }
  }
  return out;
}

std::vector<RobustPlant> CovarianceDraws(const ModelFile& model, const std::string& model_file,
                                         const RobustnessSpec& r, const PlantParameters& nominal,
                                         Random& random) {
  // The marginal of the parameters the tuner perturbs (a, b, dp, A, B, C): the
  // sub-block of the covariance, exact for a Gaussian; other entries (creep, offsets)
  // are left at their nominal values.
  const ParameterCovariance& cov = model.covariance;
  if (cov.empty())
    throw InputError(model_file + ": /covariance: missing, but the spec asks for covariance draws");
  std::vector<int> index;
  std::vector<std::string> names;
  for (std::size_t i = 0; i < cov.names.size(); ++i) {
    PlantParameters probe;
    if (Field(probe, cov.names[i])) {
      index.push_back(static_cast<int>(i));
      names.push_back(cov.names[i]);
    }
  }
  if (index.empty())
    throw InputError(model_file + ": /covariance/parameters: none of a, b, dp, A, B, C");
  const int n = static_cast<int>(index.size());
  Eigen::MatrixXd p(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) p(i, j) = cov.matrix[index[i]][index[j]];
  p = 0.5 * (p + p.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(p);
  const Eigen::VectorXd values = eigen.eigenvalues();
  const double largest = std::max(values.cwiseAbs().maxCoeff(), 0.0);
  if (values.minCoeff() < -kEigenvalueTolerance * largest)
    throw InputError(model_file + ": /covariance/matrix: not positive semi-definite (eigenvalue " +
                     FormatNumber(values.minCoeff()) + ")");
  // P = V diag(max(l, 0)) V^T = S S^T with S = V diag(sqrt(max(l, 0))).
  const Eigen::MatrixXd s = eigen.eigenvectors() * values.cwiseMax(0.0).cwiseSqrt().asDiagonal();
  std::vector<RobustPlant> out;
  PlantParameters nominal_copy = nominal;  // Field() takes a mutable plant
  for (int k = 0; k < r.samples; ++k) {
    for (int attempt = 0;; ++attempt) {
      if (attempt == kMaxDrawAttempts)
        throw InputError(model_file + ": /covariance: draws at scale " + FormatNumber(r.scale) +
                         " give no valid plant (PlantParameters::Validate) in " +
                         std::to_string(kMaxDrawAttempts) + " draws");
      Eigen::VectorXd z(n);
      for (int i = 0; i < n; ++i) z(i) = random.Normal();
      const Eigen::VectorXd d = r.scale * (s * z);
      PlantParameters q = nominal;
      for (int i = 0; i < n; ++i) *Field(q, names[i]) += d(i);
      if (Valid(q)) {
        // Named with its parameters' deviations, so that a worst case names the plant.
        std::string label = "draw " + std::to_string(k + 1);
        for (int i = 0; i < n; ++i) {
          char deviation[32];
          std::snprintf(deviation, sizeof deviation, "%+.2g %%",
                        100.0 * d(i) / *Field(nominal_copy, names[i]));
          label += (i == 0 ? " " : ", ") + names[i] + " " + deviation;
        }
        out.push_back({q, label, {}});
        break;
      }
    }
  }
  return out;
}

// Every corner of the box; corner c has parameter i at +% when bit i of c is set.
std::vector<RobustPlant> BoxCorners(const PlantParameters& nominal, const RobustnessSpec& r) {
  std::vector<RobustPlant> out;
  const double half = r.percent / 100.0;
  const std::size_t p = r.parameters.size();
  for (std::size_t c = 0; c < (std::size_t{1} << p); ++c) {
    std::vector<double> offsets(p);
    for (std::size_t i = 0; i < p; ++i) offsets[i] = (c >> i) & 1U ? half : -half;
    RobustPlant plant = BoxPlant(nominal, r, offsets, "corner");
    if (!Valid(plant.parameters))
      throw InputError("robustness box of +-" + FormatNumber(r.percent) + "%: the " + plant.label +
                       " is not a valid plant (PlantParameters::Validate)");
    out.push_back(std::move(plant));
  }
  return out;
}

std::string Percent(double fraction) {
  const long tenths = std::lround(fraction * 1000.0);
  std::string text = (tenths >= 0 ? "+" : "-") + std::to_string(std::labs(tenths) / 10);
  if (std::labs(tenths) % 10 != 0) text += "." + std::to_string(std::labs(tenths) % 10);
  return text + " %";
}

}  // namespace

RobustPlant BoxPlant(const PlantParameters& nominal, const RobustnessSpec& robustness,
                     const std::vector<double>& offsets, const std::string& kind) {
  RobustPlant out{nominal, kind, offsets};
  std::string where;
  for (std::size_t i = 0; i < robustness.parameters.size(); ++i) {
    *Field(out.parameters, robustness.parameters[i]) *= 1.0 + offsets[i];
    where += (where.empty() ? " " : ", ") + robustness.parameters[i] + " " + Percent(offsets[i]);
  }
  out.label += where;
  return out;
}

std::vector<RobustPlant> SamplePlants(const ModelFile& model, const std::string& model_file,
                                      const RobustnessSpec& robustness,
                                      const VoltageRange& saturation, std::uint64_t seed) {
  PlantParameters nominal = model.parameters;
  nominal.U = saturation;
  std::vector<RobustPlant> plants;
  if (robustness.include_nominal) plants.push_back({nominal, "nominal", {}});
  if (robustness.kind == RobustnessKind::kBox && robustness.corners) {
    const std::vector<RobustPlant> corners = BoxCorners(nominal, robustness);
    plants.insert(plants.end(), corners.begin(), corners.end());
  }
  Random random(Random::Derive(seed, kPlantStream));
  std::vector<RobustPlant> draws;
  if (robustness.kind == RobustnessKind::kBox) draws = BoxDraws(nominal, robustness, random);
  if (robustness.kind == RobustnessKind::kCovariance)
    draws = CovarianceDraws(model, model_file, robustness, nominal, random);
  plants.insert(plants.end(), draws.begin(), draws.end());
  return plants;
}

ScenarioFactory::ScenarioFactory(const TuningSpec& spec, const ModelFile& model,
                                 const std::string& model_file, int threads)
    : sample_time_(spec.sample_time),
      measurement_(spec.measurement),
      delays_(spec.delays),
      seed_(spec.seed),
      noise_seeds_(spec.robustness.noise_seeds),
      exclude_infeasible_(spec.infeasible == InfeasiblePolicy::kExclude),
      actuator_gain_(spec.actuator_gain),
      threads_(threads),
      nominal_(model.parameters),
      plants_(SamplePlants(model, model_file, spec.robustness, spec.saturation, spec.seed)) {
  nominal_.U = spec.saturation;
  std::vector<Signal> references{spec.step_test};
  for (const SpecColumn& c : spec.columns) references.push_back(c.reference);
  for (const Signal& r : references) {
    const std::string key = r.ToString();
    const bool known = std::any_of(feasibility_.begin(), feasibility_.end(),
                                   [&](const auto& entry) { return entry.first == key; });
    if (!known) feasibility_.emplace_back(key, ComputeFeasibility(r));
  }
}

ScenarioFactory ScenarioFactory::WithSetting(const TuningSpec& setting) const {
  ScenarioFactory f = *this;
  f.measurement_ = setting.measurement;
  f.delays_ = setting.delays;
  f.actuator_gain_ = setting.actuator_gain;
  return f;
}

ReferenceFeasibility ScenarioFactory::ComputeFeasibility(const Signal& reference) const {
  ReferenceFeasibility f;
  const double duration = DefaultDuration(reference);
  // Across the ranks of an MPI job too (a 10,000-draw set), as batches are.
  cluster::Hash64 inputs;
  inputs.Add(reference.ToString());
  inputs.Add(sample_time_);
  inputs.Add(duration);
  for (const RobustPlant& p : plants_)
    for (const double v : {p.parameters.a, p.parameters.b, p.parameters.dp, p.parameters.A,
                           p.parameters.B, p.parameters.C, p.parameters.U.min, p.parameters.U.max})
      inputs.Add(v);
  f.bounds = cluster::Map<FeasibilityBound>(
      plants_.size(), threads_,
      [&](std::size_t i) {
        return InverseVoltageBound(plants_[i].parameters, reference, sample_time_, duration);
      },
      inputs.value);
  for (std::size_t i = 0; i < plants_.size(); ++i) {
    f.excess.push_back(nominal_.U.excess(f.bounds[i].min_voltage, f.bounds[i].max_voltage));
    const bool feasible = f.excess[i] <= 0.0;
    if (!feasible) f.infeasible.push_back(i);
    if (feasible || !exclude_infeasible_) f.included.push_back(i);
    if (f.excess[i] > f.excess[f.worst]) f.worst = i;
  }
  return f;
}

ReferenceFeasibility ScenarioFactory::Feasibility(const Signal& reference) const {
  const std::string key = reference.ToString();
  for (const auto& [text, f] : feasibility_)
    if (text == key) return f;
  return ComputeFeasibility(reference);
}

Scenario ScenarioFactory::Base(const PlantParameters& plant, const Signal& reference,
                               const Variant& variant, const GainSet& gains, int delay,
                               std::uint64_t seed) const {
  Scenario s;
  s.plant = actuator_gain_ == 1.0 ? plant : WithActuatorGain(plant, actuator_gain_);
  s.model = nominal_;
  s.reference = reference;
  s.measurement = measurement_;
  s.measurement.delay = delay;
  s.sample_time = sample_time_;
  s.duration = DefaultDuration(reference);
  s.gains = gains;
  s.variant = variant;
  s.seed = seed;
  return s;
}

std::vector<Scenario> ScenarioFactory::Robust(const Signal& reference, const Variant& variant,
                                              const GainSet& gains) const {
  return Robust(reference, variant, gains, Feasibility(reference).included);
}

std::vector<Scenario> ScenarioFactory::Robust(const Signal& reference, const Variant& variant,
                                              const GainSet& gains,
                                              const std::vector<std::size_t>& plants) const {
  std::vector<Scenario> out;
  for (const std::size_t p : plants) {
    std::uint64_t index = static_cast<std::uint64_t>(p) * runs_per_plant();
    for (const int delay : delays_)
      for (int n = 0; n < noise_seeds_; ++n)
        out.push_back(Base(plants_.at(p).parameters, reference, variant, gains, delay,
                           Random::Derive(seed_, index++)));
  }
  return out;
}

std::vector<Scenario> ScenarioFactory::ForPlant(const PlantParameters& plant, std::uint64_t index,
                                                const Signal& reference, const Variant& variant,
                                                const GainSet& gains) const {
  std::vector<Scenario> out;
  const std::uint64_t stream = Random::Derive(Random::Derive(seed_, kSearchStream), index);
  std::uint64_t run = 0;
  for (const int delay : delays_)
    for (int n = 0; n < noise_seeds_; ++n)
      out.push_back(Base(plant, reference, variant, gains, delay, Random::Derive(stream, run++)));
  return out;
}

std::vector<Scenario> ScenarioFactory::Nominal(const Signal& reference, const Variant& variant,
                                               const GainSet& gains) const {
  return {Base(nominal_, reference, variant, gains, delays_.front(), Random::Derive(seed_, 0))};
}

std::vector<Scenario> ScenarioFactory::Sweep(const Signal& sweep, bool robust,
                                             const Variant& variant, const GainSet& gains) const {
  std::vector<std::size_t> all(plants_.size());
  std::iota(all.begin(), all.end(), std::size_t{0});
  return Sweep(sweep, robust, variant, gains, all);
}

std::vector<Scenario> ScenarioFactory::Sweep(const Signal& sweep, bool robust,
                                             const Variant& variant, const GainSet& gains,
                                             const std::vector<std::size_t>& plants) const {
  std::vector<Scenario> out;
  const std::vector<Signal> sines = ExpandSweep(sweep);
  if (!robust) {
    for (const Signal& sine : sines)
      out.push_back(
          Base(nominal_, sine, variant, gains, delays_.front(), Random::Derive(seed_, 0)));
    return out;
  }
  for (const std::size_t p : plants) {
    std::uint64_t index = static_cast<std::uint64_t>(p) * runs_per_plant();
    for (const int delay : delays_) {
      const std::uint64_t seed = Random::Derive(seed_, index);
      index += static_cast<std::uint64_t>(noise_seeds_);
      for (const Signal& sine : sines)
        out.push_back(Base(plants_.at(p).parameters, sine, variant, gains, delay, seed));
    }
  }
  return out;
}

std::int64_t CountSamples(const std::vector<Scenario>& scenarios) {
  std::int64_t n = 0;
  for (const Scenario& s : scenarios) n += s.num_samples();
  return n;
}

}  // namespace piezotune
