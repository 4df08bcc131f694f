// `piezotune identify` and `piezotune validate` through the real binary.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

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
  const std::string common = "identify --structure hysteresis --max-delay 2 --data " + kSlow +
                             " --data " + kFast + " --validate " + kHeldOut;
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
  ASSERT_EQ(
      RunPiezotune("identify --structure hysteresis --data " + kSlow + " --out " + model.string())
          .exit_code,
      0);
  const auto r = RunPiezotune("validate --model " + model.string() + " --data " + kHeldOut);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_GE(j["simulation"]["fit_percent"].get<double>(), 99.0);
  EXPECT_GT(j["simulation"]["rmse_m"].get<double>(), 0.0);
  EXPECT_GT(j["simulation"]["max_error_m"].get<double>(), j["simulation"]["rmse_m"].get<double>());
  EXPECT_TRUE(j["one_step_prediction"].contains("fit_percent"));
  EXPECT_EQ(j["refit"], (nlohmann::json{"offset"}));  // the default: the sensor's offset fitted
  const auto none = nlohmann::json::parse(
      RunPiezotune("validate --model " + model.string() + " --data " + kHeldOut + " --refit none")
          .out);
  EXPECT_EQ(none["offset_m"].get<double>(), 0.0);
  EXPECT_EQ(none["refit"], nlohmann::json::array());
  const auto refit =
      nlohmann::json::parse(RunPiezotune("validate --model " + model.string() + " --data " +
                                         kHeldOut + " --refit offset,h0")
                                .out);
  EXPECT_NE(refit["offset_m"].get<double>(), 0.0);
  EXPECT_EQ(refit["refit"], (nlohmann::json{"offset", "h0"}));
}

TEST(IdentifyCliTest, ArmaxStructureFromTheStepRecord) {
  const TempDir dir;
  const auto out = dir / "model.json";
  const auto r = RunPiezotune("identify --structure armax --armax 2,2,2,1 --data " + kStep +
                              " --out " + out.string());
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
      {"--data " + kSlow + " --fix alpha",
       "--fix: unknown parameter 'alpha' (expected some of a, b, dp, A, B, C"},
      {"--data " + kSlow + " --model " + DataFile("paper_model.json") + " --creep 2",
       "piezotune identify: error: --creep 2: expected num_creep = 0, the initial model's creep "
       "elements\n"},
      {"--data " + kSlow + " --structure full", "--structure 'full'"},
      {"--data " + kSlow + " --armax 2,2", "--armax '2,2'"},
      {"--data " + kSlow + " --model-in " + (dir / "missing.json").string(), "missing.json"},
      {"--data " + kSlow + " --intersample bl", "--intersample 'bl': expected zoh"},
      {"--data " + kStep + " --data " + kSlow + " --data " + kFast + " --intersample zoh,foh",
       "--intersample: 2 values for 3 records"},
  };
  for (const Case& c : cases) {
    const auto r = RunPiezotune("identify " + c.arguments + " --out " + out.string());
    EXPECT_EQ(r.exit_code, 2) << c.arguments << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr(c.message)) << c.arguments;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.arguments;
  }
  const auto v = RunPiezotune("validate --model " + DataFile("paper_model.json") + " --data " +
                              kSlow + " --refit gain");
  EXPECT_EQ(v.exit_code, 2);
  EXPECT_THAT(v.err, HasSubstr("--refit: unknown quantity 'gain' (expected offset, h0 or none)\n"));
  const auto mixed = RunPiezotune("validate --model " + DataFile("paper_model.json") + " --data " +
                                  kSlow + " --refit none,offset");
  EXPECT_EQ(mixed.exit_code, 2);
  EXPECT_THAT(mixed.err,
              HasSubstr("--refit: none fits nothing; give it alone, not with offset or h0\n"));
}

// --intersample per record, recorded in model.json's sources; generate makes
// the foh records; validate honours the option.
TEST(IdentifyCliTest, IntersamplePerRecordIsHonouredAndRecorded) {
  const TempDir dir;
  const std::string model = DataFile("paper_model.json");
  const auto sine = (dir / "sine_foh.csv").string();
  const auto g =
      RunPiezotune("generate --model " + model +
                   " --experiment sine:amplitude=9,frequency=0.5,duration=2 --sample-time 1e-3 "
                   "--intersample foh --quantization 50e-9 --noise-std 20e-9 --seed 3 --out " +
                   sine);
  ASSERT_EQ(g.exit_code, 0) << g.err;
  const auto foh = dir / "foh.json", zoh = dir / "zoh.json";
  const auto a = RunPiezotune("identify --data " + kStep + " --data " + sine +
                              " --intersample zoh,foh --out " + foh.string());
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto b =
      RunPiezotune("identify --data " + kStep + " --data " + sine + " --out " + zoh.string());
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const ModelFile with = ReadModelFile(foh), without = ReadModelFile(zoh);
  ASSERT_EQ(with.sources.size(), 2u);
  EXPECT_EQ(with.sources[0].intersample, "zoh");
  EXPECT_EQ(with.sources[1].intersample, "foh");
  EXPECT_EQ(without.sources[1].intersample, "zoh");
  // The foh fit finds the generating dp; the zoh fit of the same records does not.
  const double dp = ReadModelFile(model).parameters.dp;
  EXPECT_LT(std::abs(with.parameters.dp - dp), 3e-4 * dp) << with.parameters.dp;
  EXPECT_GT(std::abs(without.parameters.dp - dp), 1e-3 * dp) << without.parameters.dp;
  // validate scores the sine better when told how it was recorded.
  auto fit = [&](const std::string& extra) {
    const auto v = RunPiezotune("validate --model " + foh.string() + " --data " + sine +
                                " --refit offset,h0" + extra);
    EXPECT_EQ(v.exit_code, 0) << v.err;
    return nlohmann::json::parse(v.out)["simulation"]["rmse_m"].get<double>();
  };
  EXPECT_LT(fit(" --intersample foh"), 0.8 * fit(""));
}

// --split-check. Records of one plant through an ADC (noise ahead of the
// quantiser) are consistent between halves. The bundled records quantise first and add
// the noise after, so their quantisation error is a fixed function of the deflection; in
// the step's second half the ringing is a few quantiser steps, and that error biases b
// there by far more than its interval: the check says so.
TEST(IdentifyCliTest, SplitCheckIsQuietOnConsistentRecordsAndFlagsAQuantiserBias) {
  const TempDir dir;
  const std::string model = DataFile("paper_model.json");
  const auto step = (dir / "step.csv").string(), sine = (dir / "sine.csv").string();
  const std::string sensor = " --quantization 50e-9 --noise-std 20e-9 --noise-before-quantization";
  ASSERT_EQ(RunPiezotune("generate --model " + model +
                         " --experiment step:height=5,time=0.002 --sample-time 1e-5 "
                         "--duration 0.03 --seed 1 --out " +
                         step + sensor)
                .exit_code,
            0);
  ASSERT_EQ(RunPiezotune("generate --model " + model +
                         " --experiment sine:amplitude=10,frequency=0.1 "
                         "--sample-time 1e-3 --duration 10 --seed 2 --out " +
                         sine + sensor)
                .exit_code,
            0);
  const auto out = dir / "model.json";
  const auto r = RunPiezotune("identify --data " + step + " --data " + sine +
                              " --split-check --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("split check: the fit on each half of the records"));
  EXPECT_THAT(r.out, HasSubstr("stable: every parameter within what its interval allows"));
  const nlohmann::json check = ReadModelFile(out).fit_report["split_check"];
  ASSERT_EQ(check["parameters"].size(), 6u) << check.dump(1);
  EXPECT_TRUE(check["warnings"].empty()) << check.dump(1);
  for (const auto& p : check["parameters"]) EXPECT_FALSE(p["exceeds"].get<bool>()) << p.dump();

  const auto bundled = dir / "bundled.json";
  const auto q = RunPiezotune("identify --data " + kStep + " --data " + kSlow +
                              " --split-check --out " + bundled.string());
  ASSERT_EQ(q.exit_code, 0) << q.err;
  EXPECT_THAT(q.err, HasSubstr("warning: b moves "));
  const ModelFile flagged = ReadModelFile(bundled);
  bool in_warnings = false;
  for (const std::string& w : flagged.warnings)
    in_warnings = in_warnings || w.rfind("b moves ", 0) == 0;
  EXPECT_TRUE(in_warnings) << "model.json's warnings carry the split check's";
}

}  // namespace
}  // namespace piezotune
