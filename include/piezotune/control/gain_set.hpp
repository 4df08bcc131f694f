#pragma once
// The tunable gains of one gain-table column and the variant switches that choose
// the observer and controller forms (docs/design.md sections 4 and 5). Variants are data,
// never compile-time forks.

#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "piezotune/model/fields.hpp"

namespace piezotune {

// The most harmonics of the reference's period the controller's internal model carries.
inline constexpr int kMaxHarmonics = 8;
inline constexpr int kMaxSubsteps = 10000;  // observer sub-steps per sample
// The largest |phi_i| a gain set may carry [rad]: two turns, so that any phase in (-pi, pi]
// and a search box around it fit.
inline constexpr double kMaxHarmonicPhase = 4.0 * std::numbers::pi;

struct GainSet {
  double beta = 0.0;     // observer correction on x1_hat [m^(1/2)/s]
  double alpha = 0.0;    // observer correction on x2_hat [m/s^2]
  double lambda1 = 0.0;  // backstepping gain [1/s]
  double lambda2 = 0.0;  // backstepping gain [1/s]
  double gamma = 0.0;    // adaptation gain of theta_hat [1/s]
  double theta_max = std::numeric_limits<double>::infinity();  // |theta_hat| bound [m], inf: none
  // The internal model of the reference's period (Variant::harmonics > 0): the adaptation
  // gain of its coefficients [1/s] and each harmonic's regressor phase phi_i [rad].
  double harmonic_gain = 0.0;
  std::vector<double> harmonic_phase{};  // one per harmonic; empty without the term

  // Positive, finite gains; theta_max > 0; harmonic_gain >= 0; at most kMaxHarmonics
  // finite phases with |phase| <= kMaxHarmonicPhase.
  void Validate() const;
};

template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, GainSet>&&...) void VisitFields(F&& f, P&... p) {
  f("beta", p.beta...);
  f("alpha", p.alpha...);
  f("lambda1", p.lambda1...);
  f("lambda2", p.lambda2...);
  f("gamma", p.gamma...);
  f("theta_max", p.theta_max...);
  f("harmonic_gain", p.harmonic_gain...);
  f("harmonic_phase", p.harmonic_phase...);
}

enum class ControlLawForm {
  kPaper,
  kLyapunov
};  // docs/design.md "Controller": K as printed / derived
enum class NominalTerm { kNone, kState, kReference };     // n = 0, y + b*x2_hat, xd + b*xd'
enum class ObserverModel { kPaper, kModelBased };         // m = 0, m = -h_hat + c_hat
enum class ObserverDiscretization { kEuler, kImplicit };  // explicit sub-steps, implicit
// How the controller accounts for a measurement delay (docs/design.md "Delay, amplifier range,
// feasibility"): none, or the feedback terms (xi1, xi2, z) compare y_k and x2_hat with the
// reference at t_{k - d_c}.
enum class DelayCompensation { kNone, kAligned };

struct Variant {
  ControlLawForm control_law = ControlLawForm::kPaper;
  NominalTerm nominal_term = NominalTerm::kNone;
  bool hysteresis_feedforward = false;
  ObserverModel observer_model = ObserverModel::kPaper;
  ObserverDiscretization discretization = ObserverDiscretization::kEuler;
  int substeps = 20;  // observer sub-steps per controller sample
  DelayCompensation delay_compensation = DelayCompensation::kNone;
  // d_c, the controller's assumed delay [controller samples]; may be fractional (the
  // reference is then evaluated between samples, e.g. half way for a delay of 0 or 1).
  double compensated_delay = 0.0;
  // H, the harmonics of the reference's period in the controller's internal model
  // (docs/design.md "The internal model of the period"); 0: none. The term runs only on a
  // periodic (sine) reference; the gains then carry H phases.
  int harmonics = 0;

  void Validate() const;
  // d_c if the feedback terms are aligned, else 0: the shift of the feedback reference.
  double feedback_shift() const {
    return delay_compensation == DelayCompensation::kAligned ? compensated_delay : 0.0;
  }
};

template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, Variant>&&...) void VisitFields(F&& f, P&... p) {
  f("control_law", p.control_law...);
  f("nominal_term", p.nominal_term...);
  f("hysteresis_feedforward", p.hysteresis_feedforward...);
  f("observer_model", p.observer_model...);
  f("discretization", p.discretization...);
  f("substeps", p.substeps...);
  f("delay_compensation", p.delay_compensation...);
  f("compensated_delay", p.compensated_delay...);
  f("harmonics", p.harmonics...);
}

std::string ToString(ControlLawForm v);
std::string ToString(NominalTerm v);
std::string ToString(ObserverModel v);
std::string ToString(ObserverDiscretization v);
std::string ToString(DelayCompensation v);
// Parse the names ToString produces; throw InputError listing the choices.
ControlLawForm ParseControlLawForm(const std::string& text);
NominalTerm ParseNominalTerm(const std::string& text);
ObserverModel ParseObserverModel(const std::string& text);
ObserverDiscretization ParseObserverDiscretization(const std::string& text);
DelayCompensation ParseDelayCompensation(const std::string& text);

}  // namespace piezotune
