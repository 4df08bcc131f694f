// The bad-input corpus: every case in cases.json through the real binary.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "../test_support.hpp"

namespace piezotune {
namespace {

using namespace testing_support;

const std::string kCorpus = std::string(PIEZOTUNE_SOURCE_DIR) + "/tests/bad_input";

std::string Substitute(std::string text, const std::string& key, const std::string& value) {
  for (auto pos = text.find(key); pos != std::string::npos;
       pos = text.find(key, pos + value.size()))
    text.replace(pos, key.size(), value);
  return text;
}

class BadInputTest : public ::testing::TestWithParam<nlohmann::json> {};

TEST_P(BadInputTest, OneLineNamingTheProblemAndNoOutput) {
  const nlohmann::json& c = GetParam();
  const TempDir dir;
  const auto out = dir / "output";
  std::string command = c["command"];
  command = Substitute(command, "{file}", kCorpus + "/" + c["file"].get<std::string>());
  command = Substitute(command, "{data}", std::string(PIEZOTUNE_SOURCE_DIR) + "/data");
  command = Substitute(command, "{out}", out.string());
  const auto r = RunPiezotune(command);
  EXPECT_EQ(r.exit_code, c.value("exit", 2)) << command << "\n" << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  for (const auto& expect : c["expect"])
    EXPECT_THAT(r.err, ::testing::HasSubstr(expect.get<std::string>()));
  EXPECT_FALSE(std::filesystem::exists(out)) << "a failed run wrote " << out;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

// A bad CSV must not get as far as an output either: the same files go to `identify
// --out`, which writes a model. No file appears where there was none (not even a
// temporary), and a model already at the target is left byte for byte.
class BadRecordTest : public ::testing::TestWithParam<nlohmann::json> {};

TEST_P(BadRecordTest, GivenToACommandThatWritesLeavesNoFileAndTheTargetUnchanged) {
  const nlohmann::json& c = GetParam();
  const std::string file = c["file"];
  const std::string data = kCorpus + "/" + file;
  for (const bool target_exists : {false, true}) {
    SCOPED_TRACE(target_exists ? "target exists" : "no target");
    const TempDir dir;
    const auto out = dir / "model.json";
    const std::string previous =
        ReadText(std::string(PIEZOTUNE_SOURCE_DIR) + "/data/paper_model.json");
    if (target_exists) WriteText(out, previous);
    const auto r = RunPiezotune("identify --data " + data + " --out " + out.string());
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    for (const auto& expect : c["expect"])
      EXPECT_THAT(r.err, ::testing::HasSubstr(expect.get<std::string>()));
    std::vector<std::string> left;
    for (const auto& entry : std::filesystem::directory_iterator(dir.path()))
      left.push_back(entry.path().filename());
    EXPECT_EQ(left,
              target_exists ? std::vector<std::string>{"model.json"} : std::vector<std::string>{});
    if (target_exists) {
      EXPECT_EQ(ReadText(out), previous);
    }
  }
}

std::vector<nlohmann::json> Cases() {
  const auto manifest = nlohmann::json::parse(ReadText(kCorpus + "/cases.json"));
  return std::vector<nlohmann::json>(manifest["cases"].begin(), manifest["cases"].end());
}

std::string CaseName(const ::testing::TestParamInfo<nlohmann::json>& info) {
  std::string name = info.param["file"];
  for (char& ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return name;
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadInputTest, ::testing::ValuesIn(Cases()), CaseName);

std::vector<nlohmann::json> CsvCases() {
  std::vector<nlohmann::json> csv;
  for (const auto& c : Cases())
    if (c["file"].get<std::string>().rfind("csv/", 0) == 0) csv.push_back(c);
  return csv;
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadRecordTest, ::testing::ValuesIn(CsvCases()), CaseName);

TEST(BadInputCorpusTest, CountsEveryFileOnce) {
  // Every corpus file is used by exactly one case, so nothing is left untested.
  std::set<std::string> used;
  for (const auto& c : Cases())
    EXPECT_TRUE(used.insert(c["file"].get<std::string>()).second) << c["file"];
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(kCorpus))
    if (entry.is_regular_file() &&
        (entry.path().extension() == ".csv" || entry.path().parent_path().filename() == "json"))
      ++files;
  EXPECT_EQ(files, used.size());
}

// BOM, CRLF, semicolons with decimal commas and tabs are lab-file shapes, not errors:
// each reads to the same numbers as the plain file, so `validate` prints the same scores.
TEST(AcceptedShapesTest, BomCrlfSemicolonsAndTabsScoreLikeThePlainFile) {
  const TempDir dir;
  std::vector<std::vector<std::string>> rows;
  for (int i = 0; i < 500; ++i) {
    char t[32], u[32], y[32];
    const double volts = 5.0 * std::sin(2.0 * 3.14159265358979323846 * 20.0 * 1e-4 * i);
    std::snprintf(t, sizeof t, "%.4f", 1e-4 * i);
    std::snprintf(u, sizeof u, "%.6f", volts);
    std::snprintf(y, sizeof y, "%.6e", 1.1e-6 * volts);
    rows.push_back({t, u, y});
  }
  auto write = [&](const std::string& name, const std::string& prefix, const std::string& separator,
                   const std::string& newline, bool decimal_comma) {
    std::string text = prefix + "t_s" + separator + "u_V" + separator + "y_m" + newline;
    for (const auto& row : rows) {
      for (std::size_t c = 0; c < row.size(); ++c) {
        std::string cell = row[c];
        if (decimal_comma) std::replace(cell.begin(), cell.end(), '.', ',');
        text += (c ? separator : "") + cell;
      }
      text += newline;
    }
    WriteText(dir / name, text);
    return dir / name;
  };
  const std::string model = std::string(PIEZOTUNE_SOURCE_DIR) + "/data/paper_model.json";
  auto scores = [&](const std::filesystem::path& file) {
    const auto r = RunPiezotune("validate --model " + model + " --data " + file.string());
    EXPECT_EQ(r.exit_code, 0) << file << ": " << r.err;
    auto doc = nlohmann::json::parse(r.out.empty() ? "{}" : r.out);
    doc.erase("file");
    return doc;
  };
  const nlohmann::json plain = scores(write("plain.csv", "", ",", "\n", false));
  ASSERT_EQ(plain.at("samples").get<int>(), 500);
  EXPECT_EQ(scores(write("bom_crlf.csv", "\xEF\xBB\xBF", ",", "\r\n", false)), plain);
  EXPECT_EQ(scores(write("semicolons.csv", "", ";", "\n", true)), plain);
  EXPECT_EQ(scores(write("tabs.tsv", "\xEF\xBB\xBF", "\t", "\r\n", false)), plain);
}

// A 10-million-row record (300 MB of text): `validate` reads and scores all of it, and
// the same file with a NaN in its last row is refused naming that line. Peak memory is
// bounded by the numeric data (3 columns of doubles), not by the text.
TEST(LargeFileTest, TenMillionRowsFinishWithBoundedMemoryAndALastRowErrorNamesItsLine) {
  constexpr long kRows = 10'000'000;
  const TempDir dir;
  const auto file = dir / "long_record.csv";
  {
    std::FILE* out = std::fopen(file.c_str(), "wb");
    ASSERT_NE(out, nullptr);
    std::fputs("t_us,u_V,y_m\n", out);
    const double w = 2.0 * 3.14159265358979323846 * 1.0;  // 1 Hz, sampled at 50 kHz
    for (long i = 0; i < kRows; ++i) {
      const double u = 5.0 * std::sin(w * 2e-5 * static_cast<double>(i));
      std::fprintf(out, "%ld,%.6g,%.6g\n", 20 * i, u, 1.0e-6 * u);
    }
    ASSERT_EQ(std::fclose(out), 0);
  }
  const double numeric_mib = 3.0 * 8.0 * kRows / (1 << 20);
  const auto log = dir / "log.txt";
  const std::string model = std::string(PIEZOTUNE_SOURCE_DIR) + "/data/paper_model.json";

  const ChildOutcome good =
      WaitForChild(SpawnPiezotune({"validate", "--model", model, "--data", file}, log));
  ASSERT_EQ(good.exit_code, 0) << ReadText(log);
  const std::string text = ReadText(log);
  const auto report = nlohmann::json::parse(text.substr(text.find('{')));
  EXPECT_EQ(report.at("samples").get<long>(), kRows);
  EXPECT_EQ(report.at("simulation").at("samples").get<long>(), kRows);
  const double good_mib = good.max_rss_kib / 1024.0;
  std::printf("validate, %ld rows: peak RSS %.0f MiB (numeric data %.0f MiB, text %.0f MiB)\n",
              kRows, good_mib, numeric_mib, std::filesystem::file_size(file) / double(1 << 20));

  {
    std::FILE* out = std::fopen(file.c_str(), "ab");
    ASSERT_NE(out, nullptr);
    std::fprintf(out, "%ld,0,nan\n", 20 * kRows);
    ASSERT_EQ(std::fclose(out), 0);
  }
  const ChildOutcome bad =
      WaitForChild(SpawnPiezotune({"validate", "--model", model, "--data", file}, log));
  EXPECT_EQ(bad.exit_code, 2);
  const std::string error = ReadText(log);
  EXPECT_EQ(std::count(error.begin(), error.end(), '\n'), 1) << error;
  EXPECT_THAT(error, ::testing::HasSubstr(file.string() + ": line 10000002"));
  EXPECT_THAT(error, ::testing::HasSubstr("y_m"));
  const double bad_mib = bad.max_rss_kib / 1024.0;
  std::printf("validate, NaN in row %ld: peak RSS %.0f MiB\n", kRows + 1, bad_mib);
  if (kUnderSanitizer)
    GTEST_SKIP() << "memory bound not checked under a sanitizer (shadow memory, quarantine)";
  // The record (t, u, y) and the two model outputs of the same length, plus slack.
  EXPECT_LT(good_mib, 2.5 * numeric_mib);
  EXPECT_LT(bad_mib, 2.5 * numeric_mib);
}

}  // namespace
}  // namespace piezotune
