#include "piezotune/tuning/gain_table_export.hpp"

#include <gtest/gtest.h>

#include "../test_support.hpp"
#include "small_spec.hpp"

namespace piezotune {
namespace {

using testing_support::PaperModel;
using testing_support::SmallSpec;
using testing_support::TempDir;

TEST(MakeGainTableTest, WritesTheWinnerWithItsMetricsAndReadsBack) {
  const TuningSpec spec = SmallSpec();
  const TuneResult result = Tune(spec, PaperModel(), "m.json");
  ASSERT_TRUE(result.feasible);
  const GainTable table = MakeGainTable(spec, "m.json", "abc", result);
  const TempDir dir;
  WriteGainTable(dir / "gains.json", table);
  const GainTable back = ReadGainTable(dir / "gains.json");
  ASSERT_EQ(back.columns.size(), 2u);
  EXPECT_TRUE(back.complete);
  EXPECT_EQ(back.model_sha256, "abc");
  EXPECT_EQ(back.seed, spec.seed);
  EXPECT_EQ(VariantToJson(back.variant), VariantToJson(spec.variant));
  for (std::size_t c = 0; c < 2; ++c) {
    EXPECT_EQ(back.columns[c].name, spec.columns[c].name);
    EXPECT_EQ(GainSetToJson(back.columns[c].gains),
              GainSetToJson(result.variants[0].columns[c].gains));
    EXPECT_EQ(back.columns[c].metrics.at("reference").at("worst_error_percent").get<double>(),
              result.variants[0].assessments[c].reference.worst_error_percent);
  }
  // The settings reproduce the run: the spec itself.
  EXPECT_EQ(back.settings.at("spec"), SpecToJson(spec));
}

TEST(MakeGainTableTest, ColumnsWithoutFeasibleGainsAreLeftOutAndListed) {
  const TuningSpec spec = SmallSpec();
  TuneResult result = Tune(spec, PaperModel(), "m.json");
  result.variants[0].columns[1].feasible = false;  // as when interrupted before a feasible point
  result.complete = false;
  const GainTable table = MakeGainTable(spec, "m.json", "", result);
  ASSERT_EQ(table.columns.size(), 1u);
  EXPECT_EQ(table.columns[0].name, "30Hz");
  EXPECT_FALSE(table.complete);
  EXPECT_EQ(table.settings.at("columns_without_feasible_gains"), nlohmann::json::array({"step"}));
}

}  // namespace
}  // namespace piezotune
