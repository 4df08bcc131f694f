// The seed paper's Table 2 gains, simulated per docs/design.md "Reference numbers", against the
// errors an independent implementation measured. They are a baseline, not a target: the published
// gains do not meet the published < 1% claim, and this test pins that our simulator
// agrees with the independent one about it.
#include <gtest/gtest.h>

#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/sim/batch.hpp"

namespace piezotune {
namespace {

struct Band {
  const char* column;
  double low, high;  // steady-state max error [% of 50 um]
};

std::vector<double> SimulateTable(double sample_time, int substeps) {
  const ModelFile model = ReadModelFile(PIEZOTUNE_SOURCE_DIR "/data/paper_model.json");
  const GainTable table = ReadGainTable(PIEZOTUNE_SOURCE_DIR "/data/paper_table2.json");
  std::vector<Scenario> batch;
  for (const auto& column : table.columns) {
    Scenario s = ScenarioForColumn(model.parameters, table, column);
    s.sample_time = sample_time;
    s.variant.substeps = substeps;
    batch.push_back(s);
  }
  std::vector<double> errors;
  for (const auto& r : RunBatch(batch)) errors.push_back(r.metrics.max_error_percent);
  return errors;
}

// docs/design.md "Reference numbers" reports 22-24%, 215-228% and 216% at Ts = 0.2 ms, N = 20.
// These chattering runs depend on rounding: four algebraically identical forms of the Bouc-Wen jump
// (exp or expm1 for the branch, log or log1p for the zero crossing) gave 21.4, 22.2,
// 23.4 and 25.7 % at 1 Hz and 225-229 % at 10 Hz. The bands are that measured spread.
TEST(PaperTable2Test, ReproducesTheIndependentErrorsAtTs200us) {
  const Band bands[] = {{"1Hz", 21.0, 26.0}, {"10Hz", 215.0, 233.0}, {"30Hz", 211.0, 221.0}};
  const auto errors = SimulateTable(2e-4, 20);
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(errors[i], bands[i].low) << bands[i].column;
    EXPECT_LE(errors[i], bands[i].high) << bands[i].column;
  }
}

// docs/design.md "Reference numbers": at Ts = 10 us with N = 1 "still about 32%, 51% and 100%".
TEST(PaperTable2Test, ReproducesTheIndependentErrorsAtTs10us) {
  const Band bands[] = {{"1Hz", 30.0, 34.0}, {"10Hz", 48.0, 54.0}, {"30Hz", 97.0, 103.0}};
  const auto errors = SimulateTable(1e-5, 1);
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(errors[i], bands[i].low) << bands[i].column;
    EXPECT_LE(errors[i], bands[i].high) << bands[i].column;
  }
}

}  // namespace
}  // namespace piezotune
