// A new user's first `tune` through the real binary, on a small spec of their own: the
// defaults it applies are data/paper_spec.json's and are said, a step column is measured on
// its own step, requirements print with their own digits, and what goes wrong is named:
// the hard constraint that binds, a missing baseline file, a baseline of other columns.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "../cli_support.hpp"
#include "../test_support.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune {
namespace {

namespace fs = std::filesystem;
using ::testing::ContainsRegex;
using ::testing::HasSubstr;
using ::testing::Not;
using testing_support::DataFile;
using testing_support::Lines;
using testing_support::Quote;
using testing_support::ReadText;
using testing_support::RunPiezotune;
using testing_support::TempDir;
using testing_support::WriteText;

// The user's spec, cut down to tune in under a second with the default search: 20 um at
// 20 Hz and a 20 um step on the nominal plant, short runs, no worst-case rounds; no
// "variant" and no "algorithm".
nlohmann::json UserSpec() {
  return nlohmann::json::parse(R"({
    "schema": "piezotune.spec", "version": 1,
    "sample_time": 2e-4, "saturation": 10,
    "references": [
      {"name": "20Hz", "reference": "sine:amplitude=2e-05,frequency=20,duration=0.1",
       "requirements": {"max_error_percent": 0.05}},
      {"name": "step", "reference": "step:height=2e-05,duration=0.02",
       "requirements": {"settling_time": 0.012345, "max_overshoot_percent": 5}}
    ],
    "robustness": {"kind": "nominal"},
    "analysis": {"rounds": 0},
    "sweep": "sweep:from=10,to=300,points=4,amplitude=2e-05"
  })");
}

// A budget of a few evaluations, for the refusals and failures that need no real search.
const nlohmann::json kTinySearch = {
    {"global", "none"}, {"local", "cobyla"}, {"local_evaluations", 5}};

struct UserTune {
  TempDir dir;
  fs::path spec = dir / "spec.json", out = dir / "gains.json";
  testing_support::CommandResult Tune(const nlohmann::json& doc) {
    WriteText(spec, doc.dump(2));
    return RunPiezotune("tune --quiet --model " + Quote(DataFile("paper_model.json")) + " --spec " +
                        Quote(spec) + " --out " + Quote(out));
  }
};

TEST(FirstTuneCliTest, ASpecWithoutVariantOrAlgorithmTunesPaperSpecsAndSaysSo) {
  UserTune run;
  const auto r = run.Tune(UserSpec());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const std::string doc = "(docs/formats.md \"The default variant and search\"): ";
  EXPECT_THAT(r.out,
              HasSubstr("\nvariant: not in the spec; using the default tuned variant " + doc +
                        R"({"compensated_delay":0.5,"control_law":"lyapunov",)"
                        R"("delay_compensation":"aligned","discretization":"implicit",)"
                        R"("hysteresis_feedforward":true,"nominal_term":"reference",)"
                        R"("observer_model":"paper","substeps":1})"
                        "\n"));
  EXPECT_THAT(r.out, HasSubstr("\nreferences[1].variant (step column step): not in the spec; "
                               "using the default step variant " +
                               doc +
                               R"(the default tuned variant with "nominal_term": "none")"
                               "\n"));
  EXPECT_THAT(r.out, HasSubstr("\nalgorithm: not in the spec; using the default search " + doc +
                               R"({"global":"cmaes","global_evaluations":1600,"local":"cobyla",)"
                               R"("local_evaluations":150,"local_step":0.3,"population":0,)"
                               R"("starts":8,"xtol":0.001})"
                               "\n"));
  // The defaults are paper_spec's: its spec-wide variant, its step column's and its search.
  const TuningSpec paper = ReadSpecFile(DataFile("paper_spec.json"));
  const GainTable table = ReadGainTable(run.out);
  EXPECT_EQ(VariantToJson(table.variant), VariantToJson(paper.variant));
  ASSERT_EQ(table.columns.size(), 2u);
  EXPECT_FALSE(table.columns[0].variant.has_value());
  ASSERT_TRUE(table.columns[1].variant.has_value());
  EXPECT_EQ(VariantToJson(*table.columns[1].variant), VariantToJson(*paper.column("step").variant));
  const nlohmann::json& algorithm = table.settings.at("spec").at("algorithm");
  const nlohmann::json paper_algorithm = SpecToJson(paper).at("algorithm");
  EXPECT_EQ(algorithm, paper_algorithm);
  // The paper's law, asked for by name, tracks the 20 Hz sine tens of times worse (33 %
  // against 0.71 % here).
  UserTune paper_law;
  nlohmann::json spec = UserSpec();
  spec["variant"] = {{"control_law", "paper"}};
  const auto p = paper_law.Tune(spec);
  ASSERT_EQ(p.exit_code, 0) << p.out << p.err;
  EXPECT_THAT(p.out, Not(HasSubstr("variant: not in the spec")));
  const GainTable paper_table = ReadGainTable(paper_law.out);
  EXPECT_EQ(VariantToJson(paper_table.variant), VariantToJson(Variant{}));
  auto error = [](const GainTable& t) {
    return t.columns[0].metrics.at("reference").at("worst_error_percent").get<double>();
  };
  EXPECT_GT(error(paper_table), 10.0 * error(table));
}

TEST(FirstTuneCliTest, AStepColumnIsMeasuredOnItsOwnStepAndRequirementsKeepTheirDigits) {
  UserTune run;
  nlohmann::json spec = UserSpec();
  spec["step_test"] = "step:height=5e-05,duration=0.05";  // not the column's 20 um step
  const auto r = run.Tune(spec);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const GainTable table = ReadGainTable(run.out);
  const nlohmann::json& step = table.columns[1].metrics;
  EXPECT_EQ(step.at("step_test"), step.at("reference"));
  for (const nlohmann::json& check : step.at("requirements")) {
    if (check.at("name") == "settling_time") {
      EXPECT_EQ(check.at("achieved"), step.at("reference").at("worst_settling_time_s"));
    }
    if (check.at("name") == "max_overshoot_percent") {
      EXPECT_EQ(check.at("achieved"), step.at("reference").at("worst_overshoot_percent"));
    }
  }
  EXPECT_THAT(r.out, HasSubstr("settling (2%) and overshoot: of a step column's own reference, "
                               "of step:height=5e-05,duration=0.05 for the others"));
  // 0.05 % and 12.345 ms as the spec gave them (tune printed "0.1" and "12.3").
  EXPECT_THAT(r.out, ContainsRegex("\n  20Hz .* [0-9.]+/0\\.05 "));
  EXPECT_THAT(r.out, ContainsRegex("\n  step .* [0-9.]+/12\\.345 "));
  const auto v = RunPiezotune("verify --model " + Quote(DataFile("paper_model.json")) +
                              " --gains " + Quote(run.out) + " --spec " + Quote(run.spec));
  EXPECT_THAT(v.out, ContainsRegex("20Hz +max_error_percent +<= 0\\.05 % "));
  EXPECT_THAT(v.out, ContainsRegex("step +settling_time +<= 12\\.345 ms "));
}

TEST(FirstTuneCliTest, NoFeasibleGainsNamesTheConstraintThatBindsWithItsLeastViolatingValue) {
  // The step through the nominal term n = reference rings the resonance whatever the gains
  // (docs/robust-tuning.md "Step quality"): the overshoot binds while |u_cmd| stays well
  // inside 10 V, and the refusal named |u_cmd| before.
  UserTune overshoot;
  nlohmann::json spec = UserSpec();
  spec["algorithm"] = kTinySearch;
  spec["references"].erase(0);
  spec["references"][0]["variant"] = {{"nominal_term", "reference"}};
  auto r = overshoot.Tune(spec);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_THAT(r.out, ContainsRegex("\ninfeasible: column step: no gains found that keep the "
                                   "overshoot <= 5 % over the robust set \\("
                                   "max_overshoot_percent; least violating: [0-9]+\\.[0-9]{2} "
                                   "%\\)\n"));
  EXPECT_THAT(r.out, Not(HasSubstr("max |u_cmd| <=")));
  EXPECT_FALSE(fs::exists(overshoot.out));

  UserTune voltage;
  spec = UserSpec();
  spec["algorithm"] = kTinySearch;
  spec["references"].erase(1);
  spec["requirements"] = {{"max_abs_u", 0.5}};
  r = voltage.Tune(spec);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_THAT(r.out, ContainsRegex("\ninfeasible: column 20Hz: no gains found that keep max "
                                   "\\|u_cmd\\| <= 0\\.5 V over the robust set \\("
                                   "requirements\\.max_abs_u; least violating: "
                                   "[0-9]+\\.[0-9]{2} V\\)\n"));
}

TEST(FirstTuneCliTest, AMissingBaselineNamesTheFieldThePathAndTheFolderItWasLookedFor) {
  UserTune run;
  nlohmann::json spec = UserSpec();
  spec["baseline"] = {{"file", "paper_table2.json"}};
  const auto r = run.Tune(spec);
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_EQ(r.err, "piezotune tune: error: " + run.spec.string() +
                       ": /baseline/file: no file 'paper_table2.json' in " +
                       run.dir.path().string() +
                       " (a relative baseline.file is read from the spec's folder)\n");
  EXPECT_EQ(Lines(r.err), 1);
  EXPECT_FALSE(fs::exists(run.out));
}

TEST(FirstTuneCliTest, ABaselineWithNoneOfTheSpecsColumnsIsRefusedNamingBothLists) {
  UserTune run;
  fs::copy_file(DataFile("paper_table2.json"), run.dir / "paper_table2.json");
  nlohmann::json spec = UserSpec();
  spec["baseline"] = {{"file", "paper_table2.json"}};
  const auto r = run.Tune(spec);
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_EQ(r.err, "piezotune tune: error: " + run.spec.string() +
                       ": /baseline/file: none of the columns of 'paper_table2.json' (1Hz, 10Hz, "
                       "30Hz) is a reference of the spec (20Hz, step); baseline columns are "
                       "matched to references by name\n");
  EXPECT_FALSE(fs::exists(run.out));
}

}  // namespace
}  // namespace piezotune
