// The loop's sensitivity (tuning/sensitivity.hpp): the output disturbance's fundamental
// against the sampled response in closed form, and S and T of a small spec's column, their
// determinism and the max_sensitivity_db check. The closed loop's S and T against an
// independent implementation: tests/independent/sensitivity_test.sh.
#include "piezotune/tuning/sensitivity.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <limits>

#include "piezotune/model/discrete_plant.hpp"
#include "piezotune/sim/simulator.hpp"
#include "small_spec.hpp"

namespace piezotune {
namespace {

using testing_support::PaperModel;
using testing_support::SmallSpec;

constexpr double kPi = 3.14159265358979323846;

// Open loop, input v = V sin(w t) held per sample and a disturbance d = D sin(w t) at the
// same frequency: x does not see d, so the fit of x on the disturbance is the plant's own
// sampled response, X1 / D1 = G(e^{jwTs}) V / D with G(z) = e1' (zI - Phi)^-1 gamma_v.
TEST(SensitivityTest, DisturbanceFitIsTheSampledResponseInOpenLoop) {
  PlantParameters plant;
  plant.A = 1e-15;  // no hysteresis: the linear part alone
  const double ts = 2e-5, v_amp = 2.0, d_amp = 3e-6;
  const PlantUpdate<double> u =
      DiscretePlant<double>(PlantCoefficients<double>::FromParameters(plant), ts).update();
  for (const double f : {37.0, 610.0, 2390.0}) {
    Scenario s = OpenLoopScenario(
        plant,
        ParseSignal("sine:amplitude=" + std::to_string(v_amp) + ",frequency=" + std::to_string(f),
                    "v"),
        ts, 0.2);
    s.output_disturbance = ParseSignal(
        "sine:amplitude=" + std::to_string(d_amp) + ",frequency=" + std::to_string(f), "d");
    const ScenarioResult r = SimulateScenario(s);
    const std::complex<double> z = std::polar(1.0, 2.0 * kPi * f * ts);
    // (zI - Phi)^-1 gamma_v for the 2 x 2 Phi, first row.
    const double p00 = u.phi[0], p01 = u.phi[1], p10 = u.phi[kMaxLinearStates],
                 p11 = u.phi[kMaxLinearStates + 1];
    const std::complex<double> det = (z - p00) * (z - p11) - p01 * p10;
    const std::complex<double> g = ((z - p11) * u.gamma_v[0] + p01 * u.gamma_v[1]) / det;
    const std::complex<double> expected = g * v_amp / d_amp;
    const std::complex<double> fitted =
        std::polar(r.metrics.fundamental_gain, r.metrics.fundamental_phase);
    EXPECT_LT(std::abs(fitted - expected), 1e-6 * std::abs(expected)) << f << " Hz";
  }
}

GainSet SomeGains() {
  GainSet g;
  g.beta = 2.0e3;
  g.alpha = 9e5;
  g.lambda1 = 3.0e3;
  g.lambda2 = 3.0e3;
  g.gamma = 0.3;
  return g;
}

TEST(SensitivityTest, SmallSpecColumnOverItsRobustSet) {
  const TuningSpec spec = SmallSpec();
  const ModelFile model = PaperModel();
  const ScenarioFactory factory(spec, model, "paper");
  const SpecColumn& column = spec.columns[0];
  BatchOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const ColumnSensitivity a =
      ComputeSensitivity(spec, factory, column, SomeGains(), spec.variant, one);
  const ColumnSensitivity b =
      ComputeSensitivity(spec, factory, column, SomeGains(), spec.variant, two);
  ASSERT_EQ(a.curves.size(), 2u);
  const std::vector<double> frequencies = SensitivityFrequencies(spec);
  // No sensitivity_sweep: from the bandwidth sweep's first frequency to 0.8 of Nyquist.
  ASSERT_EQ(frequencies.size(), static_cast<std::size_t>(kSensitivityPoints));
  EXPECT_DOUBLE_EQ(frequencies.front(), 10.0);
  EXPECT_DOUBLE_EQ(frequencies.back(), 2000.0);
  for (std::size_t c = 0; c < 2; ++c) {
    const SensitivityCurve& x = a.curves[c];
    EXPECT_EQ(x.frequency_hz, frequencies);
    EXPECT_EQ(x.runs.size(), factory.plants().size() * factory.delays().size());
    EXPECT_EQ(x.s, b.curves[c].s) << "threads change S";
    EXPECT_EQ(x.diverged, 0u);
    // Disturbance rejection at 10 Hz, none left near the top: |S| grows with frequency.
    for (const auto& run : x.s) EXPECT_LT(std::abs(run.front()), std::abs(run.back()));
    double peak = -std::numeric_limits<double>::infinity();
    for (const auto& run : x.s)
      for (const auto& v : run) peak = std::max(peak, 20.0 * std::log10(std::abs(v)));
    EXPECT_EQ(x.peak_db, peak);
  }
  EXPECT_DOUBLE_EQ(a.curves[1].amplitude, kSmallAmplitudeFraction * a.curves[0].amplitude);
  EXPECT_EQ(a.runs, 2 * frequencies.size() * a.curves[0].runs.size());

  ColumnRequirements bound;
  bound.max_sensitivity_db = a.peak_db() - 0.01;
  std::vector<RequirementCheck> checks = SensitivityChecks(bound, a);
  ASSERT_EQ(checks.size(), 1u);
  EXPECT_FALSE(checks[0].met);
  EXPECT_EQ(checks[0].plants, static_cast<int>(factory.plants().size()));  // plants, not runs
  EXPECT_LT(checks[0].plants_met, checks[0].plants);  // the peak's plant misses it
  EXPECT_EQ(checks[0].worst_plant, a.worst_curve().runs[a.worst_curve().worst]);
  bound.max_sensitivity_db = a.peak_db() + 0.01;
  EXPECT_TRUE(SensitivityChecks(bound, a)[0].met);
  EXPECT_EQ(SensitivityChecks(bound, a)[0].plants_met, checks[0].plants);
  EXPECT_TRUE(SensitivityChecks(ColumnRequirements{}, a).empty());

  const nlohmann::json j = SensitivityToJson(a);
  const nlohmann::json& nominal = j["curves"][0]["nominal"];
  for (std::size_t f = 0; f < frequencies.size(); ++f) {
    const std::complex<double> s = a.curves[0].s.front()[f];
    EXPECT_NEAR(nominal["s_magnitude_db"][f].get<double>(), 20.0 * std::log10(std::abs(s)), 1e-12);
    EXPECT_NEAR(nominal["t_magnitude_db"][f].get<double>(), 20.0 * std::log10(std::abs(1.0 - s)),
                1e-12);
  }
}

}  // namespace
}  // namespace piezotune
