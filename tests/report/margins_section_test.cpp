// The report's Margins section: what it draws and says of each margin, from the margins
// verify computed, and `report --margins` through the real binary.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../cli_support.hpp"
#include "../test_support.hpp"
#include "piezotune/internal/report/page.hpp"

namespace piezotune::report {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using namespace testing_support;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

MarginCause Point(const std::string& requirement, double achieved, double required,
                  const std::string& plant) {
  MarginCause p;
  p.requirement = requirement;
  p.achieved = achieved;
  p.required = required;
  p.plant = plant;
  return p;
}

Margin MakeMargin(MarginKind kind, double margin, double failure) {
  Margin m;
  m.kind = kind;
  m.margin = margin;
  m.failure = failure;
  return m;
}

// A column with each case the section must tell apart: a margin above its requirement
// (delay), none (gain low), beyond the grid (gain high), one that does not apply
// (uncertainty), and one short of its requirement (noise).
VerifyResult Example() {
  ColumnMargins c;
  c.column = "10Hz";
  c.noise_std = 2e-8;
  c.runs = 120;
  Margin delay = MakeMargin(MarginKind::kDelay, 2, 3);
  delay.limit = Point("max_error_percent", 4.01, 2, "corner dp+10%, delay 1");
  delay.stability_searched = true;
  delay.unstable = 3;
  delay.unstable_cause = {"diverged_runs", "nominal", kNaN, kNaN};
  Margin low = MakeMargin(MarginKind::kGainLow, kNaN, 0);
  low.limit = Point("max_abs_u", 10.4, 10, "nominal");
  low.stability_searched = true;
  Margin high = MakeMargin(MarginKind::kGainHigh, 20, kNaN);
  high.beyond_grid = true;
  high.stability_searched = true;
  Margin uncertainty = MakeMargin(MarginKind::kUncertainty, kNaN, kNaN);
  uncertainty.applies = false;
  Margin noise = MakeMargin(MarginKind::kNoise, 1.6e-7, 1.9e-7);
  noise.limit = Point("max_error_percent", 2.2, 2, "corner A-10%");
  c.margins = {delay, low, high, uncertainty, noise};
  VerifyResult v;
  VerifyRow delay_row{"10Hz", "min_delay_margin_samples", ">=", "samples", 1, 2, 1, true};
  delay_row.limited_by = "corner dp+10%, delay 1";
  VerifyRow noise_row{"10Hz", "min_noise_std", ">=", "m", 2e-7, 1.6e-7, -4e-8, false};
  v.rows = {delay_row, noise_row};
  v.margins = {c};
  return v;
}

TEST(MarginsSectionTest, OnePanelPerMarginWithTheRequirementsLineAndWhatLimitsIt) {
  detail::Page page;
  detail::MarginsSection(page, Example());
  const std::string html = page.html.str();
  ASSERT_EQ(page.plots().size(), 1u);
  const Plot& chart = page.plots()[0];
  EXPECT_EQ(chart.title, "10Hz: margins");
  ASSERT_EQ(chart.panels.size(), 5u);

  const Plot& delay = chart.panels[0];
  EXPECT_EQ(delay.title, "delay: +2 samples");
  ASSERT_EQ(delay.series.size(), 1u);
  EXPECT_TRUE(delay.series[0].bars);
  EXPECT_EQ(delay.series[0].y, std::vector<double>{2.0});
  EXPECT_EQ(delay.series[0].color, detail::kGreen);  // at or above its requirement
  ASSERT_EQ(delay.horizontal.size(), 3u);
  EXPECT_EQ(delay.horizontal[0].value, 1.0);
  EXPECT_EQ(delay.horizontal[0].title, "required ≥ +1 sample");  // the spec's min_*
  EXPECT_EQ(delay.horizontal[1].title, "fails at +3 samples");
  EXPECT_EQ(delay.horizontal[2].title, "unstable at +3 samples");

  const Plot& low = chart.panels[1];
  EXPECT_EQ(low.title, "gain low: none");  // fails at the spec's own setting: no bar
  EXPECT_TRUE(low.series.empty());
  EXPECT_EQ(low.horizontal[0].title, "spec's setting 0 dB");  // no min_gain_margin_db
  EXPECT_EQ(low.horizontal[1].title, "fails at 0 dB");

  EXPECT_EQ(chart.panels[2].title, "gain high: ≥ +20.0 dB");
  EXPECT_EQ(chart.panels[2].series.at(0).title, "margin (grid's end)");
  EXPECT_EQ(chart.panels[3].title, "uncertainty: does not apply");
  EXPECT_EQ(chart.panels[3].horizontal[0].title, "spec's setting x1.00");

  const Plot& noise = chart.panels[4];
  EXPECT_EQ(noise.y_label, "sensor noise std [nm]");
  EXPECT_NEAR(noise.series.at(0).y.at(0), 160.0, 1e-9);
  EXPECT_EQ(noise.series[0].color, detail::kRed);  // short of its requirement
  EXPECT_EQ(noise.horizontal[0].title, "required ≥ 200 nm");

  // The table: the margin, its line, what fails one grid point beyond it and where.
  EXPECT_THAT(html, HasSubstr("<section id=\"margins\"><h2>Margins</h2>"));
  EXPECT_THAT(html, HasSubstr("<td>delay</td><td>+2 samples</td><td>required ≥ +1 sample</td>"
                              "<td>+3 samples: max_error_percent 4.01 (required 2) at corner "
                              "dp+10%, delay 1</td><td>+3 samples: diverged_runs at nominal</td>"));
  EXPECT_THAT(html, HasSubstr("<td>gain low</td><td><span class=\"fail\">none: fails at the "
                              "spec&#39;s own setting</span></td><td>spec&#39;s setting 0 dB</td>"
                              "<td>0 dB: max_abs_u 10.4 (required 10) at nominal</td>"
                              "<td>stable over the grid</td>"));
  EXPECT_THAT(html, HasSubstr("<td>≥ +20.0 dB (beyond the grid: every point passes)</td>"));
  EXPECT_THAT(html, HasSubstr("<td>does not apply (a nominal robust set)</td>"));
  // The caption says which line is a requirement and which the spec's own setting.
  EXPECT_THAT(html, HasSubstr("The blue line is delay: the spec&#39;s min_delay_margin_samples, "
                              "gain low: the spec&#39;s own setting, gain high: the spec&#39;s "
                              "own setting, uncertainty: the spec&#39;s own setting, noise: the "
                              "spec&#39;s min_noise_std;"));
}

TEST(MarginsSectionTest, NoMarginsNoSection) {
  detail::Page page;
  VerifyResult v = Example();
  v.margins.clear();
  detail::MarginsSection(page, v);
  EXPECT_EQ(page.html.str(), "");
  EXPECT_TRUE(page.plots().empty());
}

TEST(MarginsSectionTest, PanelsAreOneMultiplotOfBars) {
  detail::Page page;
  detail::MarginsSection(page, Example());
  const std::string script = GnuplotScript(page.plots(), "/tmp/out");
  EXPECT_THAT(script, HasSubstr("set multiplot layout 1,5 title \"10Hz: margins\""));
  EXPECT_THAT(script, HasSubstr("$d0_0_0 using 1:2 with boxes fs solid 0.7 noborder"));
  EXPECT_THAT(script, HasSubstr("unset multiplot\nunset output\n"));
  EXPECT_THAT(script, HasSubstr("unset xtics\n"));
}

TEST(MarginsReportCliTest, MarginsNeedAGainTableAndASpec) {
  const TempDir dir;
  const auto out = dir / "report.html";
  ExpectRefused(RunPiezotune("report --model " + Quote(DataFile("paper_model.json")) +
                             " --margins --out " + Quote(out)),
                "piezotune report: error: --margins: needs --gains and --spec (the margins of a "
                "gain table on a spec)",
                "--margins without --gains and --spec");
  EXPECT_FALSE(std::filesystem::exists(out));
}

// The report's margins are verify's: the same column's values as `verify --margins --json`.
TEST(MarginsReportCliTest, TheReportShowsTheMarginsVerifyFinds) {
  if (!GnuplotAvailable())
    GTEST_SKIP() << "gnuplot not installed (scripts/install_deps.sh installs it)";
  const TempDir dir;
  const std::string model = Quote(DataFile("paper_model.json"));
  const std::string spec = Quote(std::string(PIEZOTUNE_SOURCE_DIR) + "/tests/docs/small_spec.json");
  const auto gains = dir / "gains.json", out = dir / "report.html";
  auto r =
      RunPiezotune("tune --quiet --model " + model + " --spec " + spec + " --out " + Quote(gains));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The tuned table in this tiny budget misses the spec; paper_table2.json's 10 Hz gains,
  // its baseline, meet it, so every margin is there to show.
  nlohmann::json table = nlohmann::json::parse(ReadText(gains));
  const nlohmann::json baseline = nlohmann::json::parse(ReadText(DataFile("paper_table2.json")));
  for (const auto& c : baseline.at("columns"))
    if (c.at("name") == "10Hz") table.at("columns").at(0).at("gains") = c.at("gains");
  std::ofstream(gains) << table.dump();
  const std::string inputs = " --model " + model + " --gains " + Quote(gains) + " --spec " + spec;
  r = RunPiezotune("verify --quiet --margins --json" + inputs);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const nlohmann::json delay = nlohmann::json::parse(r.out).at("margins").at("10Hz").at("delay");
  r = RunPiezotune("report --quiet --margins" + inputs + " --out " + Quote(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = ReadText(out);
  EXPECT_THAT(html, HasSubstr("<a href=\"#margins\">Margins</a>"));
  EXPECT_THAT(html, HasSubstr("<h3 id=\"margins-10Hz\">Column 10Hz</h3>"));
  EXPECT_THAT(html, HasSubstr("<title>10Hz: margins</title>"));
  const std::string margin = delay.at("margin").is_null()
                                 ? "none: fails at the spec&#39;s own setting"
                                 : std::string(delay.at("beyond_grid").get<bool>() ? "≥ " : "") +
                                       (delay.at("margin").get<double>() > 0 ? "+" : "") +
                                       FormatValue(delay.at("margin").get<double>(), 3) + " sample";
  EXPECT_THAT(html, HasSubstr("<td>delay</td><td>" + margin)) << delay.dump();
  // Without --margins (and no margin requirement), no section.
  r = RunPiezotune("report --quiet" + inputs + " --out " + Quote(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(ReadText(out), Not(HasSubstr("id=\"margins\"")));
}

}  // namespace
}  // namespace piezotune::report
