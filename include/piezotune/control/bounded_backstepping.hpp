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

#include <algorithm>
#include <cmath>

#include "piezotune/control/gain_set.hpp"
#include "piezotune/sim/signal.hpp"

namespace piezotune {

struct ControlOutput {
  double u_cmd = 0.0;  // command voltage before the amplifier's saturation [V]
  double z = 0.0;      // backstepping error variable [m/s]
};

class BoundedBackstepping {
 public:
  // a, b, dp: the controller's (nominal) model.
  BoundedBackstepping(double a, double b, double dp, const GainSet& gains,
                      const Variant& variant, double sample_time)
      : a_(a), b_(b), inv_dp_(1.0 / dp), lambda1_(gains.lambda1), lambda2_(gains.lambda2),
        gamma_ts_(gains.gamma * sample_time), theta_max_(gains.theta_max),
        form_(variant.control_law), nominal_(variant.nominal_term),
        feedforward_(variant.hysteresis_feedforward) {}

  // feedback: the reference the feedback terms compare with; r: the reference at t_k.
  ControlOutput Compute(double y, double x2_hat, const SignalSample& feedback,
                        const SignalSample& r, double theta_hat, double h_hat) const {
    const double xi1 = y - feedback.value;
    const double xi2 = x2_hat - feedback.rate;
    const double s1 = std::tanh(xi1);
    const double z = xi2 + lambda1_ * s1;
    const double k = form_ == ControlLawForm::kPaper
                         ? lambda1_ * (z + lambda1_ * s1) + s1 + lambda2_ * z
                         : lambda1_ * (1.0 - s1 * s1) * xi2 + s1 + lambda2_ * z;
    double n = 0.0;
    if (nominal_ == NominalTerm::kState) n = y + b_ * x2_hat;
    if (nominal_ == NominalTerm::kReference) n = r.value + b_ * r.rate;
    const double f = feedforward_ ? h_hat : 0.0;
    return {inv_dp_ * (-theta_hat + n + f + a_ * (r.acceleration - k)), z};
  }

  // theta_hat_{k+1} = theta_hat_k + Ts*gamma*z_k, projected onto |theta| <= theta_max.
  double UpdateTheta(double theta_hat, double z) const {
    return std::clamp(theta_hat + gamma_ts_ * z, -theta_max_, theta_max_);
  }

 private:
  double a_, b_, inv_dp_, lambda1_, lambda2_, gamma_ts_, theta_max_;
  ControlLawForm form_;
  NominalTerm nominal_;
  bool feedforward_;
};

}  // namespace piezotune
