// `piezotune frf` through the real binary: FRF.json of the bundled chirp with the model's
// responses and the comparison, and the refusals of a record that cannot give an estimate
// for the band asked (exit 2, one line naming the file and the flag, no FRF.json).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>

#include "../cli_support.hpp"
#include "../identification/generated_records.hpp"
#include "../test_support.hpp"
#include "piezotune/identification/record_model.hpp"
#include "piezotune/io/model_file.hpp"

namespace piezotune {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing_support::DataFile;
using testing_support::ExpectRefused;
using testing_support::Quote;
using testing_support::ReadText;
using testing_support::RunPiezotune;
using testing_support::TempDir;
using testing_support::WriteText;

const std::string kChirp = DataFile("heldout_chirp_5V_10Hz-1kHz.csv");

TEST(FrfCliTest, TheBundledChirpAgainstThePaperModel) {
  TempDir dir;
  const fs::path out = dir / "frf.json";
  const auto r = RunPiezotune("frf --data " + Quote(kChirp) + " --model " +
                              Quote(DataFile("paper_model.json")) + " --out " + Quote(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::cout << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("heldout_chirp_5V_10Hz-1kHz.csv: 1999 frequencies 12.5 .. "
                               "2.499e+04 Hz, resolution 12.5 Hz, 4 averages of 4000 samples; "
                               "75 compared (coherence above 0.9, input within 20 dB of its "
                               "peak)\n"));
  EXPECT_THAT(r.out, HasSubstr("  against the linear part:     fit "));
  EXPECT_THAT(r.out, HasSubstr("  against the simulated model: fit "));
  const nlohmann::json j = nlohmann::json::parse(ReadText(out));
  for (const char* key :
       {"frequency_hz", "magnitude_db", "phase_deg", "coherence", "magnitude_low_db",
        "magnitude_high_db", "phase_low_deg", "phase_high_deg"})
    EXPECT_EQ(j.at(key).size(), 1999u) << key;
  EXPECT_EQ(j.at("averages"), 4);
  EXPECT_EQ(j.at("segment_samples"), 4000);
  EXPECT_EQ(j.at("record").at("sha256").get<std::string>().size(), 64u);
  EXPECT_EQ(j.at("model").at("linear").at("real_m_per_v").size(), 1999u);
  // The chirp covers 10 Hz to 1 kHz; the comparison is over the coherent points there.
  const nlohmann::json& c = j.at("comparison");
  EXPECT_EQ(c.at("coherent_points").get<int>(), 75);
  // The record was generated from this model: the simulated one matches but for the
  // sensor; the linear part misses the hysteresis by 2.5 dB.
  EXPECT_GT(c.at("against_simulated").at("fit_percent").get<double>(), 99.0);
  EXPECT_GT(c.at("against_linear").at("max_magnitude_error_db").get<double>(), 2.0);
  EXPECT_FALSE(c.at("misfit").get<bool>()) << c.dump();
}

TEST(FrfCliTest, ARecordThatCannotGiveTheBandIsRefused) {
  TempDir dir;
  const fs::path one = dir / "one.csv", constant = dir / "constant.csv", out = dir / "frf.json";
  WriteText(one, "t_s,u_V,y_m\n0,1,0\n");
  std::string rows = "t_s,u_V,y_m\n";
  for (int k = 0; k < 100; ++k)
    rows += std::to_string(k * 1e-3) + ",2," + std::to_string(k) + "e-9\n";
  WriteText(constant, rows);
  const struct {
    std::string arguments, expect;
  } cases[] = {
      {"--data " + Quote(one), "one.csv: 1 samples, at least 10 needed\n"},
      {"--data " + Quote(constant),
       "constant.csv: the input 'u_V' is constant: the FRF needs an input that varies\n"},
      {"--data " + Quote(kChirp) + " --band 10:30000",
       "--band 30000: expected to < 25000 Hz, the Nyquist frequency of " + kChirp +
           " (Ts = 2e-05 s): the record is too slow for the band\n"},
      {"--data " + Quote(kChirp) + " --band 10:1000 --resolution 2",
       "--resolution 2: expected resolution >= 12.5 Hz for at least 4 averages of 50 % "
       "overlapping segments in " +
           kChirp + " (0.2 s): the record is too short\n"},
      {"--data " + Quote(kChirp) + " --band 5:1000",
       "--band 5: expected from >= 12.5 Hz, the finest resolution of " + kChirp +
           " (0.2 s) with at least 4 averages: the record is too short for the band\n"},
      {"--data " + Quote(kChirp) + " --band 10-1000",
       "--band '10-1000': expected F0:F1 in Hz, as 10:1000\n"},
  };
  for (const auto& c : cases) {
    const auto r = RunPiezotune("frf " + c.arguments + " --out " + Quote(out));
    ExpectRefused(r, c.expect, c.arguments);
    EXPECT_FALSE(fs::exists(out)) << c.arguments;
  }
}

// validate adds the frequency-domain comparison for a broadband record, and not for a sine.
TEST(FrfCliTest, ValidateComparesTheFrequencyResponseOfABroadbandRecordOnly) {
  const std::string model = Quote(DataFile("paper_model.json"));
  const auto chirp = RunPiezotune("validate --model " + model + " --data " + Quote(kChirp));
  ASSERT_EQ(chirp.exit_code, 0) << chirp.err;
  EXPECT_EQ(chirp.err, "");
  const nlohmann::json c = nlohmann::json::parse(chirp.out).at("frequency_response");
  EXPECT_EQ(c.at("coherent_points"), 75);
  EXPECT_FALSE(c.at("misfit").get<bool>());
  const auto sine = RunPiezotune("validate --model " + model + " --data " +
                                 Quote(DataFile("heldout_sine_7V_0.5Hz.csv")));
  ASSERT_EQ(sine.exit_code, 0) << sine.err;
  EXPECT_FALSE(nlohmann::json::parse(sine.out).contains("frequency_response"));
}

// A record whose output is the paper model's plus a second mode at 1.7 kHz (a tenth of
// its dp, damping ratio 0.02): frf --model and validate both warn, naming the frequency.
TEST(FrfCliTest, ASecondModeTheModelLacksIsWarnedAbout) {
  TempDir dir;
  const PlantParameters plant = ReadModelFile(DataFile("paper_model.json")).parameters;
  Record r = identification::testing::GenerateRecord(
      plant, "multisine:amplitude=5,from=10,to=3000,points=120", 2e-5, 0.5, 7,
      MeasurementModel{0.0, identification::testing::kPaperNoise, 0});
  PlantParameters second = plant;
  const double w2 = 2.0 * std::numbers::pi * 1700.0;
  second.a = 1.0 / (w2 * w2);
  second.b = 2.0 * 0.02 / w2;
  second.dp = 0.1 * plant.dp;
  second.A = 0.0;
  const std::vector<double> extra =
      identification::SimulateRecord(second, identification::RecordState{}, r);
  std::string csv = "t_s,u_V,y_m\n";
  char row[128];
  for (std::size_t k = 0; k < r.size(); ++k) {
    std::snprintf(row, sizeof(row), "%.17g,%.17g,%.17g\n", r.t[k], r.u[k], r.y[k] + extra[k]);
    csv += row;
  }
  const fs::path record = dir / "two_modes.csv", out = dir / "frf.json";
  WriteText(record, csv);
  const std::string model = Quote(DataFile("paper_model.json"));
  const std::string warning =
      "two_modes.csv: the model's frequency response misses the measured one by ";
  const auto frf = RunPiezotune("frf --data " + Quote(record) + " --model " + model +
                                " --band 10:3000 --out " + Quote(out));
  ASSERT_EQ(frf.exit_code, 0) << frf.err;
  EXPECT_THAT(frf.err, HasSubstr("piezotune frf: warning: "));
  EXPECT_THAT(frf.err, HasSubstr(warning));
  EXPECT_THAT(frf.err,
              HasSubstr(" Hz (coherence above 0.9, input within 20 dB of its peak; limits 2 dB, "
                        "10 deg): a second "
                        "mode or a delay the model lacks?\n"));
  EXPECT_TRUE(nlohmann::json::parse(ReadText(out)).at("comparison").at("misfit").get<bool>());
  const auto validate = RunPiezotune("validate --model " + model + " --data " + Quote(record));
  ASSERT_EQ(validate.exit_code, 0) << validate.err;
  EXPECT_THAT(validate.err, HasSubstr("piezotune validate: warning: "));
  EXPECT_THAT(validate.err, HasSubstr(warning));
  const nlohmann::json v = nlohmann::json::parse(validate.out).at("frequency_response");
  EXPECT_TRUE(v.at("misfit").get<bool>());
  EXPECT_NEAR(v.at("against_simulated").at("max_magnitude_error_hz").get<double>(), 1700.0, 100.0);
}

}  // namespace
}  // namespace piezotune
