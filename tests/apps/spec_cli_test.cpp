// `piezotune spec` through the real binary: a spec written from a model and a few flags,
// which `tune` reads as it is, and the refusals that keep a new user from tuning the
// impossible: a bad unit, a frequency at or above Nyquist, a target of 0 %, a reference no
// controller can track under U (with a hint when a length unit seems to have slipped). The
// same rules hold in `tune` and `verify` for a spec file. Every refusal exits 2 with one line
// on stderr and writes nothing.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "../cli_support.hpp"
#include "../test_support.hpp"
#include "../tuning/small_spec.hpp"
#include "piezotune/tuning/spec_file.hpp"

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

// The paper model with its dp 1000 times too small: records in um read as nm.
fs::path SlippedModel(const TempDir& dir) {
  nlohmann::json model = nlohmann::json::parse(ReadText(DataFile("paper_model.json")));
  model["parameters"]["dp"] = model["parameters"]["dp"].get<double>() * 1e-3;
  WriteText(dir / "slipped.json", model.dump(2));
  return dir / "slipped.json";
}

TEST(SpecCliTest, WritesASpecTuneReadsWithEachFieldsOrigin) {
  TempDir dir;
  nlohmann::json model = nlohmann::json::parse(ReadText(DataFile("paper_model.json")));
  model["input_delay"] = {{"samples", 2}, {"sample_time", 1e-4}};  // 0.2 ms: 1 sample
  WriteText(dir / "model.json", model.dump(2));
  const auto r = RunPiezotune("spec --model " + Quote(dir / "model.json") +
                              " --sine 10Hz:50um:2% --sine 30Hz:50um:3% --step 50um:7.5ms"
                              " --sensor quantization=50nm,noise=20nm --out " +
                              Quote(dir / "spec.json"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(r.err, "");
  const std::string m = (dir / "model.json").string();
  EXPECT_THAT(r.out, HasSubstr("saturation: U = 10 V, from " + m + "\n"));
  EXPECT_THAT(r.out, HasSubstr("delay 1 or 2 samples: 1 sample, from " + m +
                               "'s identified input delay 0.2 ms, plus one sample of "
                               "uncertainty"));
  EXPECT_THAT(r.out, HasSubstr("quantization 50 nm, noise 20 nm (as given)"));
  EXPECT_THAT(r.out, HasSubstr("sample time: 200 us (paper_spec's"));
  EXPECT_THAT(r.out, HasSubstr("columns 10Hz 30Hz step"));

  const TuningSpec spec = ReadSpecFile(dir / "spec.json");
  ASSERT_EQ(spec.columns.size(), 3u);
  EXPECT_EQ(spec.columns[0].reference.ToString(), "sine:amplitude=5e-05,frequency=10");
  EXPECT_EQ(spec.columns[0].requirements.max_error_percent, 2.0);
  EXPECT_EQ(spec.columns[0].variant->harmonics, 3);
  EXPECT_EQ(spec.columns[2].requirements.settling_time, 7.5e-3);
  EXPECT_EQ(spec.columns[2].requirements.max_overshoot_percent, 5.0);
  EXPECT_EQ(spec.columns[2].variant->nominal_term, NominalTerm::kNone);
  EXPECT_EQ(spec.delays, (std::vector<int>{1, 2}));
  EXPECT_EQ(spec.variant.compensated_delay, 1.5);
  EXPECT_EQ(spec.infeasible, InfeasiblePolicy::kExclude);
  EXPECT_EQ(spec.step_test.ToString(), "step:height=5e-05,duration=0.1");
  EXPECT_THAT(spec.description, HasSubstr("saturation: U = 10 V, from " + m));
}

TEST(SpecCliTest, BadFlagsAreRefusedNamingTheFlag) {
  TempDir dir;
  const std::string model = " --model " + Quote(DataFile("paper_model.json"));
  const std::string out = " --out " + Quote(dir / "spec.json");
  const struct {
    std::string flags, expect;
  } cases[] = {
      {"--sine 10Hz:50pm:2%",
       "piezotune spec: error: --sine 10Hz:50pm:2%: '50pm' is not a length (expected a number "
       "and one of m, mm, um, nm)"},
      {"--sine 10hz:50um:2%",
       "--sine 10hz:50um:2%: '10hz' is not a frequency (expected a number and one of Hz, kHz; "
       "prefixes are case-sensitive: did you mean Hz?)"},
      {"--sine 10Hz:50um",
       "--sine 10Hz:50um: expected F:A:E% (frequency:amplitude:max error, as 10Hz:50um:2%), got "
       "2 fields"},
      {"--sine 10Hz:50um:2",
       "--sine 10Hz:50um:2: '2' is not a percentage (expected a number and %, as 2%)"},
      {"--sine 10Hz:50um:0%",
       "--sine 10Hz:50um:0%: expected max_error_percent > 0 (finite), got 0"},
      {"--sine 3kHz:50um:2%",
       "--sine 3kHz:50um:2%: expected frequencies < 2500 Hz, the Nyquist frequency 1/(2 Ts) at "
       "Ts = 0.0002 s, got sine:amplitude=5e-05,frequency=3000"},
      {"--sine 30Hz:50um:2% --sample-time 20ms",
       "--sine 30Hz:50um:2%: expected frequencies < 25 Hz, the Nyquist frequency 1/(2 Ts) at Ts "
       "= 0.02 s"},
      {"--step 50um:7.5",
       "--step 50um:7.5: '7.5' is not a time (expected a number and one of s, "
       "ms, us, ns)"},
      {"--step 50um:7.5ms --sensor quantization=50nm,nois=20nm",
       "--sensor quantization=50nm,nois=20nm: 'nois=20nm': expected quantization=<length> or "
       "noise=<length>"},
      {"--sensor noise=20nm", "give at least one reference: --sine F:A:E% or --step H:T"},
  };
  for (const auto& c : cases) {
    ExpectRefused(RunPiezotune("spec" + model + " " + c.flags + out), c.expect, c.flags);
    EXPECT_FALSE(fs::exists(dir / "spec.json")) << c.flags;
  }
}

// A reference whose exact inverse needs more than U on the model's own plant: no controller
// can track it, and no spec is written for it. A need near 1000 times U asks about units.
TEST(SpecCliTest, AReferenceNoControllerCanTrackIsRefusedWithAUnitHint) {
  TempDir dir;
  const std::string out = " --out " + Quote(dir / "spec.json");
  const std::string paper = DataFile("paper_model.json");
  // 70 um at 10 Hz needs 11.82 V: just above U, no hint.
  ExpectRefused(RunPiezotune("spec --model " + Quote(paper) + " --sine 10Hz:70um:2%" + out),
                "piezotune spec: error: --sine 10Hz:70um:2%: sine:amplitude=7e-05,frequency=10 "
                "(peak 70 um) needs 11.82 V on the nominal plant of " +
                    paper + ", more than U = 10 V: no controller can track it\n",
                "just above U");
  const fs::path slipped = SlippedModel(dir);
  ExpectRefused(
      RunPiezotune("spec --model " + Quote(slipped) + " --sine 10Hz:50um:2%" + out),
      "piezotune spec: error: --sine 10Hz:50um:2%: sine:amplitude=5e-05,frequency=10 (peak 50 "
      "um) needs 8879.41 V on the nominal plant of " +
          slipped.string() +
          ", more than U = 10 V: no controller can track it; 888 times U, near 1000: is a length "
          "unit wrong (nm, um, mm)?\n",
      "dp 1000 times too small");
  ExpectRefused(RunPiezotune("spec --model " + Quote(paper) + " --step 50mm:7.5ms" + out),
                "--step 50mm:7.5ms: step:height=0.05,duration=0.1 (peak 50 mm) needs 7354.47 V on "
                "the nominal plant of " +
                    paper +
                    ", more than U = 10 V: no controller can track it; 735 times U, near 1000: "
                    "is a length unit wrong (nm, um, mm)?\n",
                "mm for um");
  EXPECT_FALSE(fs::exists(dir / "spec.json"));
}

// A 3000 Hz sine at Ts = 0.2 ms (a typo for 30 Hz) is above Nyquist: tune and verify refuse
// the spec before any work.
TEST(SpecCliTest, TuneAndVerifyRefuseAReferenceAboveNyquistAtOnce) {
  TempDir dir;
  nlohmann::json spec = testing_support::SmallSpecJson();
  spec["references"][0]["reference"] = "sine:amplitude=5e-05,frequency=3000,duration=0.1";
  WriteText(dir / "spec.json", spec.dump(2));
  const std::string model = Quote(DataFile("paper_model.json"));
  const std::string expect = (dir / "spec.json").string() +
                             ": /references/0/reference: expected frequencies < 2500 Hz, the "
                             "Nyquist frequency 1/(2 Ts) at Ts = 0.0002 s, got "
                             "sine:amplitude=5e-05,frequency=3000,duration=0.1";
  const auto start = std::chrono::steady_clock::now();
  const auto tuned = RunPiezotune("tune --model " + model + " --spec " + Quote(dir / "spec.json") +
                                  " --out " + Quote(dir / "gains.json"));
  ExpectRefused(tuned, "piezotune tune: error: " + expect, "tune");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
  EXPECT_FALSE(fs::exists(dir / "gains.json"));
  ExpectRefused(
      RunPiezotune("verify --model " + model + " --gains " + Quote(DataFile("paper_table2.json")) +
                   " --spec " + Quote(dir / "spec.json")),
      "piezotune verify: error: " + expect, "verify");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

// On a model whose dp is 1000 times too small (records in um declared as nm), every plant of
// the paper spec's box needs more than U: tune refuses before the search, naming the column.
TEST(SpecCliTest, TuneRefusesAReferenceTheModelCannotReachBeforeTheSearch) {
  TempDir dir;
  const auto r =
      RunPiezotune("tune --model " + Quote(SlippedModel(dir)) + " --spec " +
                   Quote(DataFile("paper_spec.json")) + " --out " + Quote(dir / "gains.json"));
  ExpectRefused(r,
                "piezotune tune: error: " + DataFile("paper_spec.json") +
                    ": /references/0 (1Hz): sine:amplitude=5e-05,frequency=1 (peak 50 um) needs "
                    "8879.54 V on the nominal plant, more than U = 10 V: no controller can track "
                    "it; 888 times U, near 1000: is a length unit wrong (nm, um, mm)?\n",
                "slipped dp");
  EXPECT_FALSE(fs::exists(dir / "gains.json"));
  // verify of an older table on that model: no run is left, and it says so.
  const auto verified = RunPiezotune("verify --quiet --model " + Quote(SlippedModel(dir)) +
                                     " --gains " + Quote(DataFile("paper_table2.json")) +
                                     " --spec " + Quote(DataFile("paper_spec.json")));
  EXPECT_EQ(verified.exit_code, 1);
  EXPECT_THAT(verified.out, HasSubstr("1Hz: worst error at - (no run: every plant needs more "
                                      "than U); feasibility bound"));
}

// A robust set whose every plant needs more than U, the nominal plant left out: nothing is left
// to tune on. One covariance draw of dp -2.9 % (seed 3) needs 10.05 V for a 56 um sine that the
// nominal plant tracks under U.
TEST(SpecCliTest, TuneRefusesARobustSetWithNoPlantUnderU) {
  TempDir dir;
  nlohmann::json model = nlohmann::json::parse(ReadText(DataFile("paper_model.json")));
  const double dp_sigma = 0.05 * model["parameters"]["dp"].get<double>();
  model["covariance"] = {{"parameters", {"dp"}}, {"matrix", {{dp_sigma * dp_sigma}}}};
  WriteText(dir / "model.json", model.dump(2));
  nlohmann::json spec = testing_support::SmallSpecJson();
  spec["references"] = {{{"name", "1Hz"},
                         {"reference", "sine:amplitude=5.6e-05,frequency=1"},
                         {"requirements", {{"max_error_percent", 50}}}}};
  spec["robustness"] = {
      {"kind", "covariance"}, {"samples", 1}, {"include_nominal", false}, {"scale", 1}};
  spec["infeasible"] = "exclude";
  spec["seed"] = 3;
  WriteText(dir / "spec.json", spec.dump(2));
  ExpectRefused(RunPiezotune("tune --model " + Quote(dir / "model.json") + " --spec " +
                             Quote(dir / "spec.json") + " --out " + Quote(dir / "gains.json")),
                "piezotune tune: error: " + (dir / "spec.json").string() +
                    ": /references/0 (1Hz): sine:amplitude=5.6e-05,frequency=1 (peak 56 um) needs "
                    "10.05 V on every plant of the robust set (the least: draw 1 dp -2.9 %), more "
                    "than U = 10 V: no controller can track it\n",
                "no plant left");
  EXPECT_FALSE(fs::exists(dir / "gains.json"));
}

}  // namespace
}  // namespace piezotune
