// The input's inter-sample behaviour. Records are made by an oracle written here,
// independently of the core's discretisation: Runge-Kutta 4 at a fine step on the
// continuous model (a*x'' + b*x' + x = dp*v - h, h' = A*v' - B*|v'|*h - C*v'*|h|), with
// the input either continuous between samples (a function generator's sine, v(t) and v'(t)
// in closed form) or held (a DAC: h jumps along dh/dv = A - B*s*h - C*|h|, integrated in v,
// then the linear part with v and h held), and an ADC sensor (noise ahead of a 50 nm
// quantiser) on std::mt19937_64.
//
// The fits are the two records of the issue: a 4 V step at 50 kHz (a DAC's: the input
// really jumps at a sample instant, zoh) and a 9 V, 0.5 Hz sine at 1 kHz, fitted jointly.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "piezotune/identification/grey_box.hpp"
#include "piezotune/identification/record_model.hpp"
#include "piezotune/io/csv.hpp"

namespace piezotune::identification {
namespace {

constexpr double kQuantization = 50e-9;  // [m]
constexpr double kNoise = 20e-9;         // [m]
constexpr int kSeeds = 10;
constexpr double kZ95 = 1.959963984540054;
constexpr int kMinCovered = 50;  // of 60: the "done when"

struct Oracle {
  PlantParameters p;
  // State [x, x', h].
  struct State {
    double x = 0.0, xd = 0.0, h = 0.0;
  };

  State Derivative(const State& s, double v, double v_dot) const {
    return {s.xd, (p.dp * v - s.h - s.x - p.b * s.xd) / p.a,
            p.A * v_dot - p.B * std::abs(v_dot) * s.h - p.C * v_dot * std::abs(s.h)};
  }

  static State Add(const State& s, const State& d, double step) {
    return {s.x + step * d.x, s.xd + step * d.xd, s.h + step * d.h};
  }

  // RK4 over [t, t + dt] with the input v(t), v'(t).
  State Rk4(const State& s, double t, double dt, const std::function<double(double)>& v,
            const std::function<double(double)>& v_dot) const {
    const State k1 = Derivative(s, v(t), v_dot(t));
    const State k2 = Derivative(Add(s, k1, dt / 2), v(t + dt / 2), v_dot(t + dt / 2));
    const State k3 = Derivative(Add(s, k2, dt / 2), v(t + dt / 2), v_dot(t + dt / 2));
    const State k4 = Derivative(Add(s, k3, dt), v(t + dt), v_dot(t + dt));
    return {s.x + dt / 6 * (k1.x + 2 * k2.x + 2 * k3.x + k4.x),
            s.xd + dt / 6 * (k1.xd + 2 * k2.xd + 2 * k3.xd + k4.xd),
            s.h + dt / 6 * (k1.h + 2 * k2.h + 2 * k3.h + k4.h)};
  }

  // Deflections at t_k = k*ts, the plant at rest at v(0) with h = 0 before t_0.
  std::vector<double> Continuous(const std::function<double(double)>& v,
                                 const std::function<double(double)>& v_dot, double ts,
                                 std::size_t n, int substeps) const {
    State s{p.dp * v(0.0), 0.0, 0.0};
    std::vector<double> x(n);
    const double dt = ts / substeps;
    for (std::size_t k = 0; k < n; ++k) {
      x[k] = s.x;
      const double t0 = static_cast<double>(k) * ts;
      for (int j = 0; j < substeps; ++j) s = Rk4(s, t0 + j * dt, dt, v, v_dot);
    }
    return x;
  }

  // The same for the input u_k held over [t_k, t_k+1).
  std::vector<double> Held(const std::vector<double>& u, double ts, int substeps) const {
    State s{p.dp * u.front(), 0.0, 0.0};
    std::vector<double> x(u.size());
    double v_prev = u.front();
    const double dt = ts / substeps;
    auto zero = [](double) { return 0.0; };
    for (std::size_t k = 0; k < u.size(); ++k) {
      x[k] = s.x;
      // The jump: dh/dv = A - B*sign(dv)*h - C*|h| along v_prev -> u_k, RK4 in v.
      const double dv = u[k] - v_prev;
      if (dv != 0.0) {
        const double sign = dv > 0.0 ? 1.0 : -1.0;
        auto slope = [&](double h) { return p.A - p.B * sign * h - p.C * std::abs(h); };
        constexpr int kJumpSteps = 200;
        const double step = dv / kJumpSteps;
        for (int j = 0; j < kJumpSteps; ++j) {
          const double k1 = slope(s.h), k2 = slope(s.h + step / 2 * k1),
                       k3 = slope(s.h + step / 2 * k2), k4 = slope(s.h + step * k3);
          s.h += step / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
        }
      }
      v_prev = u[k];
      const double held = u[k];
      auto v = [held](double) { return held; };
      for (int j = 0; j < substeps; ++j) s = Rk4(s, 0.0, dt, v, zero);
    }
    return x;
  }
};

std::vector<double> Adc(const std::vector<double>& x, std::uint64_t seed) {
  std::mt19937_64 engine(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> y(x.size());
  for (std::size_t k = 0; k < x.size(); ++k)
    y[k] = kQuantization * std::round((x[k] + kNoise * normal(engine)) / kQuantization);
  return y;
}

std::vector<double> Times(double ts, std::size_t n) {
  std::vector<double> t(n);
  for (std::size_t k = 0; k < n; ++k) t[k] = static_cast<double>(k) * ts;
  return t;
}

constexpr double kStepTime = 2e-5, kStepDuration = 0.02, kStepAt = 0.001, kStepHeight = 4.0;
constexpr double kSineTime = 1e-3, kSineDuration = 2.0, kSineAmplitude = 9.0, kSineFrequency = 0.5;

Record StepRecord(const Oracle& oracle, std::uint64_t seed) {
  const auto n = static_cast<std::size_t>(std::llround(kStepDuration / kStepTime));
  const std::vector<double> t = Times(kStepTime, n);
  std::vector<double> u(n);
  for (std::size_t k = 0; k < n; ++k) u[k] = t[k] >= kStepAt - 0.5 * kStepTime ? kStepHeight : 0.0;
  const std::vector<double> y = Adc(oracle.Held(u, kStepTime, 10), seed);
  Record r = RecordFromSamples("step", t, u, y);
  r.intersample = Intersample::kZoh;  // a DAC's step: the input really jumps at a sample instant
  return r;
}

double Sine(double t) {
  return kSineAmplitude * std::sin(2.0 * std::numbers::pi * kSineFrequency * t);
}
double SineRate(double t) {
  const double w = 2.0 * std::numbers::pi * kSineFrequency;
  return kSineAmplitude * w * std::cos(w * t);
}

// The sine as a function generator makes it (continuous between samples), or as a DAC
// plays it (held).
Record SineRecord(const Oracle& oracle, std::uint64_t seed, bool continuous) {
  const auto n = static_cast<std::size_t>(std::llround(kSineDuration / kSineTime));
  const std::vector<double> t = Times(kSineTime, n);
  std::vector<double> u(n);
  for (std::size_t k = 0; k < n; ++k) u[k] = Sine(t[k]);
  const std::vector<double> x = continuous ? oracle.Continuous(Sine, SineRate, kSineTime, n, 100)
                                           : oracle.Held(u, kSineTime, 100);
  return RecordFromSamples("sine", t, u, Adc(x, seed));
}

struct Coverage {
  int covered = 0;
  std::vector<std::vector<double>> z;  // per seed, (estimate - truth) / std_error of a b dp A B C
  int CoveredOf(int parameter) const {
    int c = 0;
    for (const auto& row : z) c += std::abs(row[parameter]) <= kZ95 ? 1 : 0;
    return c;
  }
  double MeanZ(int parameter) const {
    double sum = 0.0;
    for (const auto& row : z) sum += row[parameter];
    return sum / static_cast<double>(z.size());
  }
};

const std::vector<std::string> kNames = {"a", "b", "dp", "A", "B", "C"};

Coverage Fit(bool continuous_sine, Intersample sine_intersample) {
  const Oracle oracle{PlantParameters{}};
  const std::vector<double> truth = {oracle.p.a, oracle.p.b, oracle.p.dp,
                                     oracle.p.A, oracle.p.B, oracle.p.C};
  Coverage out;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    std::vector<Record> records = {StepRecord(oracle, 2 * seed),
                                   SineRecord(oracle, 2 * seed + 1, continuous_sine)};
    records[1].intersample = sine_intersample;
    IdentificationOptions options;
    options.max_delay =
        2;  // the integer delay search is on: it cannot absorb the half-sample shift
    options.threads = 1;
    const IdentificationResult r = Identify(records, {}, options);
    EXPECT_EQ(r.delay, 0) << "seed " << seed;
    std::vector<double> z;
    for (std::size_t i = 0; i < kNames.size(); ++i) {
      for (const ParameterEstimate& e : r.estimates)
        if (e.name == kNames[i]) {
          EXPECT_TRUE(std::isfinite(e.std_error)) << kNames[i];
          z.push_back((e.value - truth[i]) / e.std_error);
        }
    }
    for (double zi : z) out.covered += std::abs(zi) <= kZ95 ? 1 : 0;
    out.z.push_back(z);
  }
  return out;
}

std::string Describe(const Coverage& c) {
  std::string s =
      "covered " + std::to_string(c.covered) + " of 60; per parameter (covered of 10, mean z):";
  for (std::size_t i = 0; i < kNames.size(); ++i)
    s += " " + kNames[i] + " " + std::to_string(c.CoveredOf(static_cast<int>(i))) + " " +
         std::to_string(c.MeanZ(static_cast<int>(i)));
  return s;
}

// The first-order hold against the oracle's continuous sine, noise free: the model's own
// error, which the fits below must not see as bias.
TEST(IntersampleTest, FirstOrderHoldFollowsAContinuousInputWhereTheHoldDoesNot) {
  const Oracle oracle{PlantParameters{}};
  const auto n = static_cast<std::size_t>(std::llround(kSineDuration / kSineTime));
  const std::vector<double> truth = oracle.Continuous(Sine, SineRate, kSineTime, n, 100);
  Record record = RecordFromSamples("sine", Times(kSineTime, n), std::vector<double>(n), truth);
  for (std::size_t k = 0; k < n; ++k) record.u[k] = Sine(record.t[k]);
  auto max_error = [&](Intersample intersample) {
    record.intersample = intersample;
    const std::vector<double> x = SimulateRecord(oracle.p, RecordState{}, record);
    double worst = 0.0;
    for (std::size_t k = 0; k < n; ++k) worst = std::max(worst, std::abs(x[k] - truth[k]));
    return worst;
  };
  const double span = 2.0 * kSineAmplitude * oracle.p.dp;
  const double foh = max_error(Intersample::kFoh), zoh = max_error(Intersample::kZoh);
  EXPECT_LT(foh, 1e-5 * span) << "foh " << foh << " m, zoh " << zoh << " m";
  EXPECT_GT(zoh, 100.0 * foh) << "foh " << foh << " m, zoh " << zoh << " m";
  // The held input lags the continuous one by half a sample: zoh's error is about
  // x'*Ts/2 at the sine's zero crossings.
  const double half_sample =
      0.5 * kSineTime * kSineAmplitude * 2.0 * std::numbers::pi * kSineFrequency * oracle.p.dp;
  EXPECT_GT(zoh, 0.5 * half_sample);
}

// The one-step predictor honours the hold too: on the noise-free continuous sine its
// error is the model's (as free-run), not the hold's half-sample lag.
TEST(IntersampleTest, OneStepPredictorOfTheFirstOrderHoldIsExactOnItsOwnModel) {
  const PlantParameters p;
  const auto n = static_cast<std::size_t>(std::llround(kSineDuration / kSineTime));
  Record record = RecordFromSamples("sine", Times(kSineTime, n), std::vector<double>(n),
                                    std::vector<double>(n));
  for (std::size_t k = 0; k < n; ++k) record.u[k] = Sine(record.t[k]);
  record.intersample = Intersample::kFoh;
  record.y = SimulateRecord(p, RecordState{}, record);
  const std::vector<double> one_step = PredictRecordOneStep(p, RecordState{}, record);
  double worst = 0.0;
  for (std::size_t k = 0; k < n; ++k) worst = std::max(worst, std::abs(one_step[k] - record.y[k]));
  EXPECT_LT(worst, 1e-12);
  record.intersample = Intersample::kZoh;
  const std::vector<double> zoh = PredictRecordOneStep(p, RecordState{}, record);
  double zoh_worst = 0.0;
  for (std::size_t k = 0; k < n; ++k)
    zoh_worst = std::max(zoh_worst, std::abs(zoh[k] - record.y[k]));
  EXPECT_GT(zoh_worst, 1e-9);
}

// Done when: with the sine recorded continuously, fits that say so (zoh for the step, foh
// for the sine) have 95 % intervals covering the truth in >= 50 of 60 cases; fits that
// assume zoh throughout are biased by many standard errors (pinned).
TEST(IntersampleTest, FohFitsOfContinuousInputRecordsCoverTheTruthAndZohFitsAreBiased) {
  const Coverage foh = Fit(true, Intersample::kFoh);
  EXPECT_GE(foh.covered, kMinCovered) << Describe(foh);
  const Coverage zoh = Fit(true, Intersample::kZoh);
  // The half-sample shift of the input biases dp low and A low, B high.
  EXPECT_LE(zoh.covered, 35) << Describe(zoh);
  EXPECT_LE(zoh.CoveredOf(2), 1) << Describe(zoh);
  EXPECT_LT(zoh.MeanZ(2), -5.0) << Describe(zoh);
  EXPECT_LT(zoh.MeanZ(3), -2.5) << Describe(zoh);
  EXPECT_GT(zoh.MeanZ(4), 1.5) << Describe(zoh);
  std::cout << "foh fits: " << Describe(foh) << "\nzoh fits: " << Describe(zoh) << "\n";
}

// Done when: on records whose input is held, zoh fits keep their calibration.
TEST(IntersampleTest, ZohFitsOfHeldInputRecordsCoverTheTruth) {
  const Coverage zoh = Fit(false, Intersample::kZoh);
  EXPECT_GE(zoh.covered, kMinCovered) << Describe(zoh);
  std::cout << "zoh fits of held records: " << Describe(zoh) << "\n";
}

}  // namespace
}  // namespace piezotune::identification
