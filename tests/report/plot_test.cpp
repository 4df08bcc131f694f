#include "piezotune/report/plot.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace piezotune::report {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

TEST(DownsampleTest, ShortSeriesAreKeptWhole) {
  const std::vector<double> y = {1, 2, 3};
  EXPECT_EQ(DownsampleIndices(y, 100), (std::vector<std::size_t>{0, 1, 2}));
}

TEST(DownsampleTest, KeepsEndsAndEveryPeakOfAChatteringSignal) {
  // A slow sine with isolated one-sample spikes, as a chattering control voltage has:
  // plain decimation would drop most spikes; min/max buckets must keep all of them.
  const std::size_t n = 100000;
  std::vector<double> y(n);
  for (std::size_t i = 0; i < n; ++i) y[i] = std::sin(2e-4 * static_cast<double>(i));
  const std::vector<std::size_t> spikes = {1234, 40001, 77777, 99990};
  for (const std::size_t s : spikes) y[s] = (s % 2 ? 50.0 : -50.0);
  const std::size_t max_points = 1000;
  const auto keep = DownsampleIndices(y, max_points);
  EXPECT_LE(keep.size(), max_points);
  EXPECT_GT(keep.size(), max_points / 2);
  EXPECT_EQ(keep.front(), 0u);
  EXPECT_EQ(keep.back(), n - 1);
  EXPECT_TRUE(std::is_sorted(keep.begin(), keep.end()));
  for (const std::size_t s : spikes)
    EXPECT_TRUE(std::binary_search(keep.begin(), keep.end(), s)) << "spike at " << s << " dropped";
}

Plot ExamplePlot() {
  Plot p;
  p.title = "step \"response\"";
  p.x_label = "t [ms]";
  p.y_label = "x [µm]";
  p.series.push_back(MakeSeries("x", {0, 1, 2}, {0, 1, std::nan("")}, 100));
  p.horizontal.push_back({10.0, "+U"});
  p.vertical.push_back({1.5, "settled"});
  p.log_x = true;
  return p;
}

TEST(GnuplotScriptTest, InlinesDataAndDescribesAxesAndLines) {
  const std::string script = GnuplotScript({ExamplePlot()}, "/tmp/out");
  EXPECT_THAT(script, HasSubstr("set terminal svg size 620,360"));
  EXPECT_THAT(script, HasSubstr("set output \"/tmp/out/plot_0.svg\""));
  EXPECT_THAT(script, HasSubstr("$d0_0 << EOD\n0 0\n1 1\n2 NaN\nEOD\n"));
  EXPECT_THAT(script, HasSubstr("set title \"step \\\"response\\\"\""));
  EXPECT_THAT(script, HasSubstr("set xlabel \"t [ms]\""));
  EXPECT_THAT(script, HasSubstr("set logscale x"));
  EXPECT_THAT(script, HasSubstr("(10) with lines"));
  EXPECT_THAT(script,
              HasSubstr("set arrow 1 from first 1.5, graph 0 to first 1.5, graph 1 nohead"));
}

TEST(RenderSvgTest, OneSvgPerPlotWithPrefixedIds) {
  if (!GnuplotAvailable())
    GTEST_SKIP() << "gnuplot not installed (scripts/install_deps.sh installs it)";
  Plot second = ExamplePlot();
  second.title = "second";
  second.log_x = false;
  const auto svgs = RenderSvg({ExamplePlot(), second});
  ASSERT_EQ(svgs.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(svgs[i].rfind("<svg", 0), 0u);
    EXPECT_THAT(svgs[i], HasSubstr("width=\"620\" height=\"360\""));
    const std::string prefix = "p" + std::to_string(i) + "_";
    EXPECT_THAT(svgs[i], HasSubstr("id='" + prefix + "gpDot'"));
    EXPECT_THAT(svgs[i], Not(HasSubstr("id='gpDot'")));
    EXPECT_THAT(svgs[i], Not(HasSubstr("href='#gp")));  // every reference follows its id
    EXPECT_THAT(svgs[i], Not(HasSubstr("<?xml")));
  }
  EXPECT_THAT(svgs[0], HasSubstr("<title>step \"response\"</title>"));
  EXPECT_THAT(svgs[1], HasSubstr("<title>second</title>"));
  EXPECT_THAT(svgs[1], HasSubstr("settled"));  // the legend of the vertical line
}

}  // namespace
}  // namespace piezotune::report
