// The metrics of a run (docs/design.md "Scenarios and metrics", include/piezotune/sim/metrics.hpp)
// against values derived here without the code under test: the steady-state error over
// exactly the documented window, the fundamental of x against the analytic ZOH frequency
// response of the second-order plant, and rise, settling and overshoot against the
// analytic step response of the same plant. Every run goes through SimulateScenario.
//
// The documented window: the last 2 periods of a periodic (sine) reference, i.e. the
// last W = round(2 / (f Ts)) samples k = n - W .. n - 1; else the last 20 % of the run,
// W = round(0.2 n). Each test also checks that a window one sample earlier or later gives
// a measurably different expected value, so a shifted window cannot pass.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <memory>
#include <vector>

#include "piezotune/sim/simulator.hpp"

namespace piezotune {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Hysteresis off: Bouc-Wen's A must be > 0 (PlantParameters::Validate), so it is made so
// small that |h| <= A/(B+C) ~ 3e-300 m is far below the rounding of x.
PlantParameters LinearPlant(double a, double b, double dp) {
  PlantParameters p;
  p.a = a;
  p.b = b;
  p.dp = dp;
  p.A = 1e-300;
  return p;
}

Signal Sine(double amplitude, double frequency) {
  Signal s;
  s.kind = SignalKind::kSine;
  s.amplitude = amplitude;
  s.frequency = frequency;
  return s;
}

Signal Step(double height) {
  Signal s;
  s.kind = SignalKind::kStep;
  s.height = height;
  return s;
}

// Open loop with the input at 0 V: the plant stays exactly at rest, so e_k = -xd(t_k).
Scenario AtRest(const Signal& reference, double ts, std::int64_t n) {
  Scenario s = OpenLoopScenario(PlantParameters{}, Step(0.0), ts, static_cast<double>(n) * ts);
  s.reference = reference;
  return s;
}

struct WindowErrors {
  double max = 0.0, rms = 0.0;
};

// max |e| and RMS e over samples [first, last) of e_k = x_k - xd_k.
WindowErrors Errors(const std::vector<double>& e, std::int64_t first, std::int64_t last) {
  WindowErrors w;
  double sum = 0.0;
  for (std::int64_t k = first; k < last; ++k) {
    w.max = std::max(w.max, std::abs(e[static_cast<std::size_t>(k)]));
    sum += e[static_cast<std::size_t>(k)] * e[static_cast<std::size_t>(k)];
  }
  w.rms = std::sqrt(sum / static_cast<double>(last - first));
  return w;
}

std::vector<double> TraceError(const Trace& trace) {
  std::vector<double> e(trace.size());
  for (std::size_t k = 0; k < e.size(); ++k) e[k] = trace.x[k] - trace.xd[k];
  return e;
}

// A sine whose sampled peak just before the 2-period window is larger than any sample
// in it: found by scanning frequencies with the sampled closed form -A sin(2 pi f k Ts).
TEST(MetricsFirstPrinciplesTest, SineErrorIsOverExactlyTheLastTwoPeriods) {
  const double ts = 1e-3, amplitude = 50e-6;
  const std::int64_t n = 1000;
  double frequency = 0.0;
  std::int64_t window = 0;
  std::vector<double> e(n);
  for (int i = 0; i < 4000 && frequency == 0.0; ++i) {
    const double f = 40.0 + 0.01 * i;
    const std::int64_t w = std::llround(2.0 / (f * ts));
    for (std::int64_t k = 0; k < n; ++k)
      e[k] = -amplitude * std::sin(2.0 * kPi * f * static_cast<double>(k) * ts);
    const double inside = Errors(e, n - w, n).max;
    if (std::abs(e[n - w - 1]) > inside * (1.0 + 1e-3)) {
      frequency = f;
      window = w;
    }
  }
  ASSERT_GT(frequency, 0.0) << "no frequency puts the largest error just before the window";

  Trace trace;
  const ScenarioResult r = SimulateScenario(AtRest(Sine(amplitude, frequency), ts, n), &trace);
  ASSERT_EQ(r.samples, n);
  ASSERT_EQ(trace.size(), static_cast<std::size_t>(n));
  for (std::int64_t k = 0; k < n; ++k) {
    ASSERT_EQ(trace.x[k], 0.0) << "the plant must stay at rest at 0 V";
    ASSERT_NEAR(trace.xd[k], -e[k], 1e-12 * amplitude) << k;
  }
  const std::vector<double> traced = TraceError(trace);
  const WindowErrors expected = Errors(traced, n - window, n);
  const WindowErrors earlier = Errors(traced, n - window - 1, n - 1);
  const WindowErrors later = Errors(traced, n - window + 1, n);
  // The largest error sits just outside: a window one sample early would report it.
  ASSERT_GT(Errors(traced, n - window - 1, n).max, expected.max * (1.0 + 1e-3));
  ASSERT_GT(std::abs(earlier.rms - expected.rms), 1e-6 * expected.rms);
  ASSERT_GT(std::abs(later.rms - expected.rms), 1e-6 * expected.rms);

  EXPECT_EQ(r.metrics.max_error, expected.max) << "f = " << frequency << " Hz, W = " << window;
  EXPECT_NEAR(r.metrics.rms_error, expected.rms, 1e-12 * expected.rms);
  EXPECT_NEAR(r.metrics.max_error_percent, 100.0 * expected.max / amplitude, 1e-10);
  EXPECT_NEAR(r.metrics.rms_error_percent, 100.0 * expected.rms / amplitude, 1e-10);
}

// A recorded reference (csv, not periodic): the window is the last 20 % of the run. The
// reference holds a spike one sample before the window and a smaller one at its first
// and its last sample, on a background of small random values.
TEST(MetricsFirstPrinciplesTest, NonPeriodicErrorIsOverExactlyTheLastFifthOfTheRun) {
  const double ts = 1e-3;
  const std::int64_t n = 997;  // 0.2 n = 199.4: W = 199
  const std::int64_t window = 199;
  std::vector<double> t(n + 1), xd(n + 1);
  std::uint64_t state = 12345;
  for (std::int64_t k = 0; k <= n; ++k) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    t[k] = static_cast<double>(k) * ts;
    xd[k] = 1e-6 * (static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5);
  }
  xd[n - window - 1] = 9e-6;  // just outside
  xd[n - window] = -6e-6;     // first inside
  xd[n - 1] = 5e-6;           // last inside
  Signal reference;
  reference.kind = SignalKind::kCsv;
  reference.samples = std::make_shared<const CubicSpline>(t, xd);

  Trace trace;
  const ScenarioResult r = SimulateScenario(AtRest(reference, ts, n), &trace);
  ASSERT_EQ(r.samples, n);
  for (std::int64_t k = 0; k < n; ++k) ASSERT_NEAR(trace.xd[k], xd[k], 1e-18) << k;
  const std::vector<double> e = TraceError(trace);
  const WindowErrors expected = Errors(e, n - window, n);
  EXPECT_NEAR(expected.max, 6e-6, 1e-18);  // the spike outside does not count
  ASSERT_GT(std::abs(Errors(e, n - window - 1, n - 1).rms - expected.rms), 1e-3 * expected.rms);
  ASSERT_GT(std::abs(Errors(e, n - window + 1, n).rms - expected.rms), 1e-3 * expected.rms);

  EXPECT_EQ(r.metrics.max_error, expected.max);
  EXPECT_NEAR(r.metrics.rms_error, expected.rms, 1e-12 * expected.rms);
  EXPECT_NEAR(r.metrics.max_error_percent, 100.0 * expected.max / 9e-6,
              1e-10);  // scale: the csv peak
}

// The same window holds in closed loop with noise, where e_k comes from the dynamics.
TEST(MetricsFirstPrinciplesTest, ClosedLoopErrorMetricsMatchTheTraceOverTheWindow) {
  Scenario s;
  s.reference = Sine(50e-6, 30.0);
  s.duration = 0.2;
  s.gains = {2.0e3, 9e5, 3.0e3, 3.0e3, 0.3};
  s.variant.discretization = ObserverDiscretization::kImplicit;
  s.variant.substeps = 1;
  s.measurement = {50e-9, 20e-9, 1};
  s.seed = 77;
  Trace trace;
  const ScenarioResult r = SimulateScenario(s, &trace);
  const std::int64_t n = s.num_samples();
  ASSERT_EQ(r.samples, n);
  ASSERT_FALSE(r.diverged);
  const std::int64_t window = std::llround(2.0 / (30.0 * s.sample_time));  // 333 samples
  const std::vector<double> e = TraceError(trace);
  const WindowErrors expected = Errors(e, n - window, n);
  ASSERT_GT(std::abs(Errors(e, n - window - 1, n - 1).rms - expected.rms), 1e-9 * expected.rms);
  ASSERT_GT(std::abs(Errors(e, n - window + 1, n).rms - expected.rms), 1e-9 * expected.rms);
  EXPECT_EQ(r.metrics.max_error, expected.max);
  EXPECT_NEAR(r.metrics.rms_error, expected.rms, 1e-13 * expected.rms);
  double max_u = 0.0, max_v = 0.0;
  for (std::size_t k = 0; k < trace.size(); ++k) {
    max_u = std::max(max_u, std::abs(trace.u_cmd[k]));
    max_v = std::max(max_v, std::abs(trace.u_applied[k]));
  }
  EXPECT_EQ(r.metrics.max_abs_u_cmd, max_u);
  EXPECT_EQ(r.metrics.max_abs_u_applied, max_v);
}

// ZOH discretisation of a x'' + b x' + x = dp v in closed form (underdamped):
// Phi = exp(F Ts) = e^{sigma Ts} (cos(wd Ts) I + sin(wd Ts)/wd (F - sigma I)),
// Gamma = F^{-1} (Phi - I) g, and G(z) = [1 0] (z I - Phi)^{-1} Gamma.
struct Zoh {
  double phi[2][2], gamma[2];
};

Zoh Discretise(double a, double b, double dp, double ts) {
  const double f[2][2] = {{0.0, 1.0}, {-1.0 / a, -b / a}};
  const double sigma = -b / (2.0 * a), wd = std::sqrt(1.0 / a - sigma * sigma);
  const double e = std::exp(sigma * ts), c = std::cos(wd * ts), s = std::sin(wd * ts) / wd;
  Zoh z;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      z.phi[i][j] = e * ((i == j ? c : 0.0) + s * (f[i][j] - (i == j ? sigma : 0.0)));
  // F^{-1} = [[-b, -a], [1, 0]] (det F = 1/a); g = [0, dp/a].
  const double m0 = z.phi[0][1] * dp / a, m1 = (z.phi[1][1] - 1.0) * dp / a;  // (Phi - I) g
  z.gamma[0] = -b * m0 - a * m1;
  z.gamma[1] = m0;
  return z;
}

std::complex<double> FrequencyResponse(const Zoh& z, double omega, double ts) {
  const std::complex<double> q = std::polar(1.0, omega * ts);
  const std::complex<double> m00 = q - z.phi[0][0], m01 = -z.phi[0][1], m10 = -z.phi[1][0],
                             m11 = q - z.phi[1][1];
  const std::complex<double> det = m00 * m11 - m01 * m10;
  return (m11 * z.gamma[0] - m01 * z.gamma[1]) / det;  // first row of the inverse times Gamma
}

TEST(MetricsFirstPrinciplesTest, FundamentalMatchesTheAnalyticZohFrequencyResponse) {
  const PlantParameters paper;  // a, b, dp of the seed paper: 2.39 kHz, damping 0.028
  const double ts = kDefaultSampleTime, volts = 2.0;
  const Zoh zoh = Discretise(paper.a, paper.b, paper.dp, ts);
  for (double frequency : {1.0, 10.0, 100.0, 700.0, 2000.0}) {
    SCOPED_TRACE(frequency);
    const PlantParameters plant = LinearPlant(paper.a, paper.b, paper.dp);
    // Default length max(1 s, 10 periods): the free modes (e^{-b t / 2a}, 2.4 ms) are gone.
    Scenario s = OpenLoopScenario(plant, Sine(volts, frequency), ts,
                                  DefaultDuration(Sine(volts, frequency)));
    s.reference = Sine(paper.dp * volts, frequency);  // the fundamental is over this amplitude
    const ScenarioResult r = SimulateScenario(s);
    const std::complex<double> g = FrequencyResponse(zoh, 2.0 * kPi * frequency, ts) / paper.dp;
    EXPECT_NEAR(r.metrics.fundamental_gain, std::abs(g), 1e-7 * std::abs(g));
    EXPECT_NEAR(r.metrics.fundamental_phase, std::arg(g), 1e-7);
  }
  // A plant resonating at 100 Hz (damping 0.2) sampled at the same Ts: above its
  // resonance the lag passes 90 degrees (the fitted sine's coefficient turns negative)
  // and heads for 180 degrees plus the ZOH's lag.
  const double wn = 2.0 * kPi * 100.0, a = 1.0 / (wn * wn), b = 0.4 / wn, dp = 1e-6;
  const Zoh slow = Discretise(a, b, dp, ts);
  for (double frequency : {10.0, 100.0, 300.0, 1000.0}) {
    SCOPED_TRACE(frequency);
    Scenario s = OpenLoopScenario(LinearPlant(a, b, dp), Sine(volts, frequency), ts, 1.0);
    s.reference = Sine(dp * volts, frequency);
    const ScenarioResult r = SimulateScenario(s);
    const std::complex<double> g = FrequencyResponse(slow, 2.0 * kPi * frequency, ts) / dp;
    if (frequency > 100.0) {
      ASSERT_LT(std::cos(std::arg(g)), 0.0);  // more than 90 degrees of lag
    }
    EXPECT_NEAR(r.metrics.fundamental_gain, std::abs(g), 1e-7 * std::abs(g));
    // Phases compared modulo 2 pi (both are principal values; past 180 degrees they wrap).
    EXPECT_NEAR(std::remainder(r.metrics.fundamental_phase - std::arg(g), 2.0 * kPi), 0.0, 1e-7);
  }
  // The closed form itself: unit DC gain, and, sampled fast (Ts = 1 us, far above the
  // resonance), the ZOH's half-sample lag -omega Ts / 2 plus the continuous plant's
  // -atan(b omega / (1 - a omega^2)) and gain 1 / |1 - a omega^2 + j b omega|.
  EXPECT_NEAR(std::abs(FrequencyResponse(zoh, 0.0, ts)) / paper.dp, 1.0, 1e-12);
  const double fast = 1e-6;
  const Zoh fine = Discretise(paper.a, paper.b, paper.dp, fast);
  for (double w : {2.0 * kPi * 10.0, 2.0 * kPi * 1000.0, 2.0 * kPi * 2000.0}) {
    const std::complex<double> g = FrequencyResponse(fine, w, fast) / paper.dp;
    const std::complex<double> continuous =
        1.0 / std::complex<double>(1.0 - paper.a * w * w, paper.b * w);
    EXPECT_NEAR(std::arg(g), -w * fast / 2.0 + std::arg(continuous), 1e-6) << w;
    EXPECT_NEAR(std::abs(g), std::abs(continuous), 1e-4 * std::abs(continuous)) << w;
  }
}

// Unit step response of a x'' + b x' + x = u from rest, underdamped.
double UnitStep(double a, double b, double t) {
  const double sigma = b / (2.0 * a), wd = std::sqrt(1.0 / a - sigma * sigma);
  return 1.0 - std::exp(-sigma * t) * (std::cos(wd * t) + sigma / wd * std::sin(wd * t));
}

// First t in (lo, hi) where UnitStep crosses `level` upwards, by bisection.
double Crossing(double a, double b, double level, double lo, double hi) {
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (UnitStep(a, b, mid) < level ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

TEST(MetricsFirstPrinciplesTest, StepMetricsMatchTheAnalyticSecondOrderStep) {
  // omega_n = 2 pi 100 rad/s, damping 0.2: overshoot exp(-pi z / sqrt(1 - z^2)) = 52.7 %,
  // 2 % settling about 4 / (z omega_n) = 32 ms. Input 5 V at t = 0, ZOH exact for a step.
  const double zeta = 0.2, wn = 2.0 * kPi * 100.0, dp = 1e-6, volts = 5.0, ts = 1e-5,
               duration = 0.1;
  const double a = 1.0 / (wn * wn), b = 2.0 * zeta / wn, height = dp * volts;
  Scenario s = OpenLoopScenario(LinearPlant(a, b, dp), Step(volts), ts, duration);
  s.reference = Step(height);
  const ScenarioResult r = SimulateScenario(s);
  const std::int64_t n = s.num_samples();
  ASSERT_EQ(r.samples, n);

  // The sampled closed form: x_k = height * UnitStep(k Ts).
  std::int64_t k10 = -1, k90 = -1, last_unsettled = -1;
  double peak = -1.0;
  for (std::int64_t k = 0; k < n; ++k) {
    const double fraction = UnitStep(a, b, static_cast<double>(k) * ts);
    if (k10 < 0 && fraction >= 0.1) k10 = k;
    if (k90 < 0 && fraction >= 0.9) k90 = k;
    if (std::abs(fraction - 1.0) > 0.02) last_unsettled = k;
    peak = std::max(peak, fraction);
    // No sample sits within rounding of a threshold, so the sample indices are exact.
    for (double level : {0.1, 0.9, 0.98, 1.02}) ASSERT_GT(std::abs(fraction - level), 1e-9) << k;
  }
  ASSERT_GT(k10, 0);
  ASSERT_LT(last_unsettled, n - 1);
  EXPECT_NEAR(r.metrics.rise_time, static_cast<double>(k90 - k10) * ts, 1e-12);
  EXPECT_NEAR(r.metrics.settling_time, static_cast<double>(last_unsettled + 1) * ts, 1e-12);
  EXPECT_NEAR(r.metrics.overshoot_percent, 100.0 * (peak - 1.0), 1e-7);
  EXPECT_NEAR(r.metrics.final_error,
              height * (UnitStep(a, b, static_cast<double>(n - 1) * ts) - 1.0), 1e-15);

  // And the continuous-time closed forms, within a sample.
  const double overshoot = 100.0 * std::exp(-kPi * zeta / std::sqrt(1.0 - zeta * zeta));
  EXPECT_NEAR(r.metrics.overshoot_percent, overshoot, 0.01);
  const double t_peak = kPi / (wn * std::sqrt(1.0 - zeta * zeta));
  const double rise = Crossing(a, b, 0.9, 0.0, t_peak) - Crossing(a, b, 0.1, 0.0, t_peak);
  EXPECT_NEAR(r.metrics.rise_time, rise, 1.01 * ts);
  // Settling: the last time |s - 1| = 2 %, after the last envelope-wide excursion.
  double settle = 0.0;
  for (double t = 0.0; t < duration; t += ts / 100.0)
    if (std::abs(UnitStep(a, b, t) - 1.0) > 0.02) settle = t;
  EXPECT_NEAR(r.metrics.settling_time, settle, 1.01 * ts);
  EXPECT_GT(r.metrics.settling_time, 0.02);  // near 4 / (zeta omega_n), far from the run's end
  EXPECT_LT(r.metrics.settling_time, 0.04);
}

}  // namespace
}  // namespace piezotune
