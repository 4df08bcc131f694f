// identify --split-check on synthetic records: quiet when one plant made the
// records, a warning naming the parameter when the plant changes halfway.
#include "piezotune/identification/split_check.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "generated_records.hpp"

namespace piezotune::identification {
namespace {

using testing::GenerateAdcRecord;
using ::testing::HasSubstr;

std::vector<Record> PaperRecords() {
  const PlantParameters p;
  return {GenerateAdcRecord(p, "step:height=4,time=0.001", 2e-5, 0.02, 11),
          GenerateAdcRecord(p, "sine:amplitude=9,frequency=0.5", 1e-3, 4.0, 12)};
}

const SplitParameter& Find(const SplitCheck& c, const std::string& name) {
  for (const SplitParameter& p : c.parameters)
    if (p.name == name) return p;
  throw std::runtime_error("no parameter " + name);
}

TEST(SplitCheckTest, RecordsOfOnePlantAreStable) {
  const std::vector<Record> records = PaperRecords();
  IdentificationOptions o;
  o.max_delay = 1;
  const IdentificationResult full = Identify(records, {}, o);
  const SplitCheck check = CheckSplit(records, o, full);
  EXPECT_EQ(check.parameters.size(), 6u);
  EXPECT_TRUE(check.warnings.empty()) << FormatSplitCheck(check);
  EXPECT_EQ(check.first_delay, 0);
  EXPECT_EQ(check.second_delay, 0);
  // The second halves start mid-record, not at rest: their fit is as good as the first's.
  for (const SplitParameter& p : check.parameters) {
    EXPECT_TRUE(std::isfinite(p.first_std_error) && std::isfinite(p.second_std_error)) << p.name;
    EXPECT_TRUE(std::isfinite(p.first_std_error_white) && std::isfinite(p.second_std_error_white))
        << p.name;
    EXPECT_LE(p.spread_percent, p.allowed_percent) << p.name;
  }
}

// The sensor's gain drifts by 2 % halfway through the sine (a recalibration, a thermal
// drift): the same as dp and A scaled in the second half.
TEST(SplitCheckTest, AGainThatChangesHalfwayIsFlagged) {
  std::vector<Record> records = PaperRecords();
  Record& sine = records[1];
  for (std::size_t k = sine.size() / 2; k < sine.size(); ++k) sine.y[k] *= 1.02;
  IdentificationOptions o;
  const IdentificationResult full = Identify(records, {}, o);
  const SplitCheck check = CheckSplit(records, o, full);
  const SplitParameter& dp = Find(check, "dp");
  EXPECT_TRUE(dp.exceeds) << FormatSplitCheck(check);
  EXPECT_GT(dp.spread_percent, 0.5);
  ASSERT_FALSE(check.warnings.empty());
  EXPECT_THAT(FormatSplitCheck(check), HasSubstr("MOVES"));
  bool named = false;
  for (const std::string& w : check.warnings) named = named || w.rfind("dp moves ", 0) == 0;
  EXPECT_TRUE(named) << check.warnings.front();
}

}  // namespace
}  // namespace piezotune::identification
