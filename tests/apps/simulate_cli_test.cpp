// The `simulate` and `generate` subcommands, through the real binary.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "../test_support.hpp"

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using namespace testing_support;

const std::string kModel = DataFile("paper_model.json");
const std::string kTable = DataFile("paper_table2.json");

TEST(SimulateCliTest, PrintsMetricsOfAColumnAndWritesTheTrace) {
  const TempDir dir;
  const auto trace = dir / "trace.csv";
  const auto r = RunPiezotune("simulate --model " + kModel + " --gains " + kTable +
                              " --column 1Hz --trace " + trace.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["column"], "1Hz");
  const double error = j["result"]["metrics"]["max_error_percent"];
  EXPECT_GT(error,
            20.0);  // the published 1 Hz gains: about 23 % (docs/design.md "Reference numbers")
  EXPECT_LT(error, 26.0);
  EXPECT_THAT(r.err, HasSubstr("steady-state max error"));
  const std::string text = ReadText(trace);
  EXPECT_THAT(text.substr(0, text.find('\n')),
              HasSubstr("t_s,xd_m,x_m,y_m,x1_hat_m,x2_hat_m_per_s,x_dot_m_per_s,x_dot_mean_m_per_s,"
                        "u_cmd_V,u_applied_V,h_m,theta_hat_m,harmonic_p_m,harmonic_q_m"));
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1 + 50000);  // 10 s at 0.2 ms
}

TEST(SimulateCliTest, SweepReportsBandwidth) {
  const auto r =
      RunPiezotune("simulate --model " + kModel + " --gains " + kTable +
                   " --column 0 --reference sweep:from=1,to=100,points=5 --duration 0.5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["sweep"].size(), 5u);
  EXPECT_TRUE(j.contains("bandwidth_hz"));
}

TEST(SimulateCliTest, VariantOverrideReachesTheSimulationAndIsValidated) {
  const std::string common =
      "simulate --model " + kModel + " --gains " + kTable + " --column 10Hz --duration 0.5";
  const auto table = RunPiezotune(common);
  ASSERT_EQ(table.exit_code, 0) << table.err;
  const auto r = RunPiezotune(
      common + R"( --variant '{"control_law": "lyapunov", "discretization": "implicit", )"
               R"("substeps": 1}')");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto base = nlohmann::json::parse(table.out), over = nlohmann::json::parse(r.out);
  EXPECT_EQ(base["variant"]["control_law"], "paper");
  EXPECT_EQ(over["variant"]["control_law"], "lyapunov");
  EXPECT_EQ(over["variant"]["discretization"], "implicit");
  EXPECT_EQ(over["variant"]["substeps"], 1);
  EXPECT_EQ(over["variant"]["nominal_term"], base["variant"]["nominal_term"]);  // not overridden
  EXPECT_NE(over["result"]["metrics"]["max_error_percent"],
            base["result"]["metrics"]["max_error_percent"]);

  const std::pair<const char*, const char*> bad[] = {
      {R"('{"control_law": "pid"}')", "--variant: /control_law: control law 'pid' is not one of"},
      {R"('nope')", "--variant: expected a JSON object"},
      {R"('{"discretization": "implicit"}')",
       "--variant: /substeps: expected substeps = 1 with the implicit discretization"},
      {R"('{"substep": 2}')", "--variant: /substep: unknown field"},
  };
  for (const auto& [variant, message] : bad) {
    const auto e = RunPiezotune(common + " --variant " + variant);
    EXPECT_EQ(e.exit_code, 2) << variant;
    EXPECT_THAT(e.err, HasSubstr(message)) << variant;
    EXPECT_EQ(std::count(e.err.begin(), e.err.end(), '\n'), 1) << e.err;
    EXPECT_TRUE(e.out.empty()) << e.out;
  }
}

TEST(SimulateCliTest, BadInputIsOneLineWithExitCode2AndNoOutput) {
  const TempDir dir;
  const auto trace = dir / "trace.csv";
  WriteText(dir / "broken.json",
            "{\n  \"schema\": \"piezotune.model\",\n  \"version\": 1,\n  \"parameters\": {\"a\": "
            "1e-9,,}\n}\n");
  auto r = RunPiezotune("simulate --model " + (dir / "broken.json").string() + " --gains " +
                        kTable + " --trace " + trace.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("broken.json: line 4"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_FALSE(std::filesystem::exists(trace));

  WriteText(dir / "badB.json", R"({"schema": "piezotune.model", "version": 1, "parameters":
    {"a": 4.4e-9, "b": 3.7e-6, "dp": 6.8e-6, "A": 3e-6, "B": 0.01, "C": 0.04, "U": 10}})");
  r = RunPiezotune("simulate --model " + (dir / "badB.json").string() + " --gains " + kTable);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("badB.json: /parameters/B: expected B > |C|"));

  WriteText(dir / "missing.json",
            R"({"schema": "piezotune.model", "version": 1, "parameters": {"b": 1}})");
  r = RunPiezotune("simulate --model " + (dir / "missing.json").string() + " --gains " + kTable);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("missing.json: /parameters/a: missing field"));

  WriteText(dir / "future.json",
            R"({"schema": "piezotune.model", "version": 7, "parameters": {}})");
  r = RunPiezotune("simulate --model " + (dir / "future.json").string() + " --gains " + kTable);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("future.json: /version: unknown schema version 7"));

  r = RunPiezotune("simulate --model " + kModel + " --gains " + kTable +
                   " --reference sine:freq=3");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--reference 'sine:freq=3': unknown key 'freq'"));

  r = RunPiezotune("simulate --model " + kModel + " --gains " + kTable + " --column 99Hz");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("no column '99Hz' (columns: 1Hz, 10Hz, 30Hz)"));

  r = RunPiezotune("simulate --model " + kModel + " --gains " + kTable + " --sample-time -1");
  EXPECT_EQ(r.exit_code, 2);
  r = RunPiezotune("simulate --model " + kModel);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--gains"));
}

TEST(SimulateCliTest, CsvReferenceFollowsARecordedTrajectory) {
  const TempDir dir;
  // A 5 Hz, 30 um sine sampled at 2 kHz, in micrometres: the spline through it is the
  // reference, so the run must track it like the analytic sine of the same shape.
  std::string text = "t_s,xd_um\n";
  for (int k = 0; k <= 2000; ++k) {
    const double t = k * 5e-4;
    text += std::to_string(t) + "," + std::to_string(30.0 * std::sin(2 * M_PI * 5 * t)) + "\n";
  }
  WriteText(dir / "ref.csv", text);
  const std::string common =
      "simulate --model " + kModel + " --gains " + kTable + " --column 10Hz --sample-time 1e-5 ";
  const auto trace = dir / "trace.csv";
  const auto csv = RunPiezotune(common + "--reference csv:" + (dir / "ref.csv").string() +
                                " --trace " + trace.string());
  ASSERT_EQ(csv.exit_code, 0) << csv.err;
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(csv.out)["duration_s"].get<double>(),
                   1.0);  // the record's length
  // The reference the loop saw is the spline through the samples: within the cells'
  // printed precision (1e-6 um) plus the spline's O(h^4) error (1e-14 m) of the sine.
  constexpr double kTolerance = 1e-11;  // [m]
  std::istringstream lines(ReadText(trace));
  std::string line;
  std::getline(lines, line);
  int checked = 0;
  while (std::getline(lines, line)) {
    const double t = std::stod(line.substr(0, line.find(',')));
    const double xd = std::stod(line.substr(line.find(',') + 1));
    ASSERT_NEAR(xd, 30e-6 * std::sin(2 * M_PI * 5 * t), kTolerance) << "t = " << t;
    ++checked;
  }
  EXPECT_EQ(checked, 100000);
  WriteText(dir / "bad.csv", "t_s,xd_um\n0,1\n0.1,x\n");
  const auto bad = RunPiezotune(common + "--reference csv:" + (dir / "bad.csv").string());
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("bad.csv: line 3"));
}

TEST(SimulateCliTest, HelpExitsZero) {
  const auto r = RunPiezotune("simulate --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_THAT(r.out, HasSubstr("--reference"));
}

TEST(GenerateCliTest, WritesARecordAndRefusesBadExperiments) {
  const TempDir dir;
  const auto out = dir / "step.csv";
  auto r = RunPiezotune("generate --model " + kModel +
                        " --experiment step:height=5,duration=0.01 --sample-time 1e-5 "
                        "--quantization 50e-9 --noise-std 20e-9 --seed 3 --out " +
                        out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string text = ReadText(out);
  EXPECT_EQ(text.substr(0, text.find('\n')), "t_s,u_V,y_m");
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1 + 1000);
  // The same seed gives the same file; a failed run leaves the old file untouched.
  const auto again = dir / "again.csv";
  r = RunPiezotune("generate --model " + kModel +
                   " --experiment step:height=5,duration=0.01 "
                   "--sample-time 1e-5 --quantization 50e-9 --noise-std 20e-9 --seed 3 --out " +
                   again.string());
  EXPECT_EQ(ReadText(again), text);
  r = RunPiezotune("generate --model " + kModel +
                   " --experiment step:height=5 --sample-time 1e-5 --out " + out.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("duration"));
  EXPECT_EQ(ReadText(out), text);
  r = RunPiezotune("generate --model " + kModel +
                   " --experiment sweep:from=1,to=2,points=2,duration=1 --sample-time 1e-5 --out " +
                   out.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(ReadText(out), text);
}

}  // namespace
}  // namespace piezotune
