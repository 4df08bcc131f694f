#include "piezotune/control/gain_set.hpp"

#include <cmath>
#include <stdexcept>

#include "piezotune/error.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/model/name_table.hpp"
#include "piezotune/sim/measurement.hpp"

namespace piezotune {

using detail::FindByName;
using detail::NameList;
using detail::NameOf;
using detail::NameTable;

void GainSet::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  detail::Require(positive(beta), "GainSet::beta", beta, "beta > 0 (finite)");
  detail::Require(positive(alpha), "GainSet::alpha", alpha, "alpha > 0 (finite)");
  detail::Require(positive(lambda1), "GainSet::lambda1", lambda1, "lambda1 > 0 (finite)");
  detail::Require(positive(lambda2), "GainSet::lambda2", lambda2, "lambda2 > 0 (finite)");
  detail::Require(std::isfinite(gamma) && gamma >= 0.0, "GainSet::gamma", gamma, "gamma >= 0 (finite)");
  detail::Require(theta_max > 0.0, "GainSet::theta_max", theta_max, "theta_max > 0 (inf: no bound)");
  detail::Require(std::isfinite(harmonic_gain) && harmonic_gain >= 0.0, "GainSet::harmonic_gain", harmonic_gain,
                  "harmonic_gain >= 0 (finite)");
  const auto count = static_cast<int>(harmonic_phase.size());
  detail::Require(count <= kMaxHarmonics, "GainSet::harmonic_phase", count,
                  "at most kMaxHarmonics = " + std::to_string(kMaxHarmonics) + " phases");
  for (const double phase : harmonic_phase)
    detail::Require(std::isfinite(phase) && std::abs(phase) <= kMaxHarmonicPhase, "GainSet::harmonic_phase", phase,
                    "|phase| <= " + std::to_string(kMaxHarmonicPhase) + " [rad] (finite)");
}

void Variant::Validate() const {
  detail::Require(substeps >= 1 && substeps <= 10000, "Variant::substeps", substeps,
          "1 <= substeps <= 10000");
  // y is held over the sample: implicit sub-steps after the first pin x1_hat to y and
  // drive x2_hat to 0, so the implicit form is defined for one sub-step only.
  detail::Require(discretization != ObserverDiscretization::kImplicit || substeps == 1, "Variant::substeps", substeps,
          "substeps = 1 with the implicit discretization");
  detail::Require(std::isfinite(compensated_delay) && compensated_delay >= 0.0 && compensated_delay <= kMaxMeasurementDelay,
          "Variant::compensated_delay", compensated_delay,
          "0 <= compensated_delay <= " + std::to_string(kMaxMeasurementDelay) + " [samples]");
  detail::Require(harmonics >= 0 && harmonics <= kMaxHarmonics, "Variant::harmonics", harmonics,
                  "0 <= harmonics <= kMaxHarmonics = " + std::to_string(kMaxHarmonics));
}

void MeasurementModel::Validate() const {
  detail::Require(std::isfinite(quantization) && quantization >= 0.0, "MeasurementModel::quantization",
          quantization, "quantization >= 0 [m]");
  detail::Require(std::isfinite(noise_std) && noise_std >= 0.0, "MeasurementModel::noise_std",
          noise_std, "noise_std >= 0 [m]");
  detail::Require(delay >= 0 && delay <= kMaxMeasurementDelay, "MeasurementModel::delay", delay,
          "0 <= delay <= " + std::to_string(kMaxMeasurementDelay) + " [samples]");
}

namespace {

template <typename E, std::size_t N>
E ParseChoice(const std::string& text, const char* what, const NameTable<E, N>& choices) {
  if (const std::optional<E> value = FindByName(text, choices)) return *value;
  throw InputError(std::string(what) + " '" + text + "' is not one of: " + NameList(choices));
}

constexpr std::pair<const char*, ControlLawForm> kLaws[] = {
    {"paper", ControlLawForm::kPaper}, {"lyapunov", ControlLawForm::kLyapunov}};
constexpr std::pair<const char*, NominalTerm> kNominal[] = {
    {"none", NominalTerm::kNone}, {"state", NominalTerm::kState},
    {"reference", NominalTerm::kReference}};
constexpr std::pair<const char*, ObserverModel> kObservers[] = {
    {"paper", ObserverModel::kPaper}, {"model_based", ObserverModel::kModelBased}};
constexpr std::pair<const char*, ObserverDiscretization> kDiscretizations[] = {
    {"euler", ObserverDiscretization::kEuler}, {"implicit", ObserverDiscretization::kImplicit}};
constexpr std::pair<const char*, DelayCompensation> kDelayCompensations[] = {
    {"none", DelayCompensation::kNone}, {"aligned", DelayCompensation::kAligned}};

}  // namespace

std::string ToString(ControlLawForm v) { return NameOf(v, kLaws); }
std::string ToString(NominalTerm v) { return NameOf(v, kNominal); }
std::string ToString(ObserverModel v) { return NameOf(v, kObservers); }
std::string ToString(ObserverDiscretization v) { return NameOf(v, kDiscretizations); }
std::string ToString(DelayCompensation v) { return NameOf(v, kDelayCompensations); }
ControlLawForm ParseControlLawForm(const std::string& t) { return ParseChoice(t, "control law", kLaws); }
NominalTerm ParseNominalTerm(const std::string& t) { return ParseChoice(t, "nominal term", kNominal); }
ObserverModel ParseObserverModel(const std::string& t) { return ParseChoice(t, "observer model", kObservers); }
ObserverDiscretization ParseObserverDiscretization(const std::string& t) {
  return ParseChoice(t, "observer discretization", kDiscretizations);
}
DelayCompensation ParseDelayCompensation(const std::string& t) {
  return ParseChoice(t, "delay compensation", kDelayCompensations);
}

}  // namespace piezotune
