#pragma once
// Modified super-twisting observer (seed eq. 5-7, docs/design.md "Observer"):
//
//   e       = y - x1_hat
//   x1_hat' = x2_hat + beta*|e|^(1/2)*sign(e)
//   x2_hat' = (1/a)*(-b*x2_hat - y + dp*v + m) + alpha*sign(e)
//
// with y and the applied voltage v held over the sample, m = 0 (paper) or the model's
// -h_hat + c_hat (model_based). Two discretisations over N sub-steps dt = Ts/N:
//  - euler: explicit Euler, the paper's dSPACE form for N = 1; chatters.
//  - implicit: implicit Euler of the set-valued sign (Acary-Brogliato style), solved in
//    closed form per sub-step: with g = 1/(1 + dt*b/a), P = g*(x2 + dt*r/a),
//    Q = g*dt*alpha (r = -y + dp*v + m) and E0 = y - x1 - dt*P,
//      |E0| <= dt*Q:  e+ = 0, sigma = E0/(dt*Q)          (on the sliding surface)
//      otherwise:     sqrt|e+| solves s^2 + dt*beta*s = |E0| - dt*Q, sigma = sign(E0)
//    then x1+ = y - e+, x2+ = P + Q*sigma. No chattering on the surface.

#include "piezotune/control/gain_set.hpp"
#include "piezotune/model/scalar.hpp"

namespace piezotune {

template <typename T>
struct ObserverEstimate {
  T x1_hat = T(0.0);  // [m]
  T x2_hat = T(0.0);  // [m/s]
};

// The observer's constants, in the scalar type (double, or a SIMD batch of lanes).
template <typename T>
struct ObserverCoefficients {
  T inv_a, b, dp, beta, alpha;  // the observer's model (1/a, b, dp) and gains
  T g, q;                       // implicit: g = 1/(1 + dt*b/a), q = g*dt*alpha
  double dt = 0.0;              // sub-step Ts/N
  int substeps = 1;
  bool implicit = false;
};

// Integrates over one controller sample with y, v and m held (the equations above).
template <typename T>
void ObserverSample(const ObserverCoefficients<T>& c, ObserverEstimate<T>& s, const T& y,
                    const T& v, const T& m) {
  using O = Ops<T>;
  const T dt(c.dt), zero(0.0), one(1.0);
  const T r = -y + c.dp * v + m;
  if (c.implicit) {
    for (int i = 0; i < c.substeps; ++i) {
      const T p = c.g * (s.x2_hat + dt * r * c.inv_a);
      const T e0 = y - s.x1_hat - dt * p;
      const T dtq = dt * c.q;
      const auto on_surface = O::Abs(e0) <= dtq;
      T e_next = zero;
      T sigma = O::Select(c.q > zero, e0 / dtq, zero);
      if (!O::All(on_surface)) {  // off the surface (for a scalar: the else branch)
        const T sign = O::Select(e0 > zero, one, -one);
        const T rhs = O::Abs(e0) - dtq;
        const T hb = dt * c.beta;
        const T root = T(0.5) * (-hb + O::Sqrt(hb * hb + T(4.0) * rhs));
        e_next = O::Select(on_surface, zero, sign * root * root);
        sigma = O::Select(on_surface, sigma, sign);
      }
      s.x1_hat = y - e_next;
      s.x2_hat = p + c.q * sigma;
    }
  } else {
    for (int i = 0; i < c.substeps; ++i) {
      const T e = y - s.x1_hat;
      const T sign_e = O::Select(e > zero, one, zero) - O::Select(e < zero, one, zero);
      const T x1_rate = s.x2_hat + c.beta * O::Sqrt(O::Abs(e)) * sign_e;
      const T x2_rate = c.inv_a * (r - c.b * s.x2_hat) + c.alpha * sign_e;
      s.x1_hat += dt * x1_rate;
      s.x2_hat += dt * x2_rate;
    }
  }
}

// The observer's constants: a, b, dp its (nominal) model, beta and alpha from the gains,
// N sub-steps of Ts/N.
inline ObserverCoefficients<double> MakeObserverCoefficients(double a, double b, double dp,
                                                             const GainSet& gains,
                                                             ObserverDiscretization discretization,
                                                             int substeps, double sample_time) {
  ObserverCoefficients<double> c;
  c.inv_a = 1.0 / a;
  c.b = b;
  c.dp = dp;
  c.beta = gains.beta;
  c.alpha = gains.alpha;
  c.substeps = substeps;
  c.dt = sample_time / substeps;
  c.implicit = discretization == ObserverDiscretization::kImplicit;
  c.g = 1.0 / (1.0 + c.dt * c.b * c.inv_a);
  c.q = c.g * c.dt * c.alpha;
  return c;
}

}  // namespace piezotune
