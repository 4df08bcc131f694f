#include "piezotune/model/discrete_plant.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <vector>

namespace piezotune {
namespace {

// Fine-step oracle of the continuous model, independent of the closed forms: the
// Bouc-Wen jump at each sample instant is integrated as dh/dv with RK4 in v, and the
// linear part (x, x', creep) with RK4 in time at step Ts/kOracleSubsteps.
constexpr int kOracleSubsteps = 1000;  // RK4 step Ts/1000
constexpr int kJumpSubsteps = 200;

struct OracleState {
  double x = 0, xd = 0, h = 0, v_prev = 0;
  std::vector<double> c;
};

void OracleStep(OracleState& s, const PlantParameters& p, double v, double ts) {
  const double dv = v - s.v_prev;
  if (dv != 0.0) {
    const double sg = dv > 0 ? 1.0 : -1.0;
    auto f = [&](double h) { return p.A - p.B * sg * h - p.C * std::abs(h); };
    const double dw = dv / kJumpSubsteps;
    for (int i = 0; i < kJumpSubsteps; ++i) {
      const double k1 = f(s.h), k2 = f(s.h + 0.5 * dw * k1), k3 = f(s.h + 0.5 * dw * k2),
                   k4 = f(s.h + dw * k3);
      s.h += dw / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
  }
  s.v_prev = v;
  const int nc = p.num_creep();
  const int n = 2 + nc;
  auto rate = [&](const std::vector<double>& q) {
    std::vector<double> r(n);
    double creep = 0.0;
    for (int i = 0; i < nc; ++i) creep += q[2 + i];
    r[0] = q[1];
    r[1] = (p.dp * v - s.h + creep - q[0] - p.b * q[1]) / p.a;
    for (int i = 0; i < nc; ++i) r[2 + i] = (p.creep[i].k * v - q[2 + i]) / p.creep[i].tau;
    return r;
  };
  std::vector<double> q(n);
  q[0] = s.x;
  q[1] = s.xd;
  for (int i = 0; i < nc; ++i) q[2 + i] = s.c[i];
  const double dt = ts / kOracleSubsteps;
  std::vector<double> tmp(n);
  for (int step = 0; step < kOracleSubsteps; ++step) {
    const auto k1 = rate(q);
    for (int i = 0; i < n; ++i) tmp[i] = q[i] + 0.5 * dt * k1[i];
    const auto k2 = rate(tmp);
    for (int i = 0; i < n; ++i) tmp[i] = q[i] + 0.5 * dt * k2[i];
    const auto k3 = rate(tmp);
    for (int i = 0; i < n; ++i) tmp[i] = q[i] + dt * k3[i];
    const auto k4 = rate(tmp);
    for (int i = 0; i < n; ++i) q[i] += dt / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
  }
  s.x = q[0];
  s.xd = q[1];
  for (int i = 0; i < nc; ++i) s.c[i] = q[2 + i];
}

struct Comparison {
  double x_relative = 0.0, h_relative = 0.0;
};

Comparison Compare(const PlantParameters& p, const std::vector<double>& v, double ts) {
  const DiscretePlant<double> plant(PlantCoefficients<double>::FromParameters(p), ts);
  PlantState<double> exact;
  OracleState oracle;
  oracle.c.assign(p.num_creep(), 0.0);
  double max_dx = 0, max_x = 0, max_dh = 0, max_h = 0;
  for (double vk : v) {
    plant.Step(exact, vk);
    OracleStep(oracle, p, vk, ts);
    max_dx = std::max(max_dx, std::abs(exact.q[0] - oracle.x));
    max_x = std::max(max_x, std::abs(oracle.x));
    max_dh = std::max(max_dh, std::abs(exact.h - oracle.h));
    max_h = std::max(max_h, std::abs(oracle.h));
  }
  std::printf("exact vs RK4 oracle: max relative error x %.2e, h %.2e\n", max_dx / max_x,
              max_dh / max_h);
  return {max_dx / max_x, max_dh / max_h};
}

// Exact propagation within 1e-6 relative of the fine-step oracle over 1 s.
constexpr double kRelativeTolerance = 1e-6;
constexpr double kTs = 2e-4;
constexpr int kOneSecond = 5000;

TEST(DiscretePlantTest, MatchesOracleForSineAndStepInputs) {
  const PlantParameters p;
  std::vector<double> v(kOneSecond);
  for (int k = 0; k < kOneSecond; ++k)
    v[k] = 8.0 * std::sin(2 * std::numbers::pi * 7.0 * k * kTs) + (k > 2500 ? 2.0 : 0.0);
  const Comparison c = Compare(p, v, kTs);
  EXPECT_LT(c.x_relative, kRelativeTolerance);
  EXPECT_LT(c.h_relative, kRelativeTolerance);
}

TEST(DiscretePlantTest, MatchesOracleWithCreepElements) {
  PlantParameters p;
  p.creep = {{0.05, 0.3e-6}, {0.8, 0.2e-6}};  // illustrative creep, not from the paper
  std::vector<double> v(kOneSecond);
  for (int k = 0; k < kOneSecond; ++k) v[k] = k < 100 ? 0.0 : 5.0 + 0.5 * std::sin(0.01 * k);
  const Comparison c = Compare(p, v, kTs);
  EXPECT_LT(c.x_relative, kRelativeTolerance);
  EXPECT_LT(c.h_relative, kRelativeTolerance);
}

TEST(DiscretePlantTest, MatchesOracleOnSaturatingChatteringInput) {
  // The input the paper's 10 Hz Table 2 gains give in closed loop: it chatters between and
  // against the +-10 V limits. Which samples chatter depends on the last bit of every
  // operation of that loop (its sign-switching observer turns a 1e-16 difference into a
  // different trajectory within 10 samples), so the input is written out instead: a 12 V,
  // 10 Hz sine past the limits with a 3 V sample-to-sample toggle, saturated.
  const PlantParameters plant;
  std::vector<double> u_applied(kOneSecond);
  for (int k = 0; k < kOneSecond; ++k)
    u_applied[k] = plant.U.clamp(12.0 * std::sin(2 * std::numbers::pi * 10.0 * k * kTs) +
                                 (k % 2 ? 3.0 : -3.0));
  // Chatter: the voltage reverses direction from one sample to the next many times per
  // reference period (a smooth 10 Hz input reverses 20 times a second).
  int reversals = 0, saturated = 0;
  for (std::size_t k = 2; k < u_applied.size(); ++k) {
    const double step = u_applied[k] - u_applied[k - 1];
    const double previous = u_applied[k - 1] - u_applied[k - 2];
    reversals += step * previous < 0.0;
    saturated += std::abs(u_applied[k]) >= plant.U.max;
  }
  ASSERT_GT(saturated, 100) << "the input should saturate";
  ASSERT_GT(reversals, 200) << "the input should chatter";
  const Comparison c = Compare(plant, u_applied, kTs);
  EXPECT_LT(c.x_relative, kRelativeTolerance);
  EXPECT_LT(c.h_relative, kRelativeTolerance);
}

TEST(DiscretePlantTest, NonFiniteCoefficientsGiveNaNNotUndefinedBehaviour) {
  // What an optimiser's trial point can hand the plant (a = 0, inf or NaN):
  // the propagation is then undefined, and the state must come out NaN (diverged, a
  // failed residual), not from an integer overflow in the scaling (found by UBSan).
  for (const double a :
       {0.0, std::numeric_limits<double>::infinity(), std::numeric_limits<double>::quiet_NaN()}) {
    PlantCoefficients<double> c = PlantCoefficients<double>::FromParameters(PlantParameters{});
    c.a = a;
    const DiscretePlant<double> plant(c, 2e-4);
    PlantState<double> state;
    plant.Step(state, 1.0);
    EXPECT_TRUE(std::isnan(state.q[0])) << "a = " << a << ": x = " << state.q[0];
  }
}

TEST(DiscretePlantTest, StaticGainOfTheLinearPart) {
  // With h held at 0 (constant v after the jump, no further change), x -> dp*v - h.
  PlantParameters p;
  const DiscretePlant<double> plant(PlantCoefficients<double>::FromParameters(p), kTs);
  PlantState<double> s;
  for (int k = 0; k < 20000; ++k) plant.Step(s, 3.0);
  EXPECT_NEAR(s.q[0], p.dp * 3.0 - s.h, 1e-15);
  EXPECT_NEAR(s.q[1], 0.0, 1e-12);
}

}  // namespace
}  // namespace piezotune
