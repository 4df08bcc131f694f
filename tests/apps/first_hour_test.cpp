// A new user's first hour, end to end through the real binary (docs/workflow.md, "Write
// spec.json"), without editing a file: identify on the bundled records (scripts/run.sh's
// command), `piezotune spec` with two sines and a step, then tune, verify and export --format c
// on what spec wrote. Each exits 0. The references are ones the paper spec's defaults meet on
// the identified actuator (the paper's 10 Hz and 30 Hz targets and its 7.5 ms step), so verify
// is asserted to pass: a drafted spec that tunes to a table failing its own targets is the
// friction this path exists to remove. Every requirement the flags set is a verify row with the
// flag's number. CTest label `headline` (a full tune: ~15 s on 2 cores, identify included).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "../cli_support.hpp"
#include "../test_support.hpp"

namespace piezotune {
namespace {

using namespace testing_support;
namespace fs = std::filesystem;

TEST(FirstHourTest, IdentifySpecTuneVerifyAndExportWithoutEditingAFile) {
  const TempDir dir;
  const std::string model = Quote(dir / "model.json"), spec = Quote(dir / "spec.json"),
                    gains = Quote(dir / "gains.json");
  const auto identified = RunPiezotune(
      "identify --data " + DataFile("step_5V_100kHz.csv") + " --data " +
      DataFile("sine_10V_0.1Hz.csv") + " --data " + DataFile("sine_10V_1Hz.csv") + " --validate " +
      DataFile("heldout_sine_7V_0.5Hz.csv") + " --validate " +
      DataFile("heldout_chirp_5V_10Hz-1kHz.csv") + " --structure joint --out " + model);
  ASSERT_EQ(identified.exit_code, 0) << identified.err;

  const auto drafted = RunPiezotune("spec --model " + model +
                                    " --sine 10Hz:50um:2% --sine 30Hz:50um:3% --step 50um:7.5ms"
                                    " --sensor quantization=50nm,noise=20nm --out " +
                                    spec);
  ASSERT_EQ(drafted.exit_code, 0) << drafted.out << drafted.err;
  EXPECT_THAT(drafted.out, ::testing::HasSubstr("columns 10Hz 30Hz step"));

  const auto tuned =
      RunPiezotune("tune --quiet --model " + model + " --spec " + spec + " --out " + gains);
  ASSERT_EQ(tuned.exit_code, 0) << tuned.out << tuned.err;

  // (column, requirement) -> the number its flag gave; max_abs_u is the model's U.
  const std::map<std::pair<std::string, std::string>, double> required = {
      {{"10Hz", "max_error_percent"}, 2.0}, {{"10Hz", "max_abs_u"}, 10.0},
      {{"30Hz", "max_error_percent"}, 3.0}, {{"30Hz", "max_abs_u"}, 10.0},
      {{"step", "settling_time"}, 7.5e-3},  {{"step", "max_overshoot_percent"}, 5.0},
      {{"step", "max_abs_u"}, 10.0}};
  const auto verified = RunPiezotune("verify --json --quiet --model " + model + " --gains " +
                                     gains + " --spec " + spec);
  EXPECT_EQ(verified.exit_code, 0) << verified.out << verified.err;
  std::set<std::pair<std::string, std::string>> seen;
  const nlohmann::json rows = nlohmann::json::parse(verified.out).at("rows");
  ASSERT_EQ(rows.size(), required.size());  // no feasibility or divergence row either
  for (const auto& row : rows) {
    const std::pair<std::string, std::string> key{row.at("column").get<std::string>(),
                                                  row.at("requirement").get<std::string>()};
    const auto it = required.find(key);
    ASSERT_NE(it, required.end()) << key.first << "/" << key.second;
    seen.insert(key);
    EXPECT_EQ(row.at("required").get<double>(), it->second) << key.first << "/" << key.second;
    EXPECT_TRUE(row.at("pass").get<bool>()) << key.first << "/" << key.second << ": " << row.dump();
  }
  EXPECT_EQ(seen.size(), required.size());

  const auto exported = RunPiezotune("export --gains " + gains + " --model " + model +
                                     " --format c --out " + Quote(dir / "controller.c"));
  EXPECT_EQ(exported.exit_code, 0) << exported.err;
  EXPECT_TRUE(fs::exists(dir / "controller.c"));
  EXPECT_TRUE(fs::exists(dir / "controller.h"));
}

}  // namespace
}  // namespace piezotune
