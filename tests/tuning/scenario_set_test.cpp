#include "piezotune/tuning/scenario_set.hpp"

#include <cmath>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "piezotune/io/input_error.hpp"
#include "small_spec.hpp"

namespace piezotune {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;
using testing_support::PaperModel;
using testing_support::SmallSpec;

RobustnessSpec Box(double percent, int samples, std::vector<std::string> parameters) {
  RobustnessSpec r;
  r.kind = RobustnessKind::kBox;
  r.percent = percent;
  r.samples = samples;
  r.parameters = std::move(parameters);
  return r;
}

TEST(SamplePlantsTest, BoxDrawsStayInTheBoxAroundTheNominalFirst) {
  const ModelFile model = PaperModel();
  const auto plants = SamplePlants(model, "m.json", Box(10.0, 200, {"a", "dp", "B"}), 8.0, 3);
  ASSERT_EQ(plants.size(), 201u);
  const PlantParameters& n = model.parameters;
  EXPECT_EQ(plants[0].a, n.a);
  EXPECT_EQ(plants[0].U, 8.0);  // the spec's saturation, not the model's
  double max_deviation = 0.0;
  for (const PlantParameters& p : plants) {
    for (auto [value, nominal] : {std::pair{p.a, n.a}, std::pair{p.dp, n.dp}, std::pair{p.B, n.B}}) {
      EXPECT_LE(std::abs(value / nominal - 1.0), 0.1 + 1e-15);
      max_deviation = std::max(max_deviation, std::abs(value / nominal - 1.0));
    }
    EXPECT_EQ(p.b, n.b);  // not listed: untouched
    EXPECT_EQ(p.A, n.A);
    EXPECT_EQ(p.C, n.C);
    EXPECT_EQ(p.U, 8.0);
  }
  // 600 uniform draws on [-10%, 10%]: the largest is above 9.5% unless the stream is broken
  // (probability 0.95^600 ~ 1e-13).
  EXPECT_GT(max_deviation, 0.095);
}

TEST(SamplePlantsTest, SameSeedSameDrawsOtherSeedOtherDraws) {
  const ModelFile model = PaperModel();
  const auto box = Box(10.0, 5, {"a", "b", "dp", "A", "B", "C"});
  const auto a = SamplePlants(model, "m.json", box, 10.0, 11);
  const auto b = SamplePlants(model, "m.json", box, 10.0, 11);
  const auto c = SamplePlants(model, "m.json", box, 10.0, 12);
  for (std::size_t i = 1; i < a.size(); ++i) {
    EXPECT_EQ(a[i].a, b[i].a);
    EXPECT_EQ(a[i].C, b[i].C);
    EXPECT_NE(a[i].a, c[i].a);
  }
}

TEST(SamplePlantsTest, CovarianceDrawsHaveTheModelsCovariance) {
  ModelFile model = PaperModel();
  const double sd_dp = 0.2e-6, sd_a = 0.1e-9, correlation = 0.6;
  model.covariance.names = {"dp", "tau1", "a"};  // tau1: not a tuner parameter, ignored
  model.covariance.matrix = {{sd_dp * sd_dp, 0.0, correlation * sd_dp * sd_a},
                             {0.0, 1.0, 0.0},
                             {correlation * sd_dp * sd_a, 0.0, sd_a * sd_a}};
  RobustnessSpec r;
  r.kind = RobustnessKind::kCovariance;
  r.samples = 4000;
  r.scale = 2.0;
  r.include_nominal = false;
  const auto plants = SamplePlants(model, "m.json", r, 10.0, 5);
  ASSERT_EQ(plants.size(), 4000u);
  double s_dp = 0, s_a = 0, s_dp2 = 0, s_a2 = 0, s_cross = 0;
  for (const PlantParameters& p : plants) {
    const double d = p.dp - model.parameters.dp, e = p.a - model.parameters.a;
    s_dp += d; s_a += e; s_dp2 += d * d; s_a2 += e * e; s_cross += d * e;
    EXPECT_EQ(p.B, model.parameters.B);
  }
  const double n = 4000.0;
  const double var_dp = s_dp2 / n - (s_dp / n) * (s_dp / n);
  const double var_a = s_a2 / n - (s_a / n) * (s_a / n);
  const double cov = s_cross / n - (s_dp / n) * (s_a / n);
  // Sampling error of a standard deviation from n normal draws: 1/sqrt(2n) = 1.1%;
  // 5% is 4.5 of those. Of a correlation: (1 - rho^2)/sqrt(n) = 0.01; 0.05 is 5 of those.
  EXPECT_NEAR(std::sqrt(var_dp) / (2.0 * sd_dp), 1.0, 0.05);
  EXPECT_NEAR(std::sqrt(var_a) / (2.0 * sd_a), 1.0, 0.05);
  EXPECT_NEAR(cov / std::sqrt(var_dp * var_a), correlation, 0.05);
}

TEST(SamplePlantsTest, CovarianceDrawsNeedACovariance) {
  RobustnessSpec r;
  r.kind = RobustnessKind::kCovariance;
  r.samples = 3;
  EXPECT_THAT([&] { SamplePlants(PaperModel(), "model.json", r, 10.0, 1); },
              ThrowsMessage<InputError>(AllOf(HasSubstr("model.json"), HasSubstr("/covariance"))));
}

TEST(ScenarioFactoryTest, RobustSetIsPlantsTimesNoiseSeedsWithTheNominalModel) {
  TuningSpec spec = SmallSpec();
  spec.robustness.noise_seeds = 2;
  const ScenarioFactory factory(spec, PaperModel(), "m.json");
  ASSERT_EQ(factory.plants().size(), 4u);  // nominal + 3 draws
  const Signal reference = spec.columns[0].reference;
  const auto scenarios = factory.Robust(reference, spec.variant, GainSet{1, 1, 1, 1, 1});
  ASSERT_EQ(scenarios.size(), 8u);
  std::set<std::uint64_t> seeds;
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    const Scenario& s = scenarios[i];
    EXPECT_EQ(s.plant.a, factory.plants()[i / 2].a);
    EXPECT_EQ(s.model.a, PaperModel().parameters.a);  // the controller knows the nominal
    EXPECT_EQ(s.model.U, spec.saturation);
    EXPECT_EQ(s.sample_time, spec.sample_time);
    EXPECT_EQ(s.measurement.noise_std, spec.measurement.noise_std);
    EXPECT_DOUBLE_EQ(s.duration, DefaultDuration(reference));
    seeds.insert(s.seed);
  }
  EXPECT_EQ(seeds.size(), scenarios.size());
  const auto sweep = factory.Sweep(spec.sweep, true, spec.variant, GainSet{1, 1, 1, 1, 1});
  EXPECT_EQ(sweep.size(), 4u * 4u);
  EXPECT_EQ(factory.Sweep(spec.sweep, false, spec.variant, GainSet{1, 1, 1, 1, 1}).size(), 4u);
}

}  // namespace
}  // namespace piezotune
