#pragma once
// Bounded adaptive backstepping (seed eq. 13-24, docs/design.md "Controller"):
//
//   xi1 = y - xd_fb,  xi2 = x2_hat - xd_fb',  s1 = tanh(xi1),  z = xi2 + lambda1*s1
//   u   = (1/dp)*( -theta_hat + n + f + a*(xd'' - K) )
//   theta_hat' = gamma*z,  |theta_hat| <= theta_max (projection, optional)
//
//   K (paper, eq. 23 as printed)  = lambda1*(z + lambda1*s1) + s1 + lambda2*z
//   K (lyapunov, from eq. 15-17)  = lambda1*(1 - s1^2)*xi2 + s1 + lambda2*z
//   n: none 0 | state y + b*x2_hat | reference xd + b*xd'
//   f: h_hat with hysteresis feedforward (the model's Bouc-Wen after v_{k-1}), else 0.
//
// xi1 is in metres, so tanh(xi1) is the paper's bounded function of a tiny argument.
// The feedback reference xd_fb is the reference at t_k, or at t_{k - d_c} with
// delay_compensation aligned (docs/design.md "Delay, amplifier range, feasibility"); a*xd'', n and
// f use the reference at t_k.
//
// The internal model of the reference's period (Variant::harmonics = H > 0 on a sine of
// angular frequency w; docs/design.md "The internal model of the period"): theta_hat is
// joined by theta_h_k = sum_i p_i c_i + q_i s_i, with (c_i, s_i) = (cos, sin)(i w t_k) kept
// by rotation, and the coefficients adapt from z_k along the regressor advanced by phi_i:
//   p_i += Ts*gamma_h*z*cos(i w t_k + phi_i),  q_i += Ts*gamma_h*z*sin(i w t_k + phi_i),
// each projected onto [-h_max, h_max], h_max = dp*max|U| (what the amplifier can cancel).

#include <cmath>
#include <numbers>

#include "piezotune/control/gain_set.hpp"
#include "piezotune/model/scalar.hpp"
#include "piezotune/sim/signal.hpp"

namespace piezotune {

// The controller's constants, in the scalar type (double, or a SIMD batch of lanes).
template <typename T>
struct ControllerCoefficients {
  T a, b, inv_dp, lambda1, lambda2, gamma_ts, theta_max;  // model a, b, 1/dp; gains; Ts*gamma
  ControlLawForm form = ControlLawForm::kPaper;
  NominalTerm nominal = NominalTerm::kNone;
  bool feedforward = false;
  // The internal model of the period: H harmonics (0: off), Ts*gamma_h, h_max, each
  // regressor's advance (cos, sin)(phi_i), and each harmonic's rotation over one sample
  // (cos, sin)(i w Ts), which the reference (hence every lane of a batch) shares.
  // Plain arrays: the lane kernels instantiate this, and an inline std::array<double>
  // accessor they emitted would be shared with the baseline (tests/sim/lane_symbols_test.sh).
  int harmonics = 0;
  T harmonic_gain_ts = T(0.0), harmonic_max = T(0.0);
  T cos_phase[kMaxHarmonics] = {}, sin_phase[kMaxHarmonics] = {};
  double cos_step[kMaxHarmonics] = {}, sin_step[kMaxHarmonics] = {};
};

// The internal model's state at t_k: its coefficients and (cos, sin)(i w t_k).
template <typename T>
struct HarmonicState {
  T p[kMaxHarmonics], q[kMaxHarmonics], c[kMaxHarmonics], s[kMaxHarmonics];
  HarmonicState() {
    for (int i = 0; i < kMaxHarmonics; ++i) {
      p[i] = q[i] = s[i] = T(0.0);
      c[i] = T(1.0);
    }
  }
};

template <typename T>
struct ControlOutputOf {
  T u_cmd;  // command voltage before the amplifier's saturation [V]
  T z;      // backstepping error variable [m/s]
};

// feedback: the reference the feedback terms compare with; r: the reference at t_k.
template <typename T>
ControlOutputOf<T> ControlLaw(const ControllerCoefficients<T>& c, const T& y, const T& x2_hat,
                              const SignalSample& feedback, const SignalSample& r,
                              const T& theta_hat, const T& h_hat) {
  using O = Ops<T>;
  const T xi1 = y - T(feedback.value);
  const T xi2 = x2_hat - T(feedback.rate);
  const T s1 = O::Tanh(xi1);
  const T z = xi2 + c.lambda1 * s1;
  const T k = c.form == ControlLawForm::kPaper
                  ? c.lambda1 * (z + c.lambda1 * s1) + s1 + c.lambda2 * z
                  : c.lambda1 * (T(1.0) - s1 * s1) * xi2 + s1 + c.lambda2 * z;
  T n(0.0);
  if (c.nominal == NominalTerm::kState) n = y + c.b * x2_hat;
  if (c.nominal == NominalTerm::kReference) n = T(r.value) + c.b * T(r.rate);
  const T f = c.feedforward ? h_hat : T(0.0);
  return {c.inv_dp * (-theta_hat + n + f + c.a * (T(r.acceleration) - k)), z};
}

// theta_hat_{k+1} = theta_hat_k + Ts*gamma*z_k, projected onto |theta| <= theta_max.
template <typename T>
T UpdateTheta(const ControllerCoefficients<T>& c, const T& theta_hat, const T& z) {
  return Ops<T>::Clamp(theta_hat + c.gamma_ts * z, -c.theta_max, c.theta_max);
}

// What the control law subtracts: theta_hat_k, plus theta_h_k with the internal model on.
template <typename T>
T AdaptiveTerm(const ControllerCoefficients<T>& c, const HarmonicState<T>& h, const T& theta_hat) {
  if (c.harmonics == 0) return theta_hat;
  T sum = h.p[0] * h.c[0] + h.q[0] * h.s[0];
  for (int i = 1; i < c.harmonics; ++i) sum = sum + (h.p[i] * h.c[i] + h.q[i] * h.s[i]);
  return theta_hat + sum;
}

// The coefficients' step from z_k, then (c_i, s_i) rotated on to t_k+1.
template <typename T>
void UpdateHarmonics(const ControllerCoefficients<T>& c, HarmonicState<T>& h, const T& z) {
  using O = Ops<T>;
  const T gz = c.harmonic_gain_ts * z;
  for (int i = 0; i < c.harmonics; ++i) {
    const T along_cos = h.c[i] * c.cos_phase[i] - h.s[i] * c.sin_phase[i];  // cos(i w t_k + phi_i)
    const T along_sin = h.s[i] * c.cos_phase[i] + h.c[i] * c.sin_phase[i];  // sin(i w t_k + phi_i)
    h.p[i] = O::Clamp(h.p[i] + gz * along_cos, -c.harmonic_max, c.harmonic_max);
    h.q[i] = O::Clamp(h.q[i] + gz * along_sin, -c.harmonic_max, c.harmonic_max);
    const T cos_next = h.c[i] * T(c.cos_step[i]) - h.s[i] * T(c.sin_step[i]);
    h.s[i] = h.s[i] * T(c.cos_step[i]) + h.c[i] * T(c.sin_step[i]);
    h.c[i] = cos_next;
  }
}

// The reference's angular frequency the internal model follows [rad/s]: 2 pi f of a sine,
// 0 (no period: the term is off) for every other reference.
inline double PeriodFrequency(const Signal& reference) {
  return reference.periodic() ? 2.0 * std::numbers::pi * reference.frequency : 0.0;
}

// The controller's constants: a, b, dp its (nominal) model, the gains, the variant's law;
// w the reference's angular frequency (PeriodFrequency) and u_limit = max|U| [V]
// (VoltageRange::scale), for the internal model of the period.
inline ControllerCoefficients<double> MakeControllerCoefficients(double a, double b, double dp,
                                                                 const GainSet& gains,
                                                                 const Variant& variant,
                                                                 double sample_time, double w,
                                                                 double u_limit) {
  ControllerCoefficients<double> k{a,
                                   b,
                                   1.0 / dp,
                                   gains.lambda1,
                                   gains.lambda2,
                                   gains.gamma * sample_time,
                                   gains.theta_max,
                                   variant.control_law,
                                   variant.nominal_term,
                                   variant.hysteresis_feedforward};
  if (variant.harmonics == 0 || !(w > 0.0)) return k;
  k.harmonics = variant.harmonics;
  k.harmonic_gain_ts = gains.harmonic_gain * sample_time;
  k.harmonic_max = dp * u_limit;
  for (int i = 0; i < k.harmonics; ++i) {
    const double phase = gains.harmonic_phase.at(
        static_cast<std::size_t>(i));  // Scenario::Validate: one per harmonic
    k.cos_phase[i] = std::cos(phase);
    k.sin_phase[i] = std::sin(phase);
    const double step = static_cast<double>(i + 1) * w * sample_time;
    k.cos_step[i] = std::cos(step);
    k.sin_step[i] = std::sin(step);
  }
  return k;
}

}  // namespace piezotune
