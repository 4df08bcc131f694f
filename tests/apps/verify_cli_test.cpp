// The `verify` subcommand through the real binary: exit 0 pass, 1 fail, 2 bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "../test_support.hpp"

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using namespace testing_support;

const std::string kModel = DataFile("paper_model.json");
const std::string kTable = DataFile("paper_table2.json");

// A one-column spec in the Table 2 setting with a given error requirement.
std::string LooseSpec(double max_error_percent) {
  return R"({"schema": "piezotune.spec", "version": 1, "sample_time": 2e-4, "saturation": 10,
    "measurement": {"quantization": 0, "noise_std": 0, "delay": 0},
    "references": [{"name": "1Hz", "reference": "sine:amplitude=5e-05,frequency=1",
                    "requirements": {"max_error_percent": )" +
         std::to_string(max_error_percent) + R"(}}],
    "robustness": {"kind": "nominal"}, "requirements": {"max_abs_u": 10},
    "sweep": "sweep:from=1,to=100,points=3,amplitude=5e-05",
    "step_test": "step:height=5e-05,duration=0.05"})";
}

TEST(VerifyCliTest, PaperTable2FailsThePaperSpecNamingTheFailingRows) {
  const std::string spec = DataFile("paper_spec.json");
  const auto r =
      RunPiezotune("verify --model " + kModel + " --gains " + kTable + " --spec " + spec);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  // Table 2 misses the error targets at every frequency (docs/design.md "Reference numbers").
  for (const std::string column : {"1Hz", "10Hz", "30Hz"}) {
    EXPECT_THAT(r.err, HasSubstr(column + "/max_error_percent")) << r.err;
    EXPECT_THAT(r.out,
                ::testing::ContainsRegex(column + " +max_error_percent +<= [0-9.]+ % .* FAIL"));
  }
  EXPECT_THAT(r.err, HasSubstr("piezotune verify: FAIL"));
  EXPECT_THAT(r.out, HasSubstr("column       requirement        required"));
}

TEST(VerifyCliTest, TheTunedTablePassesThePaperSpecWithTheTunersOwnNumbers) {
  // tests/report/data/paper_spec_tuned.json (a version 1 gain table) is what `tune` made
  // for tests/report/data/paper_spec_v1.json (see the README beside it); its metrics are
  // the tuner's assessment.
  const std::string data = std::string(PIEZOTUNE_SOURCE_DIR) + "/tests/report/data/";
  const std::string tuned = data + "paper_spec_tuned.json";
  const auto r = RunPiezotune("verify --json --model " + kModel + " --gains " + tuned + " --spec " +
                              data + "paper_spec_v1.json");
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_THAT(r.err, HasSubstr("piezotune verify: PASS"));
  EXPECT_THAT(r.err,
              HasSubstr("9 of 9 rows pass (worst case over 17 plants x 1 delay x 1 noise seed"));
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["pass"]);
  // Row by row, verify's worst case is the number the tuner stored: both come from the
  // same assessment of the same seeded robust set. The stored table was made by an
  // earlier build; rounding-level changes in the simulator since then move these
  // saturating, chattering runs by ~1e-13 relative, so the comparison allows 1e-9
  // relative (bit-identity on one build is what tests/tuning's determinism tests show).
  constexpr double kRelative = 1e-9;
  const auto table = nlohmann::json::parse(ReadText(tuned));
  std::size_t compared = 0;
  for (const auto& column : table["columns"])
    for (const auto& stored : column["metrics"]["requirements"])
      for (const auto& row : j["rows"])
        if (row["column"] == column["name"] && row["requirement"] == stored["name"]) {
          if (stored["achieved"].is_number() && row["achieved"].is_number()) {
            const double achieved = row["achieved"], expected = stored["achieved"];
            EXPECT_NEAR(achieved, expected, kRelative * std::abs(expected))
                << row["column"] << "/" << row["requirement"];
          } else {
            EXPECT_EQ(row["achieved"], stored["achieved"])
                << row["column"] << "/" << row["requirement"];
          }
          EXPECT_EQ(row["required"], stored["required"]);
          ++compared;
        }
  EXPECT_EQ(compared, 9u);
}

TEST(VerifyCliTest, PassesWhenEveryRequirementHoldsAndPrintsJson) {
  const TempDir dir;
  WriteText(dir / "loose.json", LooseSpec(30));  // Table 2 at 1 Hz reaches about 23 %
  WriteText(dir / "tight.json", LooseSpec(5));
  const std::string table = "--gains " + kTable;
  // Only the 1 Hz column: the spec knows no other.
  const auto one = dir / "one.json";
  auto r = RunPiezotune("export " + table + " --format json --column 1Hz --out " + one.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunPiezotune("verify --model " + kModel + " --gains " + one.string() + " --spec " +
                   (dir / "loose.json").string());
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_THAT(r.err, HasSubstr("piezotune verify: PASS"));
  EXPECT_THAT(r.err, HasSubstr("2 of 2 rows pass"));
  EXPECT_THAT(r.out, Not(HasSubstr("FAIL")));

  r = RunPiezotune("verify --json --quiet --model " + kModel + " --gains " + one.string() +
                   " --spec " + (dir / "tight.json").string());
  EXPECT_EQ(r.exit_code, 1);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["pass"]);
  EXPECT_EQ(j["failing"], nlohmann::json::array({"1Hz/max_error_percent"}));
  EXPECT_EQ(j["rows"][0]["required"], 5.0);
  EXPECT_GT(j["rows"][0]["achieved"].get<double>(), 20.0);
  EXPECT_THAT(r.err, Not(HasSubstr("verify: 1/1")));  // --quiet: no progress line
}

TEST(VerifyCliTest, BadInputIsExitCode2) {
  const TempDir dir;
  WriteText(dir / "loose.json", LooseSpec(30));
  // The full Table 2 has 10Hz and 30Hz columns the one-column spec does not know.
  auto r = RunPiezotune("verify --model " + kModel + " --gains " + kTable + " --spec " +
                        (dir / "loose.json").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("no reference named '10Hz'"));
  WriteText(dir / "wrong.json", R"({"schema": "piezotune.gains", "version": 1})");
  r = RunPiezotune("verify --model " + kModel + " --gains " + kTable + " --spec " +
                   (dir / "wrong.json").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("wrong.json: /schema"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  r = RunPiezotune("verify --model " + kModel + " --gains " + kTable + " --spec " +
                   (dir / "absent.json").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("absent.json"));
  r = RunPiezotune("verify --model " + kModel + " --gains " + kTable);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--spec"));
}

}  // namespace
}  // namespace piezotune
