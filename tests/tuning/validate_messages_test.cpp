// One rule, one place: every rule of a Validate() names its field and states its bound
// from the bound's own constant, and a reader reports it at the field's place in the file.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "piezotune/error.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/batch.hpp"
#include "piezotune/sim/parallel.hpp"
#include "piezotune/sim/scenario.hpp"
#include "piezotune/tuning/tuner.hpp"
#include "small_spec.hpp"

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using testing_support::SmallSpec;
using testing_support::SmallSpecJson;

struct Rule {
  const char* what;
  std::function<void()> validate;  // throws for the rule
  std::string field;               // InputError::field()
  std::string bound;               // in the message, from the constant
};

void ExpectRule(const Rule& rule) {
  try {
    rule.validate();
    ADD_FAILURE() << rule.what << ": no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), rule.field) << rule.what << ": " << e.what();
    EXPECT_THAT(e.what(), HasSubstr(rule.field + " = ")) << rule.what;
    EXPECT_THAT(e.condition(), HasSubstr(rule.bound)) << rule.what << ": " << e.what();
  }
}

// A spec changed by `edit`, validated.
std::function<void()> Spec(std::function<void(TuningSpec&)> edit) {
  return [edit] {
    TuningSpec spec = SmallSpec();
    edit(spec);
    spec.Validate();
  };
}

std::string N(double bound) { return FormatLimit(bound); }

// A default T changed by `edit`.
template <class T, class F>
T With(F edit) {
  T value;
  edit(value);
  return value;
}

TEST(ValidateMessagesTest, EveryTuningSpecRuleNamesItsFieldAndBound) {
  const std::vector<Rule> rules = {
      {"Ts", Spec([](TuningSpec& s) { s.sample_time = 0; }), "TuningSpec::sample_time",
       "sample_time > 0"},
      {"delay", Spec([](TuningSpec& s) { s.delays = {kMaxMeasurementDelay + 1}; }),
       "TuningSpec::delays[0]", N(kMaxMeasurementDelay)},
      {"delay twice", Spec([](TuningSpec& s) {
         s.delays = {1, 1};
       }),
       "TuningSpec::delays[1]", "once"},
      {"no delay", Spec([](TuningSpec& s) { s.delays.clear(); }), "TuningSpec::delays",
       "at least one"},
      {"quantization", Spec([](TuningSpec& s) { s.measurement.quantization = -1; }),
       "TuningSpec::measurement.quantization", "quantization >= 0"},
      {"measured delay",
       Spec([](TuningSpec& s) { s.measurement.delay = kMaxMeasurementDelay + 1; }),
       "TuningSpec::measurement.delay", N(kMaxMeasurementDelay)},
      {"substeps", Spec([](TuningSpec& s) { s.variant.substeps = kMaxSubsteps + 1; }),
       "TuningSpec::variant.substeps", N(kMaxSubsteps)},
      {"spec-wide harmonics", Spec([](TuningSpec& s) { s.variant.harmonics = 1; }),
       "TuningSpec::variant.harmonics", "harmonics = 0"},
      {"candidates", Spec([](TuningSpec& s) { s.search_variants = true; }),
       "TuningSpec::search_variants", "variant_candidates"},
      {"no column", Spec([](TuningSpec& s) { s.columns.clear(); }), "TuningSpec::columns",
       "at least one column"},
      {"empty name", Spec([](TuningSpec& s) { s.columns[0].name = ""; }),
       "TuningSpec::columns[0].name", "non-empty"},
      {"same name", Spec([](TuningSpec& s) { s.columns[1].name = s.columns[0].name; }),
       "TuningSpec::columns[1].name", "no other"},
      {"sweep column", Spec([](TuningSpec& s) { s.columns[0].reference = s.sweep; }),
       "TuningSpec::columns[0].reference", "sine, step"},
      {"sine at Nyquist",
       Spec([](TuningSpec& s) { s.columns[0].reference.frequency = 0.5 / s.sample_time; }),
       "TuningSpec::columns[0].reference", "frequencies < 2500 Hz, the Nyquist frequency"},
      {"chirp above Nyquist", Spec([](TuningSpec& s) {
         s.columns[0].reference =
             ParseSignal("chirp:amplitude=5e-05,from=1,to=3000,duration=1", "t");
       }),
       "TuningSpec::columns[0].reference", "Nyquist"},
      {"sweep above Nyquist", Spec([](TuningSpec& s) { s.sweep.to = 3000; }), "TuningSpec::sweep",
       "Nyquist"},
      {"error target", Spec([](TuningSpec& s) { s.columns[0].requirements.max_error_percent = 0; }),
       "TuningSpec::columns[0].requirements.max_error_percent", "max_error_percent > 0"},
      {"peaking",
       Spec([](TuningSpec& s) { s.columns[0].requirements.max_peaking_db = 2 * kMaxPeakingDb; }),
       "TuningSpec::columns[0].requirements.max_peaking_db", N(kMaxPeakingDb)},
      {"step harmonics", Spec([](TuningSpec& s) {
         s.columns[1].variant = With<Variant>([](Variant& v) { v.harmonics = 1; });
       }),
       "TuningSpec::columns[1].variant.harmonics", "without a period"},
      {"column variant", Spec([](TuningSpec& s) {
         s.columns[1].variant = With<Variant>([](Variant& v) { v.substeps = 0; });
       }),
       "TuningSpec::columns[1].variant.substeps", "1 <= substeps"},
      {"bandwidth weight",
       Spec([](TuningSpec& s) { s.columns[0].objective.weights.bandwidth = 1; }),
       "TuningSpec::columns[0].requirements.min_bandwidth", "bandwidth"},
      {"weight", Spec([](TuningSpec& s) { s.objective.weights.error = -1; }),
       "TuningSpec::objective.weights.error", "error >= 0"},
      {"no weight", Spec([](TuningSpec& s) { s.objective.weights.error = 0; }),
       "TuningSpec::objective.weights", "at least one"},
      {"percent", Spec([](TuningSpec& s) { s.robustness.percent = kMaxBoxPercent + 1; }),
       "TuningSpec::robustness.percent", N(kMaxBoxPercent)},
      {"parameter", Spec([](TuningSpec& s) { s.robustness.parameters = {"x"}; }),
       "TuningSpec::robustness.parameters[0]", "one of a, b"},
      {"samples", Spec([](TuningSpec& s) { s.robustness.samples = kMaxSamples + 1; }),
       "TuningSpec::robustness.samples", N(kMaxSamples)},
      {"draws", Spec([](TuningSpec& s) { s.robustness.samples = 0; }),
       "TuningSpec::robustness.samples", "1 <= samples"},
      {"scale", Spec([](TuningSpec& s) { s.robustness.scale = 2 * kMaxCovarianceScale; }),
       "TuningSpec::robustness.scale", N(kMaxCovarianceScale)},
      {"noise seeds", Spec([](TuningSpec& s) { s.robustness.noise_seeds = kMaxNoiseSeeds + 1; }),
       "TuningSpec::robustness.noise_seeds", N(kMaxNoiseSeeds)},
      {"nominal", Spec([](TuningSpec& s) {
         s.robustness.kind = RobustnessKind::kNominal;
         s.robustness.include_nominal = false;
       }),
       "TuningSpec::robustness.include_nominal", "include_nominal = true"},
      {"evaluations",
       Spec([](TuningSpec& s) { s.algorithm.global_evaluations = kMaxEvaluations + 1; }),
       "TuningSpec::algorithm.global_evaluations", N(kMaxEvaluations)},
      {"local evaluations", Spec([](TuningSpec& s) { s.algorithm.local_evaluations = -1; }),
       "TuningSpec::algorithm.local_evaluations", N(kMaxEvaluations)},
      {"population", Spec([](TuningSpec& s) { s.algorithm.population = kMaxEvaluations + 1; }),
       "TuningSpec::algorithm.population", N(kMaxEvaluations)},
      {"starts", Spec([](TuningSpec& s) { s.algorithm.starts = kMaxStarts + 1; }),
       "TuningSpec::algorithm.starts", N(kMaxStarts)},
      {"local step", Spec([](TuningSpec& s) { s.algorithm.local_step = 2 * kMaxLocalStep; }),
       "TuningSpec::algorithm.local_step", N(kMaxLocalStep)},
      {"xtol", Spec([](TuningSpec& s) { s.algorithm.xtol = 2 * kMaxXtol; }),
       "TuningSpec::algorithm.xtol", N(kMaxXtol)},
      {"no stage", Spec([](TuningSpec& s) {
         s.algorithm.global_evaluations = s.algorithm.local_evaluations = 0;
       }),
       "TuningSpec::algorithm", "a global or a local stage"},
      {"rounds", Spec([](TuningSpec& s) { s.analysis.rounds = kMaxAnalysisRounds + 1; }),
       "TuningSpec::analysis.rounds", N(kMaxAnalysisRounds)},
      {"initial plants", Spec([](TuningSpec& s) { s.analysis.initial_plants = kMaxSamples + 1; }),
       "TuningSpec::analysis.initial_plants", N(kMaxSamples)},
      {"significance", Spec([](TuningSpec& s) { s.analysis.significance = 2 * kMaxSignificance; }),
       "TuningSpec::analysis.significance", N(kMaxSignificance)},
      {"box evaluations",
       Spec([](TuningSpec& s) { s.analysis.search_evaluations = kMaxEvaluations + 1; }),
       "TuningSpec::analysis.search_evaluations", N(kMaxEvaluations)},
      {"gain bound", Spec([](TuningSpec& s) {
         s.bounds.alpha = {10, 1};
       }),
       "TuningSpec::bounds.alpha", "lower <= upper = 1"},
      {"phase bound", Spec([](TuningSpec& s) {
         s.bounds.harmonic_phase = Range{-20, 0};
       }),
       "TuningSpec::bounds.harmonic_phase", N(kMaxHarmonicPhase)},
      {"start", Spec([](TuningSpec& s) { s.start = StartPoint::kBaseline; }), "TuningSpec::start",
       "baseline"},
      {"sweep", Spec([](TuningSpec& s) { s.sweep = s.step_test; }), "TuningSpec::sweep", "sweep:"},
      {"step test", Spec([](TuningSpec& s) { s.step_test = s.sweep; }), "TuningSpec::step_test",
       "step:"},
      {"saturation", Spec([](TuningSpec& s) { s.saturation = VoltageRange(1, -1); }),
       "TuningSpec::saturation", "min < max"},
      {"u range", Spec([](TuningSpec& s) { s.u_range = VoltageRange(0.0); }), "TuningSpec::u_range",
       "max_abs_u > 0"},
      {"candidate", Spec([](TuningSpec& s) {
         s.variant_candidates = {With<Variant>([](Variant& v) { v.substeps = 0; })};
       }),
       "TuningSpec::variant_candidates[0].substeps", "1 <= substeps"},
      {"candidate harmonics", Spec([](TuningSpec& s) {
         s.variant_candidates = {With<Variant>([](Variant& v) { v.harmonics = 1; })};
       }),
       "TuningSpec::variant_candidates[0].harmonics", "harmonics = 0"},
      {"settling", Spec([](TuningSpec& s) { s.columns[1].requirements.settling_time = -1; }),
       "TuningSpec::columns[1].requirements.settling_time", "settling_time > 0"},
      {"overshoot",
       Spec([](TuningSpec& s) { s.columns[1].requirements.max_overshoot_percent = -1; }),
       "TuningSpec::columns[1].requirements.max_overshoot_percent", "max_overshoot_percent >= 0"},
      {"bandwidth", Spec([](TuningSpec& s) { s.columns[1].requirements.min_bandwidth = 0; }),
       "TuningSpec::columns[1].requirements.min_bandwidth", "min_bandwidth > 0"},
      {"velocity estimate", Spec([](TuningSpec& s) {
         s.columns[0].requirements.max_velocity_estimate_error_percent = 0;
       }),
       "TuningSpec::columns[0].requirements.max_velocity_estimate_error_percent",
       "max_velocity_estimate_error_percent > 0"},
      {"column weight",
       Spec([](TuningSpec& s) { s.columns[1].objective.weights.settling_time = -1; }),
       "TuningSpec::columns[1].objective.weights.settling_time", "settling_time >= 0"},
      {"beta bound", Spec([](TuningSpec& s) {
         s.bounds.beta = {0, 1};
       }),
       "TuningSpec::bounds.beta", "0 < lower"},
      {"lambda1 bound", Spec([](TuningSpec& s) {
         s.bounds.lambda1 = {2, 1};
       }),
       "TuningSpec::bounds.lambda1", "lower <= upper = 1"},
      {"lambda2 bound", Spec([](TuningSpec& s) {
         s.bounds.lambda2 = {-1, 1};
       }),
       "TuningSpec::bounds.lambda2", "0 < lower"},
      {"gamma bound", Spec([](TuningSpec& s) {
         s.bounds.gamma = {1, 0.5};
       }),
       "TuningSpec::bounds.gamma", "lower <= upper = 0.5"},
      {"theta bound", Spec([](TuningSpec& s) {
         s.bounds.theta_max = Range{0, 1};
       }),
       "TuningSpec::bounds.theta_max", "0 < lower"},
      {"harmonic gain bound", Spec([](TuningSpec& s) {
         s.bounds.harmonic_gain = Range{1, 0.1};
       }),
       "TuningSpec::bounds.harmonic_gain", "lower <= upper = 0.1"},
  };
  for (const Rule& rule : rules) ExpectRule(rule);
}

TEST(ValidateMessagesTest, TheCoreStructsNameTheirFieldsAndBounds) {
  GainSet gains{1, 1, 1, 1, 1};
  const std::vector<Rule> rules = {
      {"batch threads",
       [] { With<BatchOptions>([](BatchOptions& o) { o.threads = kMaxThreads + 1; }).Validate(); },
       "BatchOptions::threads", N(kMaxThreads)},
      {"tune threads", [] { With<TuneOptions>([](TuneOptions& o) { o.threads = -1; }).Validate(); },
       "TuneOptions::threads", N(kMaxThreads)},
      {"beta",
       [=]() mutable {
         gains.beta = 0;
         gains.Validate();
       },
       "GainSet::beta", "beta > 0"},
      {"phases",
       [=]() mutable {
         gains.harmonic_phase.assign(kMaxHarmonics + 1, 0.0);
         gains.Validate();
       },
       "GainSet::harmonic_phase", std::to_string(kMaxHarmonics)},
      {"phase",
       [=]() mutable {
         gains.harmonic_phase = {2 * kMaxHarmonicPhase};
         gains.Validate();
       },
       "GainSet::harmonic_phase[0]", N(kMaxHarmonicPhase)},
      {"harmonics",
       [] { With<Variant>([](Variant& v) { v.harmonics = kMaxHarmonics + 1; }).Validate(); },
       "Variant::harmonics", N(kMaxHarmonics)},
      {"compensated delay",
       [] {
         With<Variant>([](Variant& v) {
           v.compensated_delay = kMaxMeasurementDelay + 1;
         }).Validate();
       },
       "Variant::compensated_delay", N(kMaxMeasurementDelay)},
      {"sensor delay",
       [] { With<MeasurementModel>([](MeasurementModel& m) { m.delay = -1; }).Validate(); },
       "MeasurementModel::delay", N(kMaxMeasurementDelay)},
      {"noise",
       [] { With<MeasurementModel>([](MeasurementModel& m) { m.noise_std = -1; }).Validate(); },
       "MeasurementModel::noise_std", "noise_std >= 0"},
      {"B",
       [] { With<PlantParameters>([](PlantParameters& p) { p.B = 0.01, p.C = 0.02; }).Validate(); },
       "PlantParameters::B", "B > |C| = 0.02"},
      {"creep",
       [] {
         PlantParameters p;
         p.creep.resize(kMaxCreepElements + 1);
         p.Validate();
       },
       "PlantParameters::creep", std::to_string(kMaxCreepElements)},
      {"points", [] { ParseSignal("sweep:from=1,to=10,points=10001,amplitude=1", "sweep"); },
       "sweep.points", N(kMaxSignalPoints)},
      {"frequency", [] { ParseSignal("sine:amplitude=1,frequency=0", "reference"); },
       "reference.frequency", "frequency > 0"},
      {"alpha",
       [=]() mutable {
         gains.alpha = -1;
         gains.Validate();
       },
       "GainSet::alpha", "alpha > 0"},
      {"lambda1",
       [=]() mutable {
         gains.lambda1 = 0;
         gains.Validate();
       },
       "GainSet::lambda1", "lambda1 > 0"},
      {"lambda2",
       [=]() mutable {
         gains.lambda2 = 0;
         gains.Validate();
       },
       "GainSet::lambda2", "lambda2 > 0"},
      {"gamma",
       [=]() mutable {
         gains.gamma = -1;
         gains.Validate();
       },
       "GainSet::gamma", "gamma >= 0"},
      {"theta_max",
       [=]() mutable {
         gains.theta_max = 0;
         gains.Validate();
       },
       "GainSet::theta_max", "theta_max > 0"},
      {"harmonic gain",
       [=]() mutable {
         gains.harmonic_gain = -1;
         gains.Validate();
       },
       "GainSet::harmonic_gain", "harmonic_gain >= 0"},
      {"substeps",
       [] { With<Variant>([](Variant& v) { v.substeps = kMaxSubsteps + 1; }).Validate(); },
       "Variant::substeps", N(kMaxSubsteps)},
      {"quantization",
       [] { With<MeasurementModel>([](MeasurementModel& m) { m.quantization = -1; }).Validate(); },
       "MeasurementModel::quantization", "quantization >= 0"},
      {"a", [] { With<PlantParameters>([](PlantParameters& p) { p.a = 0; }).Validate(); },
       "PlantParameters::a", "a > 0"},
      {"b", [] { With<PlantParameters>([](PlantParameters& p) { p.b = -1; }).Validate(); },
       "PlantParameters::b", "b > 0"},
      {"dp", [] { With<PlantParameters>([](PlantParameters& p) { p.dp = 0; }).Validate(); },
       "PlantParameters::dp", "dp > 0"},
      {"A", [] { With<PlantParameters>([](PlantParameters& p) { p.A = 0; }).Validate(); },
       "PlantParameters::A", "A > 0"},
      {"U",
       [] {
         With<PlantParameters>([](PlantParameters& p) { p.U = VoltageRange(-1.0); }).Validate();
       },
       "PlantParameters::U", "U > 0"},
      {"creep tau",
       [] {
         With<PlantParameters>([](PlantParameters& p) { p.creep = {{0.0, 1e-7}}; }).Validate();
       },
       "PlantParameters::creep[0].tau", "tau > 0"},
      {"scenario Ts",
       [] {
         With<Scenario>([](Scenario& s) {
           s.gains = {1, 1, 1, 1, 1};
           s.sample_time = 0;
         }).Validate();
       },
       "Scenario::sample_time", "sample_time > 0"},
      {"scenario phases",
       [] {
         With<Scenario>([](Scenario& s) {
           s.gains = {1, 1, 1, 1, 1};
           s.variant.harmonics = 1;
           s.reference = ParseSignal("sine:amplitude=1e-6,frequency=10", "reference");
         }).Validate();
       },
       "Scenario::gains.harmonic_phase", "one phase per harmonic"},
  };
  for (const Rule& rule : rules) ExpectRule(rule);
}

// The reader checks the shape and leaves the rule to Validate(), reporting it at the
// field's JSON path with the rule's own words.
TEST(ValidateMessagesTest, SpecFileReportsARuleAtItsJsonPath) {
  struct Case {
    std::function<void(nlohmann::json&)> edit;
    std::string message;
  };
  const std::vector<Case> cases = {
      {[](nlohmann::json& j) { j["analysis"]["rounds"] = 101; },
       "small_spec.json: /analysis/rounds: expected 0 <= rounds <= 100, got 101"},
      {[](nlohmann::json& j) { j["measurement"]["delay"] = 65; },
       "small_spec.json: /measurement/delay: expected 0 <= delay <= 64 [samples], got 65"},
      {[](nlohmann::json& j) { j["references"][1]["name"] = "30Hz"; },
       "small_spec.json: /references/1/name: expected a name no other reference has, got '30Hz'"},
      {[](nlohmann::json& j) { j["references"][0]["requirements"]["max_error_percent"] = -1; },
       "small_spec.json: /references/0/requirements/max_error_percent: expected max_error_percent "
       "> 0 (finite), "
       "got -1"},
      {[](nlohmann::json& j) {
         j["references"][1]["variant"] = {{"harmonics", 2}};
       },
       "small_spec.json: /references/1/variant/harmonics: expected harmonics = 0 for a reference "
       "without a period"},
      {[](nlohmann::json& j) { j["variant"]["substeps"] = 2; },
       "small_spec.json: /variant/substeps: expected substeps = 1 with the implicit "
       "discretization"},
      {[](nlohmann::json& j) { j["algorithm"]["starts"] = 0; },
       "small_spec.json: /algorithm/starts: expected 1 <= starts <= 256, got 0"},
      {[](nlohmann::json& j) {
         j["bounds"]["beta"] = {5, 1};
       },
       "small_spec.json: /bounds/beta: expected 0 < lower <= upper = 1, got 5"},
  };
  for (const Case& c : cases) {
    nlohmann::json doc = SmallSpecJson();
    c.edit(doc);
    try {
      SpecFromJson(doc, "small_spec.json");
      ADD_FAILURE() << c.message << ": no InputError";
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr(c.message));
      EXPECT_EQ(e.file(), "small_spec.json");
    }
  }
}

}  // namespace
}  // namespace piezotune
