#include "piezotune/tuning/scenario_set.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "piezotune/error.hpp"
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
  r.corners = false;
  return r;
}

TEST(SamplePlantsTest, BoxDrawsStayInTheBoxAroundTheNominalFirst) {
  const ModelFile model = PaperModel();
  const auto plants = SamplePlants(model, "m.json", Box(10.0, 200, {"a", "dp", "B"}), 8.0, 3);
  ASSERT_EQ(plants.size(), 201u);
  const PlantParameters& n = model.parameters;
  EXPECT_EQ(plants[0].parameters.a, n.a);
  EXPECT_EQ(plants[0].parameters.U, 8.0);  // the spec's saturation, not the model's
  EXPECT_EQ(plants[0].label, "nominal");
  double max_deviation = 0.0;
  for (const RobustPlant& plant : plants) {
    const PlantParameters& p = plant.parameters;
    for (auto [value, nominal] :
         {std::pair{p.a, n.a}, std::pair{p.dp, n.dp}, std::pair{p.B, n.B}}) {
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

TEST(SamplePlantsTest, TheBoxCornersAreAllInTheSetAfterTheNominal) {
  const ModelFile model = PaperModel();
  RobustnessSpec r = Box(10.0, 2, {"a", "b", "dp", "A", "B", "C"});
  r.corners = true;
  const auto plants = SamplePlants(model, "m.json", r, 10.0, 3);
  ASSERT_EQ(plants.size(), 1u + 64u + 2u);  // nominal, 2^6 corners, draws
  const PlantParameters& n = model.parameters;
  std::set<std::vector<int>> signs;
  for (std::size_t c = 0; c < 64; ++c) {
    const RobustPlant& p = plants[1 + c];
    EXPECT_THAT(p.label, HasSubstr("corner "));
    const double ratios[] = {p.parameters.a / n.a, p.parameters.b / n.b, p.parameters.dp / n.dp,
                             p.parameters.A / n.A, p.parameters.B / n.B, p.parameters.C / n.C};
    std::vector<int> sign;
    for (int i = 0; i < 6; ++i) {
      const bool up = (c >> i) & 1U;  // bit i: parameter i at +10 %
      EXPECT_NEAR(ratios[i], up ? 1.1 : 0.9, 1e-15) << p.label;
      sign.push_back(up ? 1 : -1);
    }
    signs.insert(sign);
  }
  EXPECT_EQ(signs.size(), 64u);  // every corner once
  EXPECT_EQ(plants[1 + 0b010110].label,
            "corner a -10 %, b +10 %, dp +10 %, A -10 %, B +10 %, C -10 %");
  EXPECT_THAT(plants[65].label, HasSubstr("draw 1"));
}

TEST(SamplePlantsTest, SameSeedSameDrawsOtherSeedOtherDraws) {
  const ModelFile model = PaperModel();
  const auto box = Box(10.0, 5, {"a", "b", "dp", "A", "B", "C"});
  const auto a = SamplePlants(model, "m.json", box, 10.0, 11);
  const auto b = SamplePlants(model, "m.json", box, 10.0, 11);
  const auto c = SamplePlants(model, "m.json", box, 10.0, 12);
  for (std::size_t i = 1; i < a.size(); ++i) {
    EXPECT_EQ(a[i].parameters.a, b[i].parameters.a);
    EXPECT_EQ(a[i].parameters.C, b[i].parameters.C);
    EXPECT_NE(a[i].parameters.a, c[i].parameters.a);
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
  for (const RobustPlant& plant : plants) {
    const PlantParameters& p = plant.parameters;
    const double d = p.dp - model.parameters.dp, e = p.a - model.parameters.a;
    s_dp += d;
    s_a += e;
    s_dp2 += d * d;
    s_a2 += e * e;
    s_cross += d * e;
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
    EXPECT_EQ(s.plant.a, factory.plants()[i / 2].parameters.a);
    EXPECT_EQ(s.model.a, PaperModel().parameters.a);  // the controller knows the nominal
    EXPECT_EQ(s.model.U, spec.saturation);
    EXPECT_EQ(s.sample_time, spec.sample_time);
    EXPECT_EQ(s.measurement.noise_std, spec.measurement.noise_std);
    EXPECT_DOUBLE_EQ(s.run_length(), DefaultDuration(reference));
    seeds.insert(s.seed);
  }
  EXPECT_EQ(seeds.size(), scenarios.size());
  const auto sweep = factory.Sweep(spec.sweep, true, spec.variant, GainSet{1, 1, 1, 1, 1});
  EXPECT_EQ(sweep.size(), 4u * 4u);
  EXPECT_EQ(factory.Sweep(spec.sweep, false, spec.variant, GainSet{1, 1, 1, 1, 1}).size(), 4u);
}

TEST(ScenarioFactoryTest, EveryListedDelayIsInTheRobustSet) {
  TuningSpec spec = SmallSpec();
  spec.delays = {0, 1, 3};
  const ScenarioFactory factory(spec, PaperModel(), "m.json");
  const auto scenarios =
      factory.Robust(spec.columns[0].reference, spec.variant, GainSet{1, 1, 1, 1, 1});
  ASSERT_EQ(scenarios.size(), 4u * 3u);  // plants x delays
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    EXPECT_EQ(scenarios[i].measurement.delay, spec.delays[i % 3]);
    EXPECT_EQ(scenarios[i].plant.a, factory.plants()[i / 3].parameters.a);
  }
  // A run's seed depends on its plant and delay, not on which other plants are asked for.
  const auto one =
      factory.Robust(spec.columns[0].reference, spec.variant, GainSet{1, 1, 1, 1, 1}, {2});
  ASSERT_EQ(one.size(), 3u);
  for (std::size_t d = 0; d < 3; ++d) EXPECT_EQ(one[d].seed, scenarios[2 * 3 + d].seed);
}

}  // namespace
}  // namespace piezotune
