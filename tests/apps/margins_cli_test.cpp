// Margin requirements through the real binary: a spec that requires a margin the table
// misses makes `verify` fail that row, naming the plant that limits it (text and JSON);
// the spec reader refuses bad margin requirements and a bad actuator_gain (exit 2). The
// same for the sensitivity's bound, max_sensitivity_db.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "../cli_support.hpp"
#include "../test_support.hpp"

namespace piezotune {
namespace {

using ::testing::ContainsRegex;
using ::testing::HasSubstr;
using namespace testing_support;

const std::string kModel = DataFile("paper_model.json");

// Table 2's 1 Hz column alone, nominal plant, no sensor noise: fast margins.
nlohmann::json OneColumnSpec() {
  return nlohmann::json::parse(R"({"schema": "piezotune.spec", "version": 1,
    "sample_time": 2e-4, "saturation": 10,
    "measurement": {"quantization": 0, "noise_std": 0, "delay": 0},
    "references": [{"name": "1Hz", "reference": "sine:amplitude=5e-05,frequency=1",
                    "requirements": {"max_error_percent": 30}}],
    "robustness": {"kind": "nominal"}, "requirements": {"max_abs_u": 10},
    "sweep": "sweep:from=1,to=100,points=3,amplitude=5e-05",
    "step_test": "step:height=5e-05,duration=0.05"})");
}

class MarginsCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto r = RunPiezotune("export --gains " + DataFile("paper_table2.json") +
                                " --format json --column 1Hz --out " + Quote(table_));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  CommandResult Verify(const nlohmann::json& spec, const std::string& flags = "") {
    WriteText(spec_, spec.dump());
    return RunPiezotune("verify --quiet " + flags + " --model " + kModel + " --gains " +
                        Quote(table_) + " --spec " + Quote(spec_));
  }
  TempDir dir_;
  std::filesystem::path table_ = dir_ / "one.json", spec_ = dir_ / "spec.json";
};

TEST_F(MarginsCliTest, AMissedDelayMarginFailsItsRowNamingTheLimitingPlant) {
  auto r = Verify(OneColumnSpec(), "--margins --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json delay = nlohmann::json::parse(r.out)["margins"]["1Hz"]["delay"];
  ASSERT_TRUE(delay["margin"].is_number()) << delay;
  ASSERT_FALSE(delay["beyond_grid"].get<bool>()) << delay;
  const double has = delay["margin"].get<double>();
  const std::string plant = delay["limited_by"]["plant"].get<std::string>();
  EXPECT_THAT(plant, ::testing::StartsWith("nominal, delay ")) << delay;

  nlohmann::json spec = OneColumnSpec();
  spec["references"][0]["requirements"]["min_delay_margin_samples"] = has;
  r = Verify(spec, "--json");
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;

  spec["references"][0]["requirements"]["min_delay_margin_samples"] = has + 1;
  r = Verify(spec, "--json");
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["failing"], nlohmann::json::array({"1Hz/min_delay_margin_samples"})) << j["rows"];
  bool found = false;
  for (const auto& row : j["rows"]) {
    if (row["requirement"] != "min_delay_margin_samples") continue;
    found = true;
    EXPECT_FALSE(row["pass"].get<bool>()) << row;
    EXPECT_EQ(row["required"], has + 1) << row;
    EXPECT_EQ(row["achieved"], has) << row;
    EXPECT_EQ(row["limited_by"], plant) << row;
  }
  EXPECT_TRUE(found) << j["rows"];

  r = Verify(spec);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_THAT(r.out, ContainsRegex("1Hz +min_delay_margin_samples .*FAIL"));
  EXPECT_THAT(r.out, HasSubstr("limited by " + plant));
  EXPECT_THAT(r.err, HasSubstr("1Hz/min_delay_margin_samples"));
}

TEST_F(MarginsCliTest, BadMarginRequirementsAndActuatorGainAreRefused) {
  struct Case {
    const char* field;
    double value;
    const char* message;
  };
  const std::string field = ": /references/0/requirements/";
  const std::string uncertain =
      "expected a robust set with uncertainty (a box or covariance with "
      "a scale to grow), got ";
  const Case cases[] = {
      {"min_delay_margin_samples", -1,
       "expected 0 <= min_delay_margin_samples <= 64 [samples], got -1"},
      {"min_delay_margin_samples", 1.5, "expected a whole number of samples, got 1.5"},
      {"min_gain_margin_db", -1, "expected 0 <= min_gain_margin_db <= 20 [dB], got -1"},
      {"min_noise_std", -1e-9, "expected 0 <= min_noise_std <= 4.096e-06 [m], got -1e-09"},
  };
  for (const Case& c : cases) {
    nlohmann::json spec = OneColumnSpec();
    spec["references"][0]["requirements"][c.field] = c.value;
    ExpectRefused(Verify(spec), spec_.string() + field + c.field + ": " + c.message, c.field);
  }
  // The nominal set has no uncertainty to scale; a box's scale starts at 1.
  for (double scale : {0.5, 1.5}) {
    nlohmann::json spec = OneColumnSpec();
    spec["references"][0]["requirements"]["min_uncertainty_scale"] = scale;
    ExpectRefused(Verify(spec),
                  spec_.string() + field + "min_uncertainty_scale: " + uncertain +
                      (scale == 0.5 ? "0.5" : "1.5"),
                  "min_uncertainty_scale on a nominal set");
  }
  nlohmann::json box = OneColumnSpec();
  box["robustness"] = {{"kind", "box"}, {"percent", 10}, {"samples", 2}};
  box["references"][0]["requirements"]["min_uncertainty_scale"] = 0.5;
  ExpectRefused(Verify(box),
                spec_.string() + field +
                    "min_uncertainty_scale: expected 1 <= min_uncertainty_scale <= 9.9, got 0.5",
                "scale below 1 on a box");
  for (const char* k : {"0", "-1"}) {
    nlohmann::json spec = OneColumnSpec();
    spec["actuator_gain"] = std::stod(k);
    ExpectRefused(
        Verify(spec),
        spec_.string() + ": /actuator_gain: expected 0.001 <= actuator_gain <= 1000, got " + k,
        std::string("actuator_gain ") + k);
  }
}

// max_sensitivity_db: a bound below the column's peak |S| fails its row naming the run with
// the peak, one above it passes; out of 0..40 dB it is refused.
TEST_F(MarginsCliTest, ASensitivityBoundIsARowNamingThePeaksRun) {
  auto r = Verify(OneColumnSpec(), "--sensitivity --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json s = nlohmann::json::parse(r.out)["sensitivity"]["1Hz"];
  const double peak = s["peak_db"].get<double>();
  EXPECT_GT(peak, 0.0) << s;  // |S| rises above 1 where the loop hands over
  std::string run;
  for (const auto& c : s["curves"])
    if (c["peak_db"] == peak) run = c["worst_run"].get<std::string>();
  EXPECT_EQ(run, "nominal, delay 0");

  nlohmann::json spec = OneColumnSpec();
  spec["references"][0]["requirements"]["max_sensitivity_db"] = peak + 0.01;
  r = Verify(spec, "--json");
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  spec["references"][0]["requirements"]["max_sensitivity_db"] = peak - 0.01;
  r = Verify(spec, "--json");
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["failing"], nlohmann::json::array({"1Hz/max_sensitivity_db"})) << j["rows"];
  for (const auto& row : j["rows"]) {
    if (row["requirement"] != "max_sensitivity_db") continue;
    EXPECT_EQ(row["comparison"], "<=") << row;
    EXPECT_EQ(row["unit"], "dB") << row;
    EXPECT_EQ(row["achieved"], peak) << row;
    EXPECT_EQ(row["limited_by"], run) << row;
  }
  r = Verify(spec);
  EXPECT_THAT(r.out, ContainsRegex("1Hz +max_sensitivity_db +<= .* FAIL")) << r.out;
  EXPECT_THAT(r.out, HasSubstr("1Hz: peak |S| ")) << r.out;

  for (const char* bad : {"-1", "41"}) {
    spec["references"][0]["requirements"]["max_sensitivity_db"] = std::stod(bad);
    ExpectRefused(Verify(spec),
                  spec_.string() +
                      ": /references/0/requirements/max_sensitivity_db: expected 0 <= "
                      "max_sensitivity_db <= 40 [dB], got " +
                      bad,
                  bad);
  }
}

}  // namespace
}  // namespace piezotune
