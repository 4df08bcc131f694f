// The internal model of the period (docs/design.md "The internal model of the period") and the
// constants of the observer and controller (sections 4, 5 and 5b), each recomputed here from the
// design text's formulas, written out again; and a closed-form case: a linear plant whose gain is
// 20 % above the model's, so that the model-based feed-forward leaves a sinusoidal input
// disturbance of known amplitude at the reference's frequency, which the term must cancel.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "piezotune/control/bounded_backstepping.hpp"
#include "piezotune/observer/super_twisting.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(HarmonicTermTest, ObserverAndControllerConstantsAreTheDesignFormulas) {
  const double a = 4.4e-9, b = 3.7e-6, dp = 6.8e-6, ts = 2e-4;
  GainSet g{1.5e3, 2.5e8, 3.5e3, 4.5e2, 0.35, 2e-6};
  g.harmonic_gain = 0.07;
  g.harmonic_phase = {0.9, -2.1, 3.0};
  Variant v;
  v.harmonics = 3;
  for (const int substeps : {1, 7}) {
    const auto disc =
        substeps == 1 ? ObserverDiscretization::kImplicit : ObserverDiscretization::kEuler;
    const ObserverCoefficients<double> o =
        MakeObserverCoefficients(a, b, dp, g, disc, substeps, ts);
    const double dt = ts / substeps;
    EXPECT_EQ(o.inv_a, 1.0 / a);
    EXPECT_EQ(o.b, b);
    EXPECT_EQ(o.dp, dp);
    EXPECT_EQ(o.beta, g.beta);
    EXPECT_EQ(o.alpha, g.alpha);
    EXPECT_EQ(o.dt, dt);
    EXPECT_EQ(o.substeps, substeps);
    EXPECT_EQ(o.implicit, substeps == 1);
    EXPECT_NEAR(o.g, 1.0 / (1.0 + dt * b / a), 1e-15);
    EXPECT_NEAR(o.q, (1.0 / (1.0 + dt * b / a)) * dt * g.alpha, 1e-9 * o.q);
  }
  const double f = 30.0, w = 2.0 * kPi * f, u_limit = 10.0;
  const ControllerCoefficients<double> k =
      MakeControllerCoefficients(a, b, dp, g, v, ts, w, u_limit);
  EXPECT_EQ(k.a, a);
  EXPECT_EQ(k.b, b);
  EXPECT_EQ(k.inv_dp, 1.0 / dp);
  EXPECT_EQ(k.lambda1, g.lambda1);
  EXPECT_EQ(k.lambda2, g.lambda2);
  EXPECT_NEAR(k.gamma_ts, ts * g.gamma, 1e-18);
  EXPECT_EQ(k.theta_max, g.theta_max);
  // Section 5b: g_h = Ts*harmonic_gain, h_max = dp*max|U|, (cos, sin)(phi_i), (cos, sin)(i w Ts).
  EXPECT_EQ(k.harmonics, 3);
  EXPECT_NEAR(k.harmonic_gain_ts, ts * 0.07, 1e-18);
  EXPECT_NEAR(k.harmonic_max, dp * 10.0, 1e-20);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(k.cos_phase[i], std::cos(g.harmonic_phase[i]), 1e-15) << i;
    EXPECT_NEAR(k.sin_phase[i], std::sin(g.harmonic_phase[i]), 1e-15) << i;
    EXPECT_NEAR(k.cos_step[i], std::cos((i + 1) * w * ts), 1e-15) << i;
    EXPECT_NEAR(k.sin_step[i], std::sin((i + 1) * w * ts), 1e-15) << i;
  }
  // No period (w = 0) or no harmonics: the term is off.
  EXPECT_EQ(MakeControllerCoefficients(a, b, dp, g, v, ts, 0.0, u_limit).harmonics, 0);
  Variant off;
  EXPECT_EQ(
      MakeControllerCoefficients(a, b, dp, GainSet{1, 1, 1, 1, 1}, off, ts, w, u_limit).harmonics,
      0);
}

TEST(HarmonicTermTest, OneSampleIsTheDesignTextsOrderOfOperations) {
  const double ts = 2e-4, w = 2.0 * kPi * 30.0, dp = 6.8e-6;
  GainSet g{1.0, 1.0, 1.0, 1.0, 0.0};
  g.harmonic_gain = 1e5;
  g.harmonic_phase = {1.2, -0.7};
  Variant v;
  v.harmonics = 2;
  const ControllerCoefficients<double> k =
      MakeControllerCoefficients(1e-9, 1e-6, dp, g, v, ts, w, 10.0);
  HarmonicState<double> h;
  // After n samples the rotation is (cos, sin)(i w n Ts) to rounding.
  const double z = 3e-4;
  double p[2] = {0, 0}, q[2] = {0, 0};
  const double h_max = dp * 10.0;
  for (int n = 0; n < 2000; ++n) {
    const double t = n * ts;
    // The design text: theta_k, then p_i, q_i along cos/sin(i w t_k + phi_i), clamped.
    double sum = 0.0;
    for (int i = 0; i < 2; ++i)
      sum += p[i] * std::cos((i + 1) * w * t) + q[i] * std::sin((i + 1) * w * t);
    ASSERT_NEAR(AdaptiveTerm(k, h, 0.25), 0.25 + sum, 1e-12) << n;
    for (int i = 0; i < 2; ++i) {
      p[i] = std::clamp(
          p[i] + ts * g.harmonic_gain * z * std::cos((i + 1) * w * t + g.harmonic_phase[i]), -h_max,
          h_max);
      q[i] = std::clamp(
          q[i] + ts * g.harmonic_gain * z * std::sin((i + 1) * w * t + g.harmonic_phase[i]), -h_max,
          h_max);
    }
    UpdateHarmonics(k, h, z);
    for (int i = 0; i < 2; ++i) {
      ASSERT_NEAR(h.p[i], p[i], 1e-10 * h_max) << n << " " << i;
      ASSERT_NEAR(h.q[i], q[i], 1e-10 * h_max) << n << " " << i;
      ASSERT_NEAR(h.c[i], std::cos((i + 1) * w * (t + ts)), 1e-12) << n;
      ASSERT_NEAR(h.s[i], std::sin((i + 1) * w * (t + ts)), 1e-12) << n;
    }
  }
  // The gain drives the coefficients to the bound, which holds them there.
  EXPECT_EQ(std::max(std::abs(h.p[0]), std::abs(h.q[0])), h_max);
}

// A linear plant (hysteresis 1e-9 of the paper's) whose dp is 20 % above the model's, with
// an ideal sensor: the feed-forward (n = reference, a*xd'') leaves the disturbance
// (1 - dp_model/dp_plant)*(xd + b*xd' + a*xd'') in theta's units, a sine at the reference's
// frequency. Without the term the loop leaves 19.9 % of the amplitude; with it the error
// must fall under 2 % of that (measured: 0.303 %, 1.5 %). What is left is not the
// disturbance: the term nulls z's component at w, and z = xi2 + lambda1*s1 holds the
// observer's velocity error at 30 Hz too, so xi1 keeps that error over lambda1 (adapting
// from lambda1*s1 instead cancels this case to 1e-9 %, but tunes worse on the robust set:
// docs/robust-tuning.md "The internal model of the period").
Scenario LinearPlantWithGainError(int harmonics) {
  Scenario s;
  s.plant.A = s.model.A = 3.08e-15;
  s.plant.dp = 1.2 * s.model.dp;
  s.reference = ParseSignal("sine:amplitude=5e-05,frequency=30", "test");
  s.measurement = {0.0, 0.0, 0, false};
  s.duration = 2.0;
  s.variant.control_law = ControlLawForm::kLyapunov;
  s.variant.nominal_term = NominalTerm::kReference;
  s.variant.discretization = ObserverDiscretization::kImplicit;
  s.variant.substeps = 1;
  s.variant.harmonics = harmonics;
  s.gains = {2e3, 2e8, 3.5e3, 3.6e2, 0.0};
  if (harmonics > 0) {
    s.gains.harmonic_gain = 0.03;
    s.gains.harmonic_phase = {1.0};
  }
  return s;
}

TEST(HarmonicTermTest, CancelsAKnownSinusoidalInputDisturbanceOnALinearPlant) {
  const ScenarioResult without = SimulateScenario(LinearPlantWithGainError(0));
  const ScenarioResult with = SimulateScenario(LinearPlantWithGainError(1));
  ASSERT_FALSE(without.diverged);
  ASSERT_FALSE(with.diverged);
  EXPECT_GT(without.metrics.max_error_percent, 0.5);
  EXPECT_LT(with.metrics.max_error_percent, 0.02 * without.metrics.max_error_percent);
  EXPECT_LT(with.metrics.max_error_percent, 0.35);
  // The disturbance's amplitude, for the record of what was cancelled.
  const PlantParameters m;
  const double w = 2.0 * kPi * 30.0;
  const double amplitude = (1.0 - 1.0 / 1.2) * 5e-5 * std::hypot(1.0 - m.a * w * w, m.b * w);
  RecordProperty("disturbance_m", std::to_string(amplitude));
  RecordProperty("error_without_percent", std::to_string(without.metrics.max_error_percent));
  RecordProperty("error_with_percent", std::to_string(with.metrics.max_error_percent));
}

}  // namespace
}  // namespace piezotune
