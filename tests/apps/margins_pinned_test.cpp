// The paper spec's margins pinned through `verify`, not through the margin code: `tune`
// of data/paper_spec.json, `verify --margins --json` on the fresh table, then for every
// column and margin the setting at the margin and at its first failing grid point written
// into the spec's own JSON (delays + e; actuator_gain x 10^(dB/20); the box's percent x s;
// the sensor's noise_std), each an ordinary spec that plain `verify` checks on that column
// alone: at the margin every row of the column passes, one grid step beyond some row fails.
// CTest label `headline` (~1 min of tuning, then about 40 one-column verifies).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "../cli_support.hpp"
#include "../test_support.hpp"

namespace piezotune {
namespace {

using namespace testing_support;

const std::string kModel = DataFile("paper_model.json");

// The spec with the setting of margin `kind` at `value`, the arithmetic of the grid
// (docs/robust-tuning.md "Margins"), and only the reference `column`.
nlohmann::json SettingSpec(nlohmann::json spec, const std::string& column, const std::string& kind,
                           double value) {
  nlohmann::json& m = spec["measurement"];
  if (kind == "delay") {
    if (m["delay"].is_array()) {
      for (auto& d : m["delay"]) d = d.get<int>() + static_cast<int>(value);
    } else {
      m["delay"] = m.value("delay", 0) + static_cast<int>(value);
    }
  } else if (kind == "gain_low" || kind == "gain_high") {
    spec["actuator_gain"] = spec.value("actuator_gain", 1.0) * std::pow(10.0, value / 20.0);
  } else if (kind == "uncertainty") {
    nlohmann::json& r = spec["robustness"];
    if (r["kind"] == "box") r["percent"] = r["percent"].get<double>() * value;
    if (r["kind"] == "covariance") r["scale"] = r.value("scale", 1.0) * value;
  } else {
    m["noise_std"] = value;
  }
  nlohmann::json only = nlohmann::json::array();
  for (const auto& reference : spec["references"])
    if (reference["name"] == column) only.push_back(reference);
  spec["references"] = only;
  return spec;
}

// verify of the one-column table on `spec`: the column's rows that fail.
std::vector<std::string> FailingRows(const TempDir& dir, const std::string& table,
                                     const nlohmann::json& spec, const std::string& what) {
  const auto file = dir / "setting.json";
  WriteText(file, spec.dump(2));
  const auto r = RunPiezotune("verify --json --quiet --model " + kModel + " --gains " +
                              Quote(table) + " --spec " + Quote(file));
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << what << "\n" << r.err;
  std::vector<std::string> failing;
  if (r.exit_code != 0 && r.exit_code != 1) return {"(verify refused)"};
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["rows"].empty()) << what;
  for (const auto& row : j["rows"])
    if (!row["pass"].get<bool>()) failing.push_back(row["requirement"].get<std::string>());
  EXPECT_EQ(j["pass"].get<bool>(), failing.empty()) << what;
  return failing;
}

TEST(MarginsPinnedTest, ThePaperSpecsMarginsHoldAtTheMarginAndFailOneGridStepBeyond) {
  const TempDir dir;
  const std::string spec_file = DataFile("paper_spec.json");
  const auto gains = dir / "gains.json";
  auto r = RunPiezotune("tune --quiet --model " + kModel + " --spec " + spec_file + " --out " +
                        Quote(gains));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunPiezotune("verify --margins --json --quiet --model " + kModel + " --gains " +
                   Quote(gains) + " --spec " + spec_file);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json margins = nlohmann::json::parse(r.out)["margins"];
  const nlohmann::json spec = nlohmann::json::parse(ReadText(spec_file));
  ASSERT_EQ(margins.size(), spec["references"].size());
  int pinned = 0, beyond = 0;
  for (const auto& [column, of] : margins.items()) {
    const std::string table = (dir / (column + ".json")).string();
    r = RunPiezotune("export --gains " + Quote(gains) + " --format json --column " + column +
                     " --out " + Quote(table));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const std::string kind : {"delay", "gain_low", "gain_high", "uncertainty", "noise"}) {
      const nlohmann::json& m = of[kind];
      ASSERT_TRUE(m["applies"].get<bool>()) << column << " " << kind;
      const std::string what = column + " " + kind;
      if (m["margin"].is_number()) {
        const double at = m["margin"].get<double>();
        EXPECT_THAT(FailingRows(dir, table, SettingSpec(spec, column, kind, at), what),
                    ::testing::IsEmpty())
            << what << " at its margin " << at;
        ++pinned;
      }
      if (m["first_failure"].is_number()) {
        const double at = m["first_failure"].get<double>();
        EXPECT_THAT(FailingRows(dir, table, SettingSpec(spec, column, kind, at), what),
                    ::testing::Not(::testing::IsEmpty()))
            << what << " one grid step beyond its margin, at " << at;
        ++beyond;
      }
    }
  }
  // The paper spec's table has all four margins (both gain sides) of every column, each
  // inside its grid.
  EXPECT_EQ(pinned, 20);
  EXPECT_EQ(beyond, 20);
}

}  // namespace
}  // namespace piezotune
