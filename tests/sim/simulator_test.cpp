#include "piezotune/sim/simulator.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "piezotune/sim/random.hpp"

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

Scenario SineScenario(double frequency) {
  Scenario s;
  s.reference = ParseSignal("sine:amplitude=50e-6,frequency=" + std::to_string(frequency), "test");
  s.duration = DefaultDuration(s.reference);
  s.gains = {2.0e3, 9e5, 3.0e3, 3.0e3, 0.3};  // Table 2, 10 Hz column
  return s;
}

TEST(SimulatorTest, AppliedVoltageNeverLeavesTheLimitOverARandomBatch) {
  Random random(20261214);
  for (int i = 0; i < 40; ++i) {
    Scenario s = SineScenario(1.0 + 60.0 * random.Uniform());
    s.duration = 0.2;
    // Half the runs on +-U, half on a range that need not hold 0 (a unipolar amplifier and beyond).
    const double u = 1.0 + 20.0 * random.Uniform();
    s.plant.U =
        i % 2 == 0 ? VoltageRange(u) : VoltageRange(-0.5 * u + u * random.Uniform(), 1.0 + u);
    s.model.U = s.plant.U;
    s.gains = {std::pow(10.0, 1 + 4 * random.Uniform()), std::pow(10.0, 2 + 6 * random.Uniform()),
               std::pow(10.0, 2 + 3 * random.Uniform()), std::pow(10.0, 2 + 3 * random.Uniform()),
               random.Uniform()};
    s.variant.control_law =
        random.Uniform() < 0.5 ? ControlLawForm::kPaper : ControlLawForm::kLyapunov;
    s.variant.hysteresis_feedforward = random.Uniform() < 0.5;
    s.variant.substeps = 1 + static_cast<int>(20 * random.Uniform());
    s.measurement = {50e-9, 20e-9, static_cast<int>(3 * random.Uniform())};
    s.seed = random.NextBits();
    Trace trace;
    const ScenarioResult r = SimulateScenario(s, &trace);
    const VoltageRange& range = s.plant.U;
    for (double v : trace.u_applied) {
      ASSERT_GE(v, range.min) << "scenario " << i;
      ASSERT_LE(v, range.max) << "scenario " << i;
    }
    EXPECT_LE(r.metrics.max_abs_u_applied, range.scale());
    EXPECT_GE(r.metrics.max_abs_u_cmd, r.metrics.max_abs_u_applied);
    // The signed extremes and the saturated share, against the trace of the same run.
    const auto samples = static_cast<std::size_t>(r.samples);
    ASSERT_EQ(trace.u_cmd.size(), samples);
    double lowest = trace.u_cmd[0], highest = trace.u_cmd[0], outside = 0.0;
    for (const double c : trace.u_cmd) {
      lowest = std::min(lowest, c);
      highest = std::max(highest, c);
      outside += c < range.min || c > range.max;
    }
    EXPECT_EQ(r.metrics.min_u_cmd, lowest) << "scenario " << i;
    EXPECT_EQ(r.metrics.max_u_cmd, highest) << "scenario " << i;
    EXPECT_EQ(r.metrics.saturated_fraction, outside / static_cast<double>(samples))
        << "scenario " << i;
  }
}

TEST(SimulatorTest, OrderWithinASampleFollowsDesign) {
  // At k = 0 everything is at rest: y_0 = 0, u_0 from the reference alone, and the
  // plant has not moved yet; theta_hat_1 = Ts*gamma*z_0.
  Scenario s = SineScenario(10.0);
  s.duration = 3 * s.sample_time;
  Trace trace;
  SimulateScenario(s, &trace);
  ASSERT_EQ(trace.t.size(), 3u);
  EXPECT_EQ(trace.x[0], 0.0);
  EXPECT_EQ(trace.theta_hat[0], 0.0);
  // z_0 = (x2_hat - xd') + lambda1*tanh(y - xd) = -xd'(0) at rest.
  const double xd_rate0 = 50e-6 * 2 * M_PI * 10;
  EXPECT_NEAR(trace.theta_hat[1], s.sample_time * s.gains.gamma * (-xd_rate0), 1e-18);
  EXPECT_GT(std::abs(trace.x[1]), 0.0);
}

TEST(SimulatorTest, ObserverConvergenceInOpenLoop) {
  // Open loop, 10 Hz sine input as in the seed's Fig. 3, Ts = 10 us, N = 1.
  // alpha = 1e4 m/s^2 is above the hysteresis term max|h|/a ~ 2.3e3 m/s^2.
  Scenario s = SineScenario(10.0);
  s.mode = LoopMode::kOpenLoop;
  s.sample_time = 1e-5;
  s.variant.substeps = 1;
  s.gains = {1e3, 1e4, 1, 1, 0};
  // The implicit discretisation stays on the sliding surface: within the seed's 6 ms.
  s.variant.discretization = ObserverDiscretization::kImplicit;
  const ScenarioResult implicit = SimulateScenario(s);
  EXPECT_FALSE(implicit.diverged);
  EXPECT_LT(implicit.metrics.observer_convergence_time, 6e-3);
  // Explicit Euler chatters: x2_hat jumps by alpha*Ts = 0.1 m/s per sample, far above
  // the 2% band (2% of 2*pi*10 Hz*50 um = 63 um/s), so it never counts as converged.
  s.variant.discretization = ObserverDiscretization::kEuler;
  EXPECT_TRUE(std::isinf(SimulateScenario(s).metrics.observer_convergence_time));
  // alpha below the hysteresis term cannot hold the surface, implicit or not.
  s.variant.discretization = ObserverDiscretization::kImplicit;
  s.gains.alpha = 5e2;
  Trace trace;
  EXPECT_TRUE(std::isinf(SimulateScenario(s, &trace).metrics.observer_convergence_time));
  double max_h = 0.0;
  for (double h : trace.h) max_h = std::max(max_h, std::abs(h));
  EXPECT_GT(max_h / s.plant.a, 2 * s.gains.alpha);
}

TEST(SimulatorTest, StepMetrics) {
  Scenario s;
  s.reference = ParseSignal("step:height=50e-6", "test");
  s.duration = 0.1;
  s.sample_time = 1e-5;
  s.variant = {ControlLawForm::kLyapunov,
               NominalTerm::kState,
               true,
               ObserverModel::kModelBased,
               ObserverDiscretization::kImplicit,
               1};
  s.gains = {5e2, 5e3, 2e3, 2e3, 0.3};
  const ScenarioResult r = SimulateScenario(s);
  ASSERT_FALSE(r.diverged);
  EXPECT_GT(r.metrics.rise_time, 0.0);
  EXPECT_LT(r.metrics.settling_time, 0.1);
  EXPECT_GE(r.metrics.overshoot_percent, 0.0);
  EXPECT_LT(std::abs(r.metrics.final_error), 0.02 * 50e-6);
}

TEST(SimulatorTest, DivergingRunIsAResultNotACrash) {
  Scenario s = SineScenario(10.0);
  s.plant.U = 1e9;  // no saturation to bound it
  s.model.U = 1e9;
  s.gains = {1e6, 1e12, 1e6, 1e6, 10};
  s.variant.substeps = 1;
  s.duration = 0.5;
  ScenarioResult r;
  ASSERT_NO_THROW(r = SimulateScenario(s));
  EXPECT_TRUE(r.diverged);
  EXPECT_TRUE(std::isinf(r.metrics.max_error_percent));
}

TEST(SimulatorTest, OverflowToInfOrNaNIsDivergedWithInfiniteErrorNeverANumberThatLooksGood) {
  // Gains near the largest double overflow the observer to inf in the first samples,
  // and inf - inf is NaN: the run must end as diverged, its errors +inf, none NaN.
  for (const ControlLawForm law : {ControlLawForm::kPaper, ControlLawForm::kLyapunov}) {
    Scenario s = SineScenario(10.0);
    s.variant.control_law = law;
    s.variant.substeps = 1;
    s.gains = {1e300, 1e300, 1e300, 1e300, 1e300};
    ScenarioResult r;
    ASSERT_NO_THROW(r = SimulateScenario(s));
    EXPECT_TRUE(r.diverged);
    EXPECT_LT(r.samples, 10) << "caught at once";
    for (const double e : {r.metrics.max_error, r.metrics.max_error_percent, r.metrics.rms_error,
                           r.metrics.rms_error_percent})
      EXPECT_TRUE(std::isinf(e) && e > 0) << e;
    EXPECT_FALSE(std::isnan(r.metrics.max_abs_u_cmd));
  }
}

TEST(SimulatorTest, InvalidScenarioThrowsNamingTheField) {
  Scenario s = SineScenario(10.0);
  s.sample_time = 0.0;
  EXPECT_THAT([&] { SimulateScenario(s); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("Scenario::sample_time = 0")));
  s = SineScenario(10.0);
  s.gains.alpha = -1;
  EXPECT_THAT([&] { SimulateScenario(s); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("Scenario::gains.alpha = -1")));
  s = SineScenario(10.0);
  s.reference = ParseSignal("sweep:from=1,to=10,points=3", "t");
  EXPECT_THAT([&] { SimulateScenario(s); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("sweep")));
}

TEST(SimulatorTest, MeasurementQuantisesDelaysAndIsSeeded) {
  Scenario s = SineScenario(10.0);
  s.duration = 0.05;
  s.measurement = {50e-9, 0.0, 2};
  Trace trace;
  SimulateScenario(s, &trace);
  for (std::size_t k = 2; k < trace.y.size(); ++k) {
    EXPECT_NEAR(trace.y[k], 50e-9 * std::round(trace.x[k - 2] / 50e-9), 1e-21);
  }
  // ADC order: the noise dithers the quantiser, so every sample is on the grid.
  s.measurement = {50e-9, 20e-9, 0, true};
  Trace adc;
  SimulateScenario(s, &adc);
  int off_grid_moves = 0;
  for (std::size_t k = 0; k < adc.y.size(); ++k) {
    EXPECT_NEAR(adc.y[k] / 50e-9, std::round(adc.y[k] / 50e-9), 1e-9);
    off_grid_moves += std::abs(adc.y[k] - 50e-9 * std::round(adc.x[k] / 50e-9)) > 1e-12;
  }
  EXPECT_GT(off_grid_moves, 0);  // the noise moved some samples to another level
  s.measurement = {0.0, 20e-9, 0};
  Trace a, b, c;
  SimulateScenario(s, &a);
  SimulateScenario(s, &b);
  s.seed = 2;
  SimulateScenario(s, &c);
  EXPECT_EQ(a.y, b.y);
  EXPECT_NE(a.y, c.y);
}

TEST(SimulatorTest, MeasurementNoiseHasItsStandardDeviationAfterTheQuantiser) {
  // y_k = Q(x_k) + sigma*n_k (docs/design.md "Plant"): y - Q(x) is the noise itself, with
  // mean 0 and standard deviation sigma. Over N = 25,000 samples the sample standard
  // deviation has a relative standard error of 1/sqrt(2N) = 0.45 %: 2 % is 4.5 of them,
  // and a noise off by a factor (0.5, 2) or drawn twice (sqrt 2) is far outside.
  Scenario s = SineScenario(10.0);
  s.duration = 5.0;
  const double q = 50e-9, sigma = 20e-9;
  s.measurement = {q, sigma, 0};
  Trace trace;
  SimulateScenario(s, &trace);
  ASSERT_EQ(trace.y.size(), 25000u);
  double sum = 0.0, sum_squares = 0.0;
  for (std::size_t k = 0; k < trace.y.size(); ++k) {
    const double n = trace.y[k] - q * std::round(trace.x[k] / q);
    sum += n;
    sum_squares += n * n;
  }
  const double count = static_cast<double>(trace.y.size());
  const double mean = sum / count;
  const double std_dev = std::sqrt(sum_squares / count - mean * mean);
  EXPECT_NEAR(mean, 0.0, 5.0 * sigma / std::sqrt(count));
  EXPECT_NEAR(std_dev / sigma, 1.0, 0.02);
}

TEST(BandwidthTest, InterpolatesTheMinus3dBCrossing) {
  // First-order low pass with corner 100 Hz: |G| = 1/sqrt(1 + (f/100)^2).
  std::vector<double> f, g;
  for (int i = 0; i < 31; ++i) {
    f.push_back(std::pow(10.0, 3.0 * i / 30.0));
    g.push_back(1.0 / std::sqrt(1.0 + std::pow(f.back() / 100.0, 2)));
  }
  // -3 dB is at 99.77 Hz for 1/sqrt(2) = -3.0103 dB; log interpolation error < 2%.
  EXPECT_NEAR(BandwidthFromSweep(f, g), 100.0, 2.0);
  EXPECT_TRUE(std::isinf(BandwidthFromSweep({1, 10}, {1, 1})));
}

}  // namespace
}  // namespace piezotune

namespace piezotune {
namespace {

// The run length follows the reference unless it is set: replacing a scenario's 1 Hz
// reference by a 0.2 Hz one runs 10 periods (50 s), not the old reference's 10 s.
TEST(ScenarioTest, TheRunLengthFollowsTheReferenceUnlessSet) {
  Scenario s;
  s.reference = ParseSignal("sine:amplitude=5e-05,frequency=1", "test");
  EXPECT_DOUBLE_EQ(s.run_length(), 10.0);
  s.reference = ParseSignal("sine:amplitude=5e-05,frequency=0.2", "test");
  EXPECT_DOUBLE_EQ(s.run_length(), 50.0);
  EXPECT_EQ(s.num_samples(), 250000);
  s.duration = 0.5;
  EXPECT_DOUBLE_EQ(s.run_length(), 0.5);
  EXPECT_EQ(s.num_samples(), 2500);
}

}  // namespace
}  // namespace piezotune
