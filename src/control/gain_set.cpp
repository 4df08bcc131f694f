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
  detail::RequirePositive(beta, "GainSet::beta");
  detail::RequirePositive(alpha, "GainSet::alpha");
  detail::RequirePositive(lambda1, "GainSet::lambda1");
  detail::RequirePositive(lambda2, "GainSet::lambda2");
  detail::RequireAtLeast(gamma, 0, "GainSet::gamma");
  detail::Require(theta_max > 0.0, "GainSet::theta_max", theta_max,
                  "theta_max > 0 (inf: no bound)");
  detail::RequireAtLeast(harmonic_gain, 0, "GainSet::harmonic_gain");
  const auto phases = static_cast<int>(harmonic_phase.size());
  detail::Require(phases <= kMaxHarmonics, "GainSet::harmonic_phase", phases,
                  "at most " + std::to_string(kMaxHarmonics) + " phases (kMaxHarmonics)");
  for (std::size_t i = 0; i < harmonic_phase.size(); ++i)
    detail::RequireInRange(harmonic_phase[i], -kMaxHarmonicPhase, kMaxHarmonicPhase,
                           "GainSet::harmonic_phase[" + std::to_string(i) + "]", "rad");
}

void Variant::Validate() const {
  detail::RequireInRange(substeps, 1, kMaxSubsteps, "Variant::substeps");
  // y is held over the sample: implicit sub-steps after the first pin x1_hat to y and
  // drive x2_hat to 0, so the implicit form is defined for one sub-step only.
  detail::Require(
      discretization != ObserverDiscretization::kImplicit || substeps == 1, "Variant::substeps",
      substeps,
      "substeps = 1 with the implicit discretization (y is held over the sample: further implicit "
      "sub-steps pin x1_hat to y and x2_hat to 0)");
  detail::RequireInRange(compensated_delay, 0, kMaxMeasurementDelay, "Variant::compensated_delay",
                         "samples");
  detail::RequireInRange(harmonics, 0, kMaxHarmonics, "Variant::harmonics");
}

void MeasurementModel::Validate() const {
  detail::RequireAtLeast(quantization, 0, "MeasurementModel::quantization", "m");
  detail::RequireAtLeast(noise_std, 0, "MeasurementModel::noise_std", "m");
  detail::RequireInRange(delay, 0, kMaxMeasurementDelay, "MeasurementModel::delay", "samples");
}

namespace {

template <typename E, std::size_t N>
E ParseChoice(const std::string& text, const char* what, const NameTable<E, N>& choices) {
  if (const std::optional<E> value = FindByName(text, choices)) return *value;
  throw InputError(std::string(what) + " '" + text + "' is not one of: " + NameList(choices));
}

constexpr std::pair<const char*, ControlLawForm> kLaws[] = {
    {"paper", ControlLawForm::kPaper}, {"lyapunov", ControlLawForm::kLyapunov}};
constexpr std::pair<const char*, NominalTerm> kNominal[] = {{"none", NominalTerm::kNone},
                                                            {"state", NominalTerm::kState},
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
ControlLawForm ParseControlLawForm(const std::string& t) {
  return ParseChoice(t, "control law", kLaws);
}
NominalTerm ParseNominalTerm(const std::string& t) {
  return ParseChoice(t, "nominal term", kNominal);
}
ObserverModel ParseObserverModel(const std::string& t) {
  return ParseChoice(t, "observer model", kObservers);
}
ObserverDiscretization ParseObserverDiscretization(const std::string& t) {
  return ParseChoice(t, "observer discretization", kDiscretizations);
}
DelayCompensation ParseDelayCompensation(const std::string& t) {
  return ParseChoice(t, "delay compensation", kDelayCompensations);
}

}  // namespace piezotune
