// The `report` subcommand through the real binary.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <regex>

#include "../test_support.hpp"

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using namespace testing_support;

const std::string kModel = DataFile("paper_model.json");
const std::string kTable = DataFile("paper_table2.json");

bool HaveGnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

TEST(ReportCliTest, WritesOneHtmlFileFromModelGainsAndData) {
  if (!HaveGnuplot()) GTEST_SKIP() << "gnuplot not installed (scripts/install_deps.sh installs it)";
  const TempDir dir;
  const auto record = dir / "sine.csv";
  auto r =
      RunPiezotune("generate --model " + kModel +
                   " --experiment sine:amplitude=10,frequency=2,duration=1 "
                   "--sample-time 1e-4 --quantization 50e-9 --noise-std 20e-9 --seed 5 --out " +
                   record.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto out = dir / "report.html";
  r = RunPiezotune("report --model " + kModel + " --gains " + kTable + " --data " +
                   record.string() + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "");  // results go to the file, progress to stderr
  EXPECT_THAT(r.err, HasSubstr("report: 11/11 (100%)"));  // plain lines: stderr is not a terminal
  EXPECT_THAT(r.err, HasSubstr("wrote " + out.string()));
  const std::string html = ReadText(out);
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_THAT(html, HasSubstr("sine.csv: output, measured and simulated"));
  // The record was generated from this very model: the free run explains it to the
  // sensor's noise and quantisation (20 nm, 50 nm over a ~60 um swing): fit above 99.9%.
  std::smatch m;
  const std::regex fit_cell("<td>10000</td><td>0.1 ms</td><td>([0-9.]+)</td>");
  ASSERT_TRUE(std::regex_search(html, m, fit_cell));
  EXPECT_GT(std::stod(m[1]), 99.9);
  EXPECT_LT(std::stod(m[1]), 100.0);  // the noise is there
  EXPECT_THAT(html, HasSubstr("data-plots=\"25\""));

  r = RunPiezotune("report --quiet --model " + kModel + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");  // --quiet: nothing on stderr
}

TEST(ReportCliTest, BadInputIsExitCode2AndNoFile) {
  const TempDir dir;
  const auto out = dir / "report.html";
  WriteText(dir / "bad.csv", "t_s,u_V,y_m\n0,0,0\n0.001,1,x\n");
  auto r = RunPiezotune("report --model " + kModel + " --data " + (dir / "bad.csv").string() +
                        " --out " + out.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("bad.csv: line 3"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  r = RunPiezotune("report --model " + (dir / "missing.json").string() + " --out " + out.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("missing.json"));
  r = RunPiezotune("report --model " + kModel);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--out"));
  EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace
}  // namespace piezotune
