// The headline, end to end (docs/results.md): `piezotune tune` on data/paper_spec.json
// and data/paper_model.json, then the spec's requirements checked against what comes out,
// with the numbers read from the spec file itself, never from a stored result:
//  - `verify --json` on the fresh table: every row's requirement is the spec's number,
//    every row passes;
//  - the nominal plant at delay 0 (a member of the spec's robust set) simulated here
//    through SimulateScenario, with the scenario built from the spec's own text: each
//    column's requirement holds, and the step column's sweep gives its bandwidth.
// CTest label `headline` (docs/reliability.md: `ctest --test-dir build -L headline`); ~30 s of
// tuning.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "../test_support.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/sim/batch.hpp"

namespace piezotune {
namespace {

using namespace testing_support;

// docs/results.md: with the internal model of the period every column meets the paper's
// targets (run.sh's table, harmonics 3: 30 Hz piezotune 2.262 %, the independent numpy
// re-implementation 2.295 %; this test's table, on paper_model.json: 2.246 %). The 30 Hz column
// must also stay within 10 % of the independent figure, and above its misalignment floor (no
// controller aligned to one d_c goes under it).
constexpr double kThirtyHertzKnownBound = 1.1 * 2.295;  // [%]
constexpr double kThirtyHertzFloor = 1.885;             // [%], 2 sin(pi 30 Hz 0.5 Ts)

TEST(HeadlineTest, TuneOfThePaperSpecMeetsItsRequirements) {
  const TempDir dir;
  const std::string model = DataFile("paper_model.json"), spec_file = DataFile("paper_spec.json");
  const auto gains = dir / "gains.json";
  const auto tuned = RunPiezotune("tune --quiet --model " + model + " --spec " + spec_file +
                                  " --out " + gains.string());
  ASSERT_EQ(tuned.exit_code, 0) << tuned.out << tuned.err;
  ASSERT_TRUE(std::filesystem::exists(gains));

  const nlohmann::json spec = nlohmann::json::parse(ReadText(spec_file));
  // (column, requirement) -> the spec's number.
  std::map<std::pair<std::string, std::string>, double> required;
  for (const auto& reference : spec["references"]) {
    for (const auto& [name, value] : reference["requirements"].items())
      required[{reference["name"].get<std::string>(), name}] = value.get<double>();
    required[{reference["name"].get<std::string>(), "max_abs_u"}] =
        spec["requirements"]["max_abs_u"].get<double>();
  }
  ASSERT_EQ(required.size(), 10u);  // 3 sine columns x 2, the step column x 4

  // verify on the fresh table: every spec requirement is a row with the spec's number.
  const auto verified = RunPiezotune("verify --json --quiet --model " + model + " --gains " +
                                     gains.string() + " --spec " + spec_file);
  EXPECT_EQ(verified.exit_code, 0) << "every column meets the paper's targets\n" << verified.err;
  const nlohmann::json rows = nlohmann::json::parse(verified.out)["rows"];
  std::set<std::pair<std::string, std::string>> seen, failing;
  for (const auto& row : rows) {
    const std::pair<std::string, std::string> key{row["column"], row["requirement"]};
    if (!row["pass"].get<bool>()) failing.insert(key);
    const auto it = required.find(key);
    if (it == required.end()) continue;  // feasibility and divergence rows
    seen.insert(key);
    EXPECT_EQ(row["required"].get<double>(), it->second) << key.first << "/" << key.second;
    ASSERT_TRUE(row["achieved"].is_number()) << key.first << "/" << key.second;
    const double achieved = row["achieved"].get<double>();
    const bool lower_bound = key.second.rfind("min_", 0) == 0;
    const bool met = lower_bound ? achieved >= it->second : achieved <= it->second;
    EXPECT_EQ(row["pass"].get<bool>(), met)
        << key.first << "/" << key.second << " achieved " << achieved;
    if (key == std::pair<std::string, std::string>{"30Hz", "max_error_percent"}) {
      EXPECT_LE(achieved, kThirtyHertzKnownBound);
      EXPECT_GT(achieved, kThirtyHertzFloor);
    }
    EXPECT_TRUE(met) << key.first << "/" << key.second << ": achieved " << achieved << ", required "
                     << it->second;
  }
  EXPECT_EQ(seen.size(), required.size());
  EXPECT_TRUE(failing.empty());

  // The nominal plant at delay 0, built here from the spec's text and the tuned gains.
  const GainTable table = ReadGainTable(gains);
  const PlantParameters plant = ReadModelFile(model).parameters;
  ASSERT_EQ(table.columns.size(), 4u);
  for (const GainColumn& column : table.columns) {
    SCOPED_TRACE(column.name);
    const nlohmann::json* reference = nullptr;
    for (const auto& r : spec["references"])
      if (r["name"] == column.name) reference = &r;
    ASSERT_NE(reference, nullptr);
    Scenario s;
    s.plant = s.model = plant;
    s.reference = ParseSignal((*reference)["reference"].get<std::string>(), "spec");
    s.sample_time = spec["sample_time"].get<double>();
    s.plant.U = s.model.U = spec["saturation"].get<double>();
    s.measurement.quantization = spec["measurement"]["quantization"].get<double>();
    s.measurement.noise_std = spec["measurement"]["noise_std"].get<double>();
    s.measurement.delay = 0;
    s.gains = column.gains;
    s.variant = table.variant_of(column);
    s.seed = 1;
    const ScenarioResult r = SimulateScenario(s);
    ASSERT_FALSE(r.diverged);
    const auto& req = (*reference)["requirements"];
    EXPECT_LE(r.metrics.max_abs_u_cmd, spec["requirements"]["max_abs_u"].get<double>());
    if (req.contains("max_error_percent")) {
      EXPECT_LE(r.metrics.max_error_percent, req["max_error_percent"].get<double>());
    }
    if (req.contains("settling_time")) {
      EXPECT_LE(r.metrics.settling_time, req["settling_time"].get<double>());
    }
    if (req.contains("max_overshoot_percent")) {
      EXPECT_LE(r.metrics.overshoot_percent, req["max_overshoot_percent"].get<double>());
    }
    if (req.contains("min_bandwidth")) {
      const Signal sweep = ParseSignal(spec["sweep"].get<std::string>(), "spec sweep");
      std::vector<Scenario> runs;
      for (const Signal& sine : ExpandSweep(sweep)) {
        Scenario at = s;
        at.measurement = {};
        at.reference = sine;
        at.duration.reset();
        runs.push_back(at);
      }
      const std::vector<ScenarioResult> results = RunBatch(runs);
      std::vector<double> gains_at;
      for (const ScenarioResult& run : results) gains_at.push_back(run.metrics.fundamental_gain);
      EXPECT_GE(BandwidthFromSweep(sweep.frequencies(), gains_at),
                req["min_bandwidth"].get<double>());
    }
  }
}

}  // namespace
}  // namespace piezotune
