// The control law (docs/design.md "Controller") against the equations written out again here
// from the design text, on values where every term matters (xi1 of order 1, so tanh is
// not linear; every nominal term and feed-forward choice; both forms of K).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "piezotune/control/bounded_backstepping.hpp"

namespace piezotune {
namespace {

TEST(ControlLawTest, EveryFormAndTermMatchesTheDesignEquations) {
  const double a = 2.5e-8, b = 1.3e-4, dp = 1.7e-6;
  const GainSet gains{1.0, 2.0, 3.1, 0.7, 5.0, 0.25};
  const double ts = 2e-4;
  const double y = 0.9, x2_hat = -0.4, theta = 0.05, h_hat = 0.3;
  const SignalSample feedback{0.2, 0.6, 0.0}, r{0.25, 0.5, -1.5};
  for (ControlLawForm form : {ControlLawForm::kPaper, ControlLawForm::kLyapunov})
    for (NominalTerm nominal : {NominalTerm::kNone, NominalTerm::kState, NominalTerm::kReference})
      for (bool feedforward : {false, true}) {
        Variant v;
        v.control_law = form;
        v.nominal_term = nominal;
        v.hysteresis_feedforward = feedforward;
        const ControllerCoefficients<double> c =
            MakeControllerCoefficients(a, b, dp, gains, v, ts, 0.0, 10.0);
        const ControlOutputOf<double> out = ControlLaw(c, y, x2_hat, feedback, r, theta, h_hat);

        const double xi1 = y - feedback.value, xi2 = x2_hat - feedback.rate;
        const double s1 = std::tanh(xi1);
        const double z = xi2 + gains.lambda1 * s1;
        const double k = form == ControlLawForm::kPaper
                             ? gains.lambda1 * (z + gains.lambda1 * s1) + s1 + gains.lambda2 * z
                             : gains.lambda1 * (1.0 - s1 * s1) * xi2 + s1 + gains.lambda2 * z;
        const double n = nominal == NominalTerm::kState       ? y + b * x2_hat
                         : nominal == NominalTerm::kReference ? r.value + b * r.rate
                                                              : 0.0;
        const double f = feedforward ? h_hat : 0.0;
        const double u = (-theta + n + f + a * (r.acceleration - k)) / dp;
        const std::string what =
            ToString(form) + "/" + ToString(nominal) + (feedforward ? "/ff" : "");
        EXPECT_NEAR(out.u_cmd, u, 1e-12 * std::abs(u)) << what;
        EXPECT_NEAR(out.z, z, 1e-15) << what;
        // theta_hat_{k+1} = theta_hat_k + Ts*gamma*z, projected onto |theta| <= theta_max.
        const double theta_next = theta + ts * gains.gamma * z;
        EXPECT_NEAR(UpdateTheta(c, theta, z), std::clamp(theta_next, -0.25, 0.25), 1e-15) << what;
        EXPECT_EQ(UpdateTheta(c, 0.0, 1e9), 0.25) << what;
        EXPECT_EQ(UpdateTheta(c, 0.0, -1e9), -0.25) << what;
      }
}

}  // namespace
}  // namespace piezotune
