#include "piezotune/tuning/scenario_set.hpp"

#include <cmath>
#include <stdexcept>

#include <Eigen/Dense>

#include "piezotune/io/input_error.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/random.hpp"

namespace piezotune {

namespace {

constexpr std::uint64_t kPlantStream = 0x504c414e54ULL;  // "PLANT": the robust-set draws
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

std::vector<PlantParameters> BoxDraws(const PlantParameters& nominal, const RobustnessSpec& r,
                                      Random& random) {
  std::vector<PlantParameters> out;
  const double half = r.percent / 100.0;
  for (int i = 0; i < r.samples; ++i) {
    for (int attempt = 0;; ++attempt) {
      if (attempt == kMaxDrawAttempts)
        throw InputError("robustness box of +-" + FormatNumber(r.percent) +
                         "% gives no valid plant (PlantParameters::Validate) in " +
                         std::to_string(kMaxDrawAttempts) + " draws");
      PlantParameters p = nominal;
      for (const std::string& name : r.parameters) {
        double* field = Field(p, name);
        *field *= 1.0 + half * (2.0 * random.Uniform() - 1.0);
      }
      if (Valid(p)) {
        out.push_back(p);
        break;
      }
    }
  }
  return out;
}

std::vector<PlantParameters> CovarianceDraws(const ModelFile& model, const std::string& model_file,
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
  const Eigen::MatrixXd s =
      eigen.eigenvectors() * values.cwiseMax(0.0).cwiseSqrt().asDiagonal();
  std::vector<PlantParameters> out;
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
        out.push_back(q);
        break;
      }
    }
  }
  return out;
}

}  // namespace

std::vector<PlantParameters> SamplePlants(const ModelFile& model, const std::string& model_file,
                                          const RobustnessSpec& robustness, double saturation,
                                          std::uint64_t seed) {
  PlantParameters nominal = model.parameters;
  nominal.U = saturation;
  std::vector<PlantParameters> plants;
  if (robustness.include_nominal) plants.push_back(nominal);
  Random random(Random::Derive(seed, kPlantStream));
  std::vector<PlantParameters> draws;
  if (robustness.kind == RobustnessKind::kBox) draws = BoxDraws(nominal, robustness, random);
  if (robustness.kind == RobustnessKind::kCovariance)
    draws = CovarianceDraws(model, model_file, robustness, nominal, random);
  plants.insert(plants.end(), draws.begin(), draws.end());
  return plants;
}

ScenarioFactory::ScenarioFactory(const TuningSpec& spec, const ModelFile& model,
                                 const std::string& model_file)
    : sample_time_(spec.sample_time), measurement_(spec.measurement), seed_(spec.seed),
      noise_seeds_(spec.robustness.noise_seeds), nominal_(model.parameters),
      plants_(SamplePlants(model, model_file, spec.robustness, spec.saturation, spec.seed)) {
  nominal_.U = spec.saturation;
}

Scenario ScenarioFactory::Base(const PlantParameters& plant, const Signal& reference,
                               const Variant& variant, const GainSet& gains,
                               std::uint64_t seed) const {
  Scenario s;
  s.plant = plant;
  s.model = nominal_;
  s.reference = reference;
  s.measurement = measurement_;
  s.sample_time = sample_time_;
  s.duration = DefaultDuration(reference);
  s.gains = gains;
  s.variant = variant;
  s.seed = seed;
  return s;
}

std::vector<Scenario> ScenarioFactory::Robust(const Signal& reference, const Variant& variant,
                                              const GainSet& gains) const {
  std::vector<Scenario> out;
  std::uint64_t index = 0;
  for (const PlantParameters& plant : plants_)
    for (int n = 0; n < noise_seeds_; ++n)
      out.push_back(Base(plant, reference, variant, gains, Random::Derive(seed_, index++)));
  return out;
}

std::vector<Scenario> ScenarioFactory::Nominal(const Signal& reference, const Variant& variant,
                                               const GainSet& gains) const {
  return {Base(nominal_, reference, variant, gains, Random::Derive(seed_, 0))};
}

std::vector<Scenario> ScenarioFactory::Sweep(const Signal& sweep, bool robust,
                                             const Variant& variant, const GainSet& gains) const {
  std::vector<Scenario> out;
  const std::vector<Signal> sines = ExpandSweep(sweep);
  const std::vector<PlantParameters> nominal_only{nominal_};
  const auto& plants = robust ? plants_ : nominal_only;
  std::uint64_t index = 0;
  for (const PlantParameters& plant : plants) {
    const std::uint64_t seed = Random::Derive(seed_, index);
    index += static_cast<std::uint64_t>(noise_seeds_);
    for (const Signal& sine : sines) out.push_back(Base(plant, sine, variant, gains, seed));
  }
  return out;
}

std::int64_t CountSamples(const std::vector<Scenario>& scenarios) {
  std::int64_t n = 0;
  for (const Scenario& s : scenarios) n += s.num_samples();
  return n;
}

}  // namespace piezotune
