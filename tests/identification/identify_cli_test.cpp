// `piezotune identify` and `piezotune validate` through the real binary.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../test_support.hpp"
#include "piezotune/io/model_file.hpp"

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using namespace testing_support;

const std::string kStep = DataFile("step_5V_100kHz.csv");
const std::string kSlow = DataFile("sine_10V_0.1Hz.csv");
const std::string kFast = DataFile("sine_10V_1Hz.csv");
const std::string kHeldOut = DataFile("heldout_sine_7V_0.5Hz.csv");

TEST(IdentifyCliTest, JointFitOfTheBundledRecordsWritesAModel) {
  const TempDir dir;
  const auto out = dir / "model.json";
  const auto r = RunPiezotune("identify --data " + kStep + " --data " + kSlow + " --data " + kFast +
                              " --validate " + kHeldOut + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("structure joint: 3 fitting record(s)"));
  EXPECT_THAT(r.out, HasSubstr("all estimated parameters are identifiable from these records"));
  EXPECT_THAT(r.out, HasSubstr("1-step fit"));
  const ModelFile model = ReadModelFile(out);
  const PlantParameters paper;
  EXPECT_NEAR(model.parameters.a, paper.a, 0.01 * paper.a);
  EXPECT_NEAR(model.parameters.C, paper.C, 0.01 * paper.C);
  EXPECT_EQ(model.covariance.names, (std::vector<std::string>{"a", "b", "dp", "A", "B", "C"}));
  ASSERT_EQ(model.sources.size(), 4u);
  EXPECT_EQ(model.sources[0].file, kStep);
  EXPECT_EQ(model.sources[0].sha256.size(), 64u);
  const nlohmann::json& report = model.fit_report;
  ASSERT_EQ(report["records"].size(), 4u);
  EXPECT_EQ(report["records"][3]["role"], "held_out");
  EXPECT_GE(report["records"][3]["simulation"]["fit_percent"].get<double>(), 99.0);
  EXPECT_TRUE(report["records"][3]["one_step_prediction"].contains("rmse_m"));
  EXPECT_EQ(report["correlation"]["parameters"].size(), 12u);  // 6 plant + offset, h0 of 3 records
}

// Everything but the solver's wall time, which the terminal report prints on a line of
// its own (model.json holds no timing).
std::string WithoutSolverTime(const std::string& report) {
  std::string kept;
  std::istringstream lines(report);
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("solver time: ", 0) != 0) kept += line + "\n";
  return kept;
}

TEST(IdentifyCliTest, ByteIdenticalModelAndReportOnOneAndTwoThreadsAndAcrossRuns) {
  const TempDir dir;
  // The parallel parts: the hysteresis start grid and one fit per input delay.
  const std::string common = "identify --structure hysteresis --max-delay 2 --data " + kSlow + " --data " + kFast +
                             " --validate " + kHeldOut;
  std::vector<std::string> models, reports;
  for (const std::string threads : {"1", "2", "2"}) {
    const auto out = dir / ("model_" + std::to_string(models.size()) + ".json");
    const auto r = RunPiezotune(common + " --threads " + threads + " --out " + out.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("solver time: "));
    models.push_back(ReadText(out));
    reports.push_back(WithoutSolverTime(r.out));
  }
  const auto doc = nlohmann::json::parse(models[0]);
  EXPECT_EQ(doc["fit_report"]["delay_costs"].size(), 3u);
  EXPECT_FALSE(doc["fit_report"]["solver"].contains("seconds"));
  for (std::size_t i = 1; i < models.size(); ++i) {
    EXPECT_EQ(models[i], models[0]) << "run " << i;
    EXPECT_EQ(reports[i], reports[0]) << "run " << i;
  }
}

TEST(IdentifyCliTest, ValidatePrintsScoresAsJson) {
  const TempDir dir;
  const auto model = dir / "model.json";
  ASSERT_EQ(RunPiezotune("identify --structure hysteresis --data " + kSlow + " --out " + model.string()).exit_code, 0);
  const auto r = RunPiezotune("validate --model " + model.string() + " --data " + kHeldOut);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_GE(j["simulation"]["fit_percent"].get<double>(), 99.0);
  EXPECT_GT(j["simulation"]["rmse_m"].get<double>(), 0.0);
  EXPECT_GT(j["simulation"]["max_error_m"].get<double>(), j["simulation"]["rmse_m"].get<double>());
  EXPECT_TRUE(j["one_step_prediction"].contains("fit_percent"));
  EXPECT_EQ(j["offset_m"].get<double>(), 0.0);  // no --refit
  const auto refit = nlohmann::json::parse(
      RunPiezotune("validate --model " + model.string() + " --data " + kHeldOut + " --refit offset,h0").out);
  EXPECT_NE(refit["offset_m"].get<double>(), 0.0);
  EXPECT_EQ(refit["refit"], (nlohmann::json{"offset", "h0"}));
}

TEST(IdentifyCliTest, ArmaxStructureFromTheStepRecord) {
  const TempDir dir;
  const auto out = dir / "model.json";
  const auto r = RunPiezotune("identify --structure armax --armax 2,2,2,1 --data " + kStep + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("ARMAX 2,2,2,1"));
  const ModelFile model = ReadModelFile(out);
  EXPECT_NEAR(model.parameters.b, PlantParameters{}.b, 0.01 * PlantParameters{}.b);
  EXPECT_TRUE(model.fit_report["armax"]["continuous"]["valid"].get<bool>());
}

TEST(IdentifyCliTest, BadInputExitsWith2AndWritesNothing) {
  const TempDir dir;
  const auto out = dir / "model.json";
  WriteText(dir / "nan.csv", "t_s,u_V,y_m\n0,0,0\n0.001,1,nan\n");
  WriteText(dir / "unit.csv", "t_s,u_V,y_furlong\n0,0,0\n0.001,1,2\n");
  struct Case {
    std::string arguments, message;
  };
  const std::vector<Case> cases = {
      {"--data " + (dir / "missing.csv").string(), "missing.csv"},
      {"--data " + (dir / "nan.csv").string(), "nan.csv: line 3"},
      {"--data " + (dir / "unit.csv").string(), "unit.csv"},
      {"--data " + kSlow + " --fix alpha", "--fix: unknown parameter 'alpha'"},
      {"--data " + kSlow + " --structure full", "--structure 'full'"},
      {"--data " + kSlow + " --armax 2,2", "--armax '2,2'"},
      {"--data " + kSlow + " --model-in " + (dir / "missing.json").string(), "missing.json"},
  };
  for (const Case& c : cases) {
    const auto r = RunPiezotune("identify " + c.arguments + " --out " + out.string());
    EXPECT_EQ(r.exit_code, 2) << c.arguments << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr(c.message)) << c.arguments;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.arguments;
  }
  const auto v = RunPiezotune("validate --model " + DataFile("paper_model.json") + " --data " + kSlow + " --refit gain");
  EXPECT_EQ(v.exit_code, 2);
  EXPECT_THAT(v.err, HasSubstr("--refit: unknown quantity 'gain'"));
}

}  // namespace
}  // namespace piezotune
