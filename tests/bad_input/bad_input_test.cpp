// The bad-input corpus (issue 6): every case in cases.json through the real binary.
#include <cctype>
#include <filesystem>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../test_support.hpp"

namespace piezotune {
namespace {

using namespace testing_support;

const std::string kCorpus = std::string(PIEZOTUNE_SOURCE_DIR) + "/tests/bad_input";

std::string Substitute(std::string text, const std::string& key, const std::string& value) {
  for (auto pos = text.find(key); pos != std::string::npos; pos = text.find(key, pos + value.size()))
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
  for (const auto& expect : c["expect"]) EXPECT_THAT(r.err, ::testing::HasSubstr(expect.get<std::string>()));
  EXPECT_FALSE(std::filesystem::exists(out)) << "a failed run wrote " << out;
  EXPECT_TRUE(r.out.empty()) << r.out;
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

TEST(BadInputCorpusTest, CountsEveryFileOnce) {
  // Every corpus file is used by exactly one case, so nothing is left untested.
  std::set<std::string> used;
  for (const auto& c : Cases()) EXPECT_TRUE(used.insert(c["file"].get<std::string>()).second) << c["file"];
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(kCorpus))
    if (entry.is_regular_file() && (entry.path().extension() == ".csv" || entry.path().parent_path().filename() == "json")) ++files;
  EXPECT_EQ(files, used.size());
}

}  // namespace
}  // namespace piezotune
