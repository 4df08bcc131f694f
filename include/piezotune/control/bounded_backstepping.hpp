#pragma once
// Bounded adaptive backstepping (seed eq. 13-24, docs/design.md section 5):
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
// delay_compensation aligned (docs/design.md section 6b); a*xd'', n and f use the reference at t_k.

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
};

template <typename T>
struct ControlOutputOf {
  T u_cmd;  // command voltage before the amplifier's saturation [V]
  T z;      // backstepping error variable [m/s]
};

// feedback: the reference the feedback terms compare with; r: the reference at t_k.
template <typename T>
ControlOutputOf<T> ControlLaw(const ControllerCoefficients<T>& c, const T& y, const T& x2_hat,
                              const SignalSample& feedback, const SignalSample& r, const T& theta_hat,
                              const T& h_hat) {
  using O = Ops<T>;
  const T xi1 = y - T(feedback.value);
  const T xi2 = x2_hat - T(feedback.rate);
  const T s1 = O::Tanh(xi1);
  const T z = xi2 + c.lambda1 * s1;
  const T k = c.form == ControlLawForm::kPaper ? c.lambda1 * (z + c.lambda1 * s1) + s1 + c.lambda2 * z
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

// The controller's constants: a, b, dp its (nominal) model, the gains, the variant's law.
inline ControllerCoefficients<double> MakeControllerCoefficients(double a, double b, double dp, const GainSet& gains,
                                                                 const Variant& variant, double sample_time) {
  return {a, b, 1.0 / dp, gains.lambda1, gains.lambda2, gains.gamma * sample_time, gains.theta_max,
          variant.control_law, variant.nominal_term, variant.hysteresis_feedforward};
}

}  // namespace piezotune
