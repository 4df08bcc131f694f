#include "piezotune/tuning/spec_file.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "../test_support.hpp"
#include "piezotune/error.hpp"
#include "small_spec.hpp"

namespace piezotune {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::StartsWith;
using testing_support::DataFile;
using testing_support::SmallSpecJson;
using testing_support::TempDir;

TEST(SpecFileTest, ReadsThePaperExperimentalSetting) {
  const TuningSpec spec = ReadSpecFile(DataFile("paper_spec.json"));
  EXPECT_DOUBLE_EQ(spec.sample_time, 2e-4);
  EXPECT_EQ(spec.saturation, VoltageRange(-10.0, 10.0));
  EXPECT_EQ(spec.u_range, VoltageRange(-10.0, 10.0));
  EXPECT_DOUBLE_EQ(spec.measurement.quantization, 50e-9);
  EXPECT_DOUBLE_EQ(spec.measurement.noise_std, 20e-9);
  ASSERT_EQ(spec.columns.size(), 4u);
  const double frequencies[] = {1.0, 10.0, 30.0};
  const double targets[] = {1.0, 2.0, 3.0};
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(spec.columns[i].reference.kind, SignalKind::kSine);
    EXPECT_DOUBLE_EQ(spec.columns[i].reference.amplitude, 50e-6);
    EXPECT_DOUBLE_EQ(spec.columns[i].reference.frequency, frequencies[i]);
    EXPECT_DOUBLE_EQ(*spec.columns[i].requirements.max_error_percent, targets[i]);
  }
  const SpecColumn& step = spec.columns[3];
  EXPECT_EQ(step.reference.kind, SignalKind::kStep);
  EXPECT_DOUBLE_EQ(step.reference.height, 50e-6);
  EXPECT_DOUBLE_EQ(*step.requirements.settling_time, 7.5e-3);
  EXPECT_DOUBLE_EQ(*step.requirements.min_bandwidth, 72.0);
  EXPECT_EQ(spec.robustness.kind, RobustnessKind::kBox);
  EXPECT_DOUBLE_EQ(spec.robustness.percent, 10.0);
  EXPECT_GE(spec.robustness.samples, 16);
  EXPECT_EQ(spec.robustness.parameters, (std::vector<std::string>{"a", "b", "dp", "A", "B", "C"}));
  EXPECT_TRUE(spec.robustness.corners);
  EXPECT_EQ(spec.delays, (std::vector<int>{0, 1}));
  EXPECT_EQ(spec.infeasible, InfeasiblePolicy::kExclude);
  EXPECT_EQ(spec.variant.delay_compensation, DelayCompensation::kAligned);
  EXPECT_DOUBLE_EQ(*step.requirements.max_overshoot_percent, 5.0);
  ASSERT_TRUE(step.variant.has_value());  // the step column's own variant, patched over the spec's
  EXPECT_EQ(step.variant->nominal_term, NominalTerm::kNone);
  EXPECT_EQ(step.variant->control_law, spec.variant.control_law);
  EXPECT_EQ(step.variant->delay_compensation, spec.variant.delay_compensation);
  // The sine columns' own variant: the spec's, with the internal model of the period.
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(spec.columns[i].variant.has_value()) << i;
    EXPECT_EQ(spec.columns[i].variant->harmonics, 3) << i;
    EXPECT_EQ(spec.columns[i].variant->nominal_term, spec.variant.nominal_term) << i;
    EXPECT_EQ(spec.columns[i].variant->compensated_delay, spec.variant.compensated_delay) << i;
  }
  EXPECT_EQ(step.variant->harmonics, 0);
  ASSERT_TRUE(spec.baseline.has_value());
  EXPECT_TRUE(std::filesystem::exists(spec.baseline->file)) << spec.baseline->file;
}

TEST(SpecFileTest, ASingleDelayAndTheDefaultsRead) {
  nlohmann::json doc = SmallSpecJson();
  doc["measurement"]["delay"] = 2;
  const TuningSpec spec = SpecFromJson(doc, "one.json");
  EXPECT_EQ(spec.delays, (std::vector<int>{2}));
  EXPECT_EQ(spec.measurement.delay, 2);
  EXPECT_EQ(spec.infeasible, InfeasiblePolicy::kError);  // never exclude silently
  doc["measurement"].erase("delay");
  EXPECT_EQ(SpecFromJson(doc, "none.json").delays, (std::vector<int>{0}));
}

TEST(SpecFileTest, ReadsThePaperSimulationSetting) {
  const TuningSpec spec = ReadSpecFile(DataFile("paper_spec_simulation.json"));
  EXPECT_DOUBLE_EQ(spec.sample_time, 1e-5);
  EXPECT_DOUBLE_EQ(spec.measurement.quantization, 0.0);
  EXPECT_DOUBLE_EQ(spec.measurement.noise_std, 0.0);
  EXPECT_EQ(spec.robustness.kind, RobustnessKind::kNominal);
  EXPECT_EQ(spec.variant.control_law, ControlLawForm::kPaper);
  EXPECT_EQ(spec.variant.nominal_term, NominalTerm::kNone);
  EXPECT_FALSE(spec.variant.hysteresis_feedforward);
  ASSERT_EQ(spec.columns.size(), 3u);
  for (const SpecColumn& c : spec.columns) EXPECT_DOUBLE_EQ(*c.requirements.max_error_percent, 0.5);
}

TEST(SpecFileTest, JsonRoundTripIsExact) {
  const TuningSpec spec = ReadSpecFile(DataFile("paper_spec.json"));
  const nlohmann::json once = SpecToJson(spec);
  const TuningSpec again = SpecFromJson(once, "again.json", DataFile(""));
  EXPECT_EQ(SpecToJson(again), once);
}

TEST(SpecFileTest, WriteThenReadGivesTheSameSpec) {
  const TempDir dir;
  const TuningSpec spec = SpecFromJson(SmallSpecJson(), "small.json");
  WriteSpecFile(dir / "spec.json", spec);
  EXPECT_EQ(SpecToJson(ReadSpecFile(dir / "spec.json")), SpecToJson(spec));
}

TEST(SpecFileTest, VariantCandidatesOverrideTheBaseVariant) {
  nlohmann::json doc = SmallSpecJson();
  doc["variant_candidates"] = {nlohmann::json::object(), {{"nominal_term", "reference"}}};
  doc["search_variants"] = true;
  const TuningSpec spec = SpecFromJson(doc, "v.json");
  ASSERT_EQ(spec.variants_to_search().size(), 2u);
  EXPECT_EQ(spec.variants_to_search()[0].nominal_term, NominalTerm::kNone);
  EXPECT_EQ(spec.variants_to_search()[1].nominal_term, NominalTerm::kReference);
  // Fields not overridden keep the base variant's values.
  EXPECT_EQ(spec.variants_to_search()[1].control_law, ControlLawForm::kLyapunov);
}

TEST(SpecFileTest, TheImplicitObserverDefaultsToOneSubStepAndRoundTrips) {
  // Found by the spec fuzzer: without "substeps", implicit took the euler default of 20,
  // which the writer then wrote out and the reader refused.
  nlohmann::json doc = SmallSpecJson();
  doc["variant"].erase("substeps");
  const TuningSpec spec = SpecFromJson(doc, "v.json");
  EXPECT_EQ(spec.variant.discretization, ObserverDiscretization::kImplicit);
  EXPECT_EQ(spec.variant.substeps, 1);
  EXPECT_EQ(SpecFromJson(SpecToJson(spec), "again.json").variant.substeps, 1);
  doc["variant"]["discretization"] = "euler";
  EXPECT_EQ(SpecFromJson(doc, "v.json").variant.substeps, Variant{}.substeps);
}

// A spec without "variant" and "algorithm" tunes data/paper_spec.json's, and its step
// columns without a variant run paper_spec's step column's; each default is said once.
TEST(SpecFileTest, WithoutVariantOrAlgorithmTheDefaultsArePaperSpecsAndAreSaid) {
  const TuningSpec paper = ReadSpecFile(DataFile("paper_spec.json"));
  EXPECT_TRUE(paper.defaults_applied.empty());
  nlohmann::json doc = SmallSpecJson();
  doc.erase("variant");
  doc.erase("algorithm");
  doc["references"].push_back({{"name", "own"},
                               {"reference", "step:height=5e-05,duration=0.05"},
                               {"variant", {{"observer_model", "model_based"}}}});
  const TuningSpec spec = SpecFromJson(doc, "defaults.json");
  EXPECT_EQ(VariantToJson(spec.variant), VariantToJson(paper.variant));
  EXPECT_EQ(VariantToJson(kDefaultTunedVariant), VariantToJson(paper.variant));
  EXPECT_FALSE(spec.columns[0].variant.has_value());  // the sine column: the spec-wide one
  ASSERT_TRUE(spec.columns[1].variant.has_value());
  EXPECT_EQ(VariantToJson(*spec.columns[1].variant), VariantToJson(*paper.column("step").variant));
  // A step column's own variant is patched over the default tuned variant.
  Variant own = kDefaultTunedVariant;
  own.observer_model = ObserverModel::kModelBased;
  EXPECT_EQ(VariantToJson(*spec.columns[2].variant), VariantToJson(own));
  EXPECT_EQ(SpecToJson(spec).at("algorithm"), SpecToJson(paper).at("algorithm"));
  ASSERT_EQ(spec.defaults_applied.size(), 3u);
  EXPECT_THAT(spec.defaults_applied[0], StartsWith("variant: not in the spec; "));
  EXPECT_THAT(spec.defaults_applied[1],
              StartsWith("references[1].variant (step column step): not in the spec; "));
  EXPECT_THAT(spec.defaults_applied[2], StartsWith("algorithm: not in the spec; "));
  // A spec that gives a variant keeps its step columns on it: nothing is defaulted.
  const TuningSpec given = SpecFromJson(SmallSpecJson(), "given.json");
  EXPECT_TRUE(given.defaults_applied.empty());
  EXPECT_FALSE(given.columns[1].variant.has_value());
  // The paper's law is asked for by name; its other fields are the variant object's.
  doc["variant"] = {{"control_law", "paper"}};
  EXPECT_EQ(VariantToJson(SpecFromJson(doc, "paper.json").variant), VariantToJson(Variant{}));
}

struct BadSpecCase {
  const char* pointer;  // JSON pointer to change
  const char* value;    // new value as JSON text ("<remove>" to delete)
  const char* path;     // JSON path the message must name
  const char* what;     // and what it must say
};

class BadSpecTest : public ::testing::TestWithParam<BadSpecCase> {};

TEST_P(BadSpecTest, NamesTheFileAndTheJsonPath) {
  const BadSpecCase& c = GetParam();
  nlohmann::json doc = SmallSpecJson();
  const nlohmann::json::json_pointer pointer(c.pointer);
  if (std::string(c.value) == "<remove>") {
    doc[pointer.parent_pointer()].erase(pointer.back());
  } else {
    doc[pointer] = nlohmann::json::parse(c.value);
  }
  try {
    SpecFromJson(doc, "bad_spec.json");
    FAIL() << "accepted " << c.pointer << " = " << c.value;
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(),
                AllOf(StartsWith("bad_spec.json: "), HasSubstr(c.path), HasSubstr(c.what)));
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadSpecTest,
    ::testing::Values(
        BadSpecCase{"/schema", R"("piezotune.gains")", "/schema", "piezotune.spec"},
        BadSpecCase{"/sample_time", "-1", "/sample_time", "> 0"},
        BadSpecCase{"/references", "[]", "/references", "at least one"},
        BadSpecCase{"/references/0/reference", R"("sine:freq=1")", "/references/0/reference",
                    "freq"},
        BadSpecCase{"/references/1/name", R"("30Hz")", "/references/1/name",
                    "a name no other reference has"},
        BadSpecCase{"/references/0/reference", R"("sweep:from=1,to=10,points=3")",
                    "/references/0/reference", "one column each"},
        BadSpecCase{"/algorithm/global", R"("simplex")", "/algorithm/global", "not one of"},
        BadSpecCase{"/algorithm/local_evaluations", "-3", "/algorithm/local_evaluations",
                    "0 <= local_evaluations <= 1000000, got -3"},
        BadSpecCase{"/bounds/beta", "[10, 1]", "/bounds/beta", "lower <= upper"},
        BadSpecCase{"/bounds/alpha", "[0, 1]", "/bounds/alpha", "0 < lower <= upper = 1, got 0"},
        BadSpecCase{"/robustness/samples", "0", "/robustness/samples",
                    "1 <= samples <= 100000, got 0"},
        BadSpecCase{"/robustness/parameters", R"(["a", "tau"])", "/robustness/parameters/1",
                    "'tau'"},
        BadSpecCase{"/robustness/kind", R"("corners")", "/robustness/kind", "not one of"},
        BadSpecCase{"/objective/weights/error", "0", "/objective", "at least one objective weight"},
        BadSpecCase{"/references/0/objective", R"({"weights": {"bandwidth": 1}})", "/references/0",
                    "min_bandwidth"},
        BadSpecCase{"/search_variants", "true", "/search_variants", "variant_candidates"},
        BadSpecCase{"/variant/substeps", "0", "/variant/substeps", "1 <= substeps <= 10000, got 0"},
        BadSpecCase{"/variant/suasteps", "1", "/variant/suasteps", "unknown field"},
        BadSpecCase{"/variant/substeps", "4", "/variant/substeps",
                    "substeps = 1 with the implicit discretization"},
        BadSpecCase{"/sweep", R"("sine:amplitude=1,frequency=2")", "/sweep", "sweep"},
        BadSpecCase{"/budget", "3", "/budget", "unknown field"},
        BadSpecCase{"/objective/weights/overshoot", "-1", "/objective/weights/overshoot", ">= 0"},
        BadSpecCase{"/references/1/requirements/max_overshoot_percent", "-5",
                    "/references/1/requirements/max_overshoot_percent", ">= 0"},
        BadSpecCase{"/start", R"("baseline")", "/start",
                    "a \"baseline\" gain table for start \"baseline\""},
        BadSpecCase{"/start", R"("random")", "/start", "not one of"},
        BadSpecCase{"/saturation", "<remove>", "/saturation", "missing"},
        BadSpecCase{"/measurement/delay", "[0, 0]", "/measurement/delay/1",
                    "each delay listed once, got 0, listed before"},
        BadSpecCase{"/measurement/delay", "[]", "/measurement/delay",
                    "at least one measurement delay"},
        BadSpecCase{"/measurement/delay", "[0, 99]", "/measurement/delay/1",
                    "0 <= delays <= 64 [samples], got 99"},
        BadSpecCase{"/infeasible", R"("ignore")", "/infeasible", "not one of"},
        BadSpecCase{"/analysis/rounds", "-1", "/analysis/rounds", "0 <= rounds <= 100, got -1"},
        BadSpecCase{"/analysis/extra", "1", "/analysis/extra", "unknown field"},
        BadSpecCase{"/references/0/variant", R"({"control_law": "pid"})",
                    "/references/0/variant/control_law", "not one of"},
        BadSpecCase{"/variant/compensated_delay", "-1", "/variant/compensated_delay",
                    "compensated_delay"},
        BadSpecCase{"/variant/delay_compensation", R"("predict")", "/variant/delay_compensation",
                    "not one of"},
        BadSpecCase{"/references/0/requirements/max_velocity_estimate_error_percent", "0",
                    "/references/0/requirements/max_velocity_estimate_error_percent", "> 0"}));

}  // namespace
}  // namespace piezotune
