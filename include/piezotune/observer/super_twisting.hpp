#pragma once
// Modified super-twisting observer (seed eq. 5-7, docs/design.md section 4):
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

#include <cmath>

#include "piezotune/control/gain_set.hpp"

namespace piezotune {

struct ObserverState {
  double x1_hat = 0.0;  // [m]
  double x2_hat = 0.0;  // [m/s]
};

class SuperTwistingObserver {
 public:
  // a, b, dp: the observer's (nominal) model; beta, alpha from the gain set.
  SuperTwistingObserver(double a, double b, double dp, const GainSet& gains,
                        ObserverDiscretization discretization, int substeps,
                        double sample_time)
      : inv_a_(1.0 / a), b_(b), dp_(dp), beta_(gains.beta), alpha_(gains.alpha),
        implicit_(discretization == ObserverDiscretization::kImplicit),
        substeps_(substeps), dt_(sample_time / substeps) {
    g_ = 1.0 / (1.0 + dt_ * b_ * inv_a_);
  }

  // Integrates over one controller sample with y, v and m held.
  void Step(ObserverState& s, double y, double v, double m) const {
    const double r = -y + dp_ * v + m;
    if (implicit_) {
      for (int i = 0; i < substeps_; ++i) ImplicitSubstep(s, y, r);
    } else {
      for (int i = 0; i < substeps_; ++i) {
        const double e = y - s.x1_hat;
        const double sign_e = (e > 0.0) - (e < 0.0);
        const double x1_rate = s.x2_hat + beta_ * std::sqrt(std::abs(e)) * sign_e;
        const double x2_rate = inv_a_ * (r - b_ * s.x2_hat) + alpha_ * sign_e;
        s.x1_hat += dt_ * x1_rate;
        s.x2_hat += dt_ * x2_rate;
      }
    }
  }

 private:
  void ImplicitSubstep(ObserverState& s, double y, double r) const {
    const double p = g_ * (s.x2_hat + dt_ * r * inv_a_);
    const double q = g_ * dt_ * alpha_;
    const double e0 = y - s.x1_hat - dt_ * p;
    double e_next = 0.0, sigma = 0.0;
    if (std::abs(e0) <= dt_ * q) {
      sigma = q > 0.0 ? e0 / (dt_ * q) : 0.0;
    } else {
      sigma = e0 > 0.0 ? 1.0 : -1.0;
      const double rhs = std::abs(e0) - dt_ * q;
      const double hb = dt_ * beta_;
      const double root = 0.5 * (-hb + std::sqrt(hb * hb + 4.0 * rhs));
      e_next = sigma * root * root;
    }
    s.x1_hat = y - e_next;
    s.x2_hat = p + q * sigma;
  }

  double inv_a_, b_, dp_, beta_, alpha_;
  bool implicit_;
  int substeps_;
  double dt_, g_ = 1.0;
};

}  // namespace piezotune
