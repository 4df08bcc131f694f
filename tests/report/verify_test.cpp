#include "piezotune/report/verify.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "../test_support.hpp"
#include "piezotune/error.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune::report {
namespace {

using ::testing::HasSubstr;
using namespace testing_support;

// A small spec in the Table 2 setting (Ts = 0.2 ms, ideal sensor, nominal plant) with a
// short sweep, so each test runs in well under a second.
TuningSpec SmallSpec(double max_error_percent,
                     const std::string& robustness = R"({"kind": "nominal"})") {
  const std::string text = R"({"schema": "piezotune.spec", "version": 1,
    "sample_time": 2e-4, "saturation": 10,
    "measurement": {"quantization": 0, "noise_std": 0, "delay": 0},
    "variant": {"control_law": "paper", "nominal_term": "none", "hysteresis_feedforward": false,
                "observer_model": "paper", "discretization": "euler", "substeps": 20},
    "references": [
      {"name": "1Hz", "reference": "sine:amplitude=5e-05,frequency=1",
       "requirements": {"max_error_percent": )" +
                           std::to_string(max_error_percent) + R"(}}],
    "robustness": )" + robustness +
                           R"(,
    "seed": 3,
    "requirements": {"max_abs_u": 10},
    "sweep": "sweep:from=1,to=100,points=3,amplitude=5e-05",
    "step_test": "step:height=5e-05,duration=0.05"})";
  return SpecFromJson(nlohmann::json::parse(text), "small_spec.json");
}

GainTable Table2Column(const std::string& name) {
  GainTable table = ReadGainTable(DataFile("paper_table2.json"));
  const GainColumn column = table.column(name);
  table.columns = {column};
  return table;
}

TEST(VerifyTest, RowsCarryTheSimulatorsNumbersAndTheVerdictFollowsTheRequirement) {
  const ModelFile model = ReadModelFile(DataFile("paper_model.json"));
  const GainTable table = Table2Column("1Hz");
  VerifyOptions options;
  options.progress.mode = ProgressMode::kSilent;
  // The 1 Hz column of Table 2 reaches about 23.4 % here (README): 30 % passes, 20 % fails.
  const VerifyResult pass =
      VerifyGainTable(model, "paper_model.json", table, SmallSpec(30), options);
  const VerifyResult fail =
      VerifyGainTable(model, "paper_model.json", table, SmallSpec(20), options);
  ASSERT_EQ(pass.rows.size(), 2u);  // max_error_percent, then max_abs_u
  EXPECT_TRUE(pass.all_pass);
  EXPECT_FALSE(fail.all_pass);
  const VerifyRow& error = fail.rows[0];
  EXPECT_EQ(error.requirement, "max_error_percent");
  EXPECT_EQ(error.comparison, "<=");
  EXPECT_FALSE(error.pass);
  EXPECT_TRUE(fail.rows[1].pass);  // max |u| = 7.7 V <= 10 V
  ASSERT_EQ(fail.failures().size(), 1u);
  EXPECT_EQ(fail.failures()[0]->column, "1Hz");

  // Independently: the same closed loop through ScenarioForColumn and SimulateScenario.
  const ScenarioResult direct =
      SimulateScenario(ScenarioForColumn(model.parameters, table, table.columns[0]));
  EXPECT_EQ(error.achieved, direct.metrics.max_error_percent);
  EXPECT_EQ(error.margin, 20.0 - direct.metrics.max_error_percent);
  EXPECT_EQ(fail.rows[1].achieved, direct.metrics.max_abs_u_cmd);
  EXPECT_EQ(pass.plants, 1u);
}

TEST(VerifyTest, SameVerdictAndNumbersOnOneAndTwoThreads) {
  const ModelFile model = ReadModelFile(DataFile("paper_model.json"));
  const GainTable table = Table2Column("1Hz");
  const TuningSpec spec =
      SmallSpec(2, R"({"kind": "box", "percent": 10, "parameters": ["a", "dp", "B"],
                                           "samples": 3, "include_nominal": true, "noise_seeds": 1})");
  VerifyOptions one, two;
  one.threads = 1;
  two.threads = 2;
  one.progress.mode = two.progress.mode = ProgressMode::kSilent;
  const VerifyResult a = VerifyGainTable(model, "paper_model.json", table, spec, one);
  const VerifyResult b = VerifyGainTable(model, "paper_model.json", table, spec, two);
  EXPECT_EQ(a.plants, 12u);  // nominal, the 2^3 corners of the box, 3 draws
  EXPECT_GT(a.samples,
            static_cast<std::int64_t>(a.scenarios));  // every run simulates more than one sample
  EXPECT_EQ(a.samples, b.samples);
  ASSERT_EQ(a.rows.size(), b.rows.size());
  for (std::size_t i = 0; i < a.rows.size(); ++i) {
    EXPECT_EQ(a.rows[i].achieved, b.rows[i].achieved) << a.rows[i].requirement;
    EXPECT_EQ(a.rows[i].pass, b.rows[i].pass);
  }
  EXPECT_FALSE(a.all_pass);  // Table 2 at 1 Hz: about 23 %, not 2 %
  EXPECT_GT(a.rows[0].achieved, 20.0);
}

TEST(VerifyTest, MissingColumnsFailAndUnknownColumnsAreBadInput) {
  const ModelFile model = ReadModelFile(DataFile("paper_model.json"));
  VerifyOptions options;
  options.progress.mode = ProgressMode::kSilent;
  GainTable renamed = Table2Column("1Hz");
  renamed.columns[0].name = "2Hz";
  EXPECT_THAT(
      [&] { VerifyGainTable(model, "m.json", renamed, SmallSpec(30), options); },
      ::testing::ThrowsMessage<InputError>(HasSubstr(
          "small_spec.json: no reference named '2Hz' for the gain table's column of that name "
          "(spec references: 1Hz)")));
  GainTable empty = Table2Column("1Hz");
  empty.columns.clear();
  const VerifyResult r = VerifyGainTable(model, "m.json", empty, SmallSpec(30), options);
  ASSERT_EQ(r.rows.size(), 1u);
  EXPECT_EQ(r.rows[0].requirement, "column_present");
  EXPECT_FALSE(r.all_pass);
}

TEST(VerifyTest, TableAndJsonShowEveryRow) {
  VerifyResult r;
  r.rows.push_back({"step", "settling_time", "<=", "s", 7.5e-3, 9e-3, -1.5e-3, false});
  r.rows.push_back({"step", "min_bandwidth", ">=", "Hz", 72,
                    std::numeric_limits<double>::infinity(),
                    std::numeric_limits<double>::infinity(), true});
  const std::string text = VerifyTable(r);
  EXPECT_THAT(
      text,
      HasSubstr(
          "step         settling_time      <= 7.5 ms      9 ms           -1.5 ms        FAIL"));
  EXPECT_THAT(text,
              HasSubstr("min_bandwidth      >= 72 Hz       above sweep    inf            pass"));
  const nlohmann::json j = VerifyToJson(r);
  EXPECT_EQ(j["rows"][0]["achieved"], 9e-3);
  EXPECT_TRUE(j["rows"][1]["achieved"].is_null());
  EXPECT_TRUE(j["rows"][1]["achieved_is_infinite"]);
  EXPECT_EQ(j["failing"], nlohmann::json::array({"step/settling_time"}));
}

}  // namespace
}  // namespace piezotune::report
