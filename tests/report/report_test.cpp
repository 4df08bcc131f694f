#include "piezotune/report/report.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <regex>

#include "../test_support.hpp"
#include "piezotune/report/html.hpp"
#include "piezotune/report/plot.hpp"
#include "piezotune/sim/batch.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune::report {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using namespace testing_support;

// An open-loop record of `plant` under a +-10 V, 1 Hz sine sampled at 0.1 ms, 1 s.
Record MakeRecord(const PlantParameters& plant) {
  Trace trace;
  EXPECT_FALSE(
      SimulateScenario(
          OpenLoopScenario(plant, ParseSignal("sine:amplitude=10,frequency=1", "test"), 1e-4, 1.0),
          &trace)
          .diverged);
  Record r = RecordFromTrace(trace, "generated.csv", 1e-4);
  r.y = trace.x;  // noise-free: the true deflection
  return r;
}

TEST(CompareRecordTest, TheModelExplainsItsOwnRecordExactlyAndRecoversAnOffset) {
  const PlantParameters model;  // the paper's plant
  Record record = MakeRecord(model);
  constexpr double kOffset = 2e-6;  // [m]
  for (double& y : record.y) y += kOffset;
  const RecordComparison c = CompareRecord(model, record);
  ASSERT_FALSE(c.diverged);
  ASSERT_EQ(c.y_hat.size(), record.size());
  // Same equations, same input samples (the spline passes through them): only rounding
  // of the offset's mean separates the two, far below a nanometre.
  constexpr double kRoundoff = 1e-15;  // [m]
  EXPECT_NEAR(c.offset, kOffset, kRoundoff);
  EXPECT_LT(c.rmse, kRoundoff);
  EXPECT_GT(c.fit_percent, 100.0 - 1e-6);
}

TEST(CompareRecordTest, AWrongModelScoresWorse) {
  const PlantParameters truth;
  PlantParameters wrong = truth;
  wrong.dp *= 1.1;  // 10% too much piezoelectric gain
  const Record record = MakeRecord(truth);
  const RecordComparison c = CompareRecord(wrong, record);
  ASSERT_FALSE(c.diverged);
  EXPECT_LT(c.fit_percent, 95.0);
  EXPECT_GT(c.fit_percent, 50.0);
  EXPECT_GT(c.rmse, 1e-6);  // about 10% of a ~50 um deflection, less the offset's help
}

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(BuildReportTest, SelfContainedPageWithEveryPlotAndTheSimulatorsNumbers) {
  if (!GnuplotAvailable())
    GTEST_SKIP() << "gnuplot not installed (scripts/install_deps.sh installs it)";
  ReportInputs in;
  in.model_path = DataFile("paper_model.json");
  in.model = ReadModelFile(in.model_path);
  in.gains_path = DataFile("paper_table2.json");
  in.gains = ReadGainTable(in.gains_path);
  in.records.push_back(MakeRecord(in.model.parameters));
  in.spec_path = "spec.json";
  in.verification = VerifyResult{};
  in.verification->rows.push_back(
      {"10Hz", "max_error_percent", "<=", "%", 2.0, 225.0, -223.0, false});
  ReportOptions options;
  options.progress.mode = ProgressMode::kSilent;
  const std::string html = BuildReport(in, options);

  EXPECT_THAT(html,
              HasSubstr("Verification against spec.json: <span class=\"fail\">FAILED</span>"));
  EXPECT_THAT(html,
              HasSubstr("<td>10Hz</td><td>max_error_percent</td><td>&lt;= 2 %</td><td>225 %</td>"));
  // 1 model loop + 3 per record (output, residual, loop) + 7 per column (tracking,
  // error, voltage, two observer plots, step, sweep).
  const std::size_t plots = 1 + 3 * in.records.size() + 7 * in.gains->columns.size();
  EXPECT_EQ(Count(html, "<svg"), plots);
  EXPECT_EQ(Count(html, "<figure class=\"plot\""), plots);
  EXPECT_THAT(html, HasSubstr("data-plots=\"" + std::to_string(plots) + "\""));
  EXPECT_THAT(html, Not(HasSubstr("@@PIEZOTUNE_PLOT")));
  // Offline: no scripts, no linked resources, and no URL other than SVG's namespaces.
  EXPECT_THAT(html, Not(HasSubstr("<script")));
  EXPECT_THAT(html, Not(HasSubstr("<link")));
  EXPECT_THAT(html, Not(HasSubstr("src=")));
  const std::regex url(R"(https?://(?!www\.w3\.org/))");
  EXPECT_FALSE(std::regex_search(html, url));

  // The page shows what the simulator computes for the same scenarios.
  for (const GainColumn& column : in.gains->columns) {
    const Scenario s = ScenarioForColumn(in.model.parameters, *in.gains, column);
    const ScenarioResult r = SimulateScenario(s);
    EXPECT_THAT(html, HasSubstr(FormatValue(r.metrics.max_error_percent, 3) + " %)"))
        << column.name;
    std::vector<double> f, g;
    std::vector<Scenario> sweep;
    for (const Signal& sine : ExpandSweep(ParseSignal(options.sweep, "test"))) {
      Scenario k = s;
      k.reference = sine;
      k.duration = DefaultDuration(sine);
      sweep.push_back(k);
      f.push_back(sine.frequency);
    }
    for (const ScenarioResult& k : RunBatch(sweep))
      g.push_back(k.diverged ? kNotMeasured : k.metrics.fundamental_gain);
    EXPECT_THAT(html, HasSubstr("Bandwidth (first crossing of −3 dB): " +
                                FormatScaled(BandwidthFromSweep(f, g), 1.0, "Hz")))
        << column.name;
  }
  EXPECT_THAT(html, HasSubstr("Column 30Hz"));
  EXPECT_THAT(html, HasSubstr(">+U<"));  // the voltage limit lines are in the legends
  EXPECT_THAT(html, HasSubstr(">−3 dB<"));
  EXPECT_THAT(html, HasSubstr("settled: "));
  EXPECT_THAT(html, HasSubstr("resonance 1/(2π√a)</td><td>2394 Hz"));
}

TEST(BuildReportTest, ModelOnlyReportHasTheLoopAndNoClosedLoopSections) {
  if (!GnuplotAvailable())
    GTEST_SKIP() << "gnuplot not installed (scripts/install_deps.sh installs it)";
  ReportInputs in;
  in.model_path = DataFile("paper_model.json");
  in.model = ReadModelFile(in.model_path);
  in.model.covariance.names = {"a", "b"};
  in.model.covariance.matrix = {{4e-22, -1.9e-17}, {-1.9e-17, 1e-12}};  // r = -0.95
  ReportOptions options;
  options.progress.mode = ProgressMode::kSilent;
  const std::string html = BuildReport(in, options);
  EXPECT_EQ(Count(html, "<svg"), 1u);
  EXPECT_THAT(html, Not(HasSubstr("id=\"gains\"")));
  EXPECT_THAT(html, HasSubstr("<b>-0.95</b>"));    // strong correlation in bold
  EXPECT_THAT(html, HasSubstr("<td>2e-11</td>"));  // std error of a = sqrt(4e-22)
}

}  // namespace
}  // namespace piezotune::report
