// A lab user's own files through the real binary: units are never guessed,
// what the model does not know is said wherever it is used, the identified input delay
// reaches tune, and runs too large for memory or disk are refused before they start.
// Every refusal exits 2 with one line on stderr and leaves the user's files as they were.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "../cli_support.hpp"
#include "../test_support.hpp"
#include "../tuning/small_spec.hpp"

namespace piezotune {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using testing_support::DataFile;
using testing_support::ExpectRefused;
using testing_support::Quote;
using testing_support::ReadText;
using testing_support::RunPiezotune;
using testing_support::TempDir;
using testing_support::WriteText;

const std::string kYan9a = DataFile("yan9a/piezo_yan9a_P885_identification_1Hz.csv");
const std::string kYan9aUnits = " --time-unit s --input-unit V --output-unit um";

TEST(UserDataCliTest, AHeaderWithoutUnitsIsRefusedByEveryCommandThatReadsRecords) {
  TempDir dir;
  // The P-885 record as it comes: header t,u,y, y in um. Read as SI it gave dp 22.3 m/V.
  const fs::path record = dir / "p885.csv";
  fs::copy_file(kYan9a, record);
  const std::string before = ReadText(record);
  const fs::path reference = dir / "reference.csv";
  WriteText(reference, "t,xd\n0,0\n0.05,1\n0.1,0\n");
  const std::string model = Quote(DataFile("paper_model.json"));
  const struct {
    std::string arguments, expect;
  } cases[] = {
      // One run names every unit that is missing, each with its flag.
      {"identify --data " + Quote(record) + " --out " + Quote(dir / "m.json"),
       "p885.csv: line 1: columns 't' (time), 'u' (input) and 'y' (output) have no unit: write "
       "them in the header, as t_ms, u_mV and y_um, or give --time-unit, --input-unit and "
       "--output-unit\n"},
      {"identify --data " + Quote(record) + " --time-unit s --out " + Quote(dir / "m.json"),
       "columns 'u' (input) and 'y' (output) have no unit: write them in the header, as u_mV "
       "and y_um, or give --input-unit and --output-unit\n"},
      {"identify --data " + Quote(record) + " --time-unit s --input-unit V --out " +
           Quote(dir / "m.json"),
       "column 'y' (output) has no unit: write it in the header, as y_um or 'y [um]', or give "
       "--output-unit\n"},
      {"validate --model " + model + " --data " + Quote(record),
       "columns 't' (time), 'u' (input) and 'y' (output) have no unit"},
      {"report --model " + model + " --data " + Quote(record) + " --out " + Quote(dir / "r.html"),
       "columns 't' (time), 'u' (input) and 'y' (output) have no unit"},
      {"simulate --model " + model + " --gains " + Quote(DataFile("paper_table2.json")) +
           " --reference csv:" + reference.string() + " --trace " + Quote(dir / "trace.csv"),
       "columns 't' (time) and 'xd' (reference) have no unit: write them in the header, as t_ms "
       "and xd_um, or give --time-unit and --output-unit\n"},
      // Prefixes are case-sensitive: MV would be megavolts, never millivolts.
      {"identify --data " + Quote(record) +
           " --time-unit s --input-unit MV --output-unit um --out " + Quote(dir / "m.json"),
       "--input-unit 'MV' is not a voltage unit (V, mV, kV; prefixes are case-sensitive: did you "
       "mean mV?)"},
  };
  for (const auto& c : cases) ExpectRefused(RunPiezotune(c.arguments), c.expect, c.arguments);
  EXPECT_EQ(ReadText(record), before);
  for (const char* output : {"m.json", "r.html", "trace.csv"})
    EXPECT_FALSE(fs::exists(dir / output)) << output;

  // The same options on every command: the reference's columns take --time-unit and
  // --output-unit.
  const auto simulated = RunPiezotune(
      "simulate --model " + model + " --gains " + Quote(DataFile("paper_table2.json")) +
      " --reference csv:" + reference.string() + " --time-unit s --output-unit um");
  EXPECT_EQ(simulated.exit_code, 0) << simulated.err;
}

// A bundled record (t_s,u_V,y_m) as a lab writes it: a sample counter, the output in um
// plus the sensor's offset under `output_name`, the time in ms, then the voltage.
void WriteLabRecord(const std::string& bundled, const fs::path& out, const std::string& output_name,
                    double offset_um) {
  std::istringstream in(ReadText(bundled));
  std::string line, text = "sample," + output_name + ",time_ms,voltage_V\n";
  std::getline(in, line);
  double t = 0.0, u = 0.0, y = 0.0;
  char row[128];
  for (long k = 0;
       std::getline(in, line) && std::sscanf(line.c_str(), "%lf,%lf,%lf", &t, &u, &y) == 3; ++k) {
    std::snprintf(row, sizeof row, "%ld,%.9g,%.9g,%.9g\n", k, y * 1e6 + offset_um, t * 1e3, u);
    text += row;
  }
  WriteText(out, text);
}

// Data in um declared as nm: dp = 6.8e-9 m/V is inside the range of piezo gains, but no
// piezo actuator moves 68 nm over its amplifier's range. The warning names the unit.
TEST(UserDataCliTest, ALengthUnitSlipIsNamedWithTheUnitTheOutputWasReadIn) {
  TempDir dir;
  const fs::path lab = dir / "lab.csv";
  WriteLabRecord(DataFile("sine_10V_1Hz.csv"), lab, "position", 0.0);
  const fs::path model = dir / "nm.json";
  const auto slip = RunPiezotune("identify --structure hysteresis --data " + Quote(lab) +
                                 " --output-unit nm --out " + Quote(model));
  ASSERT_EQ(slip.exit_code, 0) << slip.err;
  const std::string warning =
      "the identified range dp*U = 68 nm (dp = 6.8e-09 m/V, U = 10 V) is outside 1 um..1 mm, "
      "the range of piezo actuators; the output column was read as \"position\" in nm (" +
      lab.string() + "): is the unit right?";
  EXPECT_THAT(slip.err, ::testing::StartsWith("piezotune identify: warning: " + warning + "\n"));
  const nlohmann::json doc = nlohmann::json::parse(ReadText(model));
  EXPECT_THAT(doc.at("warnings").get<std::vector<std::string>>(), ::testing::Contains(warning));

  // Read in um, the same record is a plausible actuator.
  const auto right = RunPiezotune("identify --structure hysteresis --data " + Quote(lab) +
                                  " --output-unit um --out " + Quote(dir / "um.json"));
  ASSERT_EQ(right.exit_code, 0) << right.err;
  EXPECT_THAT(right.err, Not(HasSubstr("dp*U")));
}

// A sensor with an offset: validate fits it first, as identify does for a held-out record,
// and scores the record as identify does; --refit none scores it as read.
TEST(UserDataCliTest, ValidateFitsTheSensorOffsetAndScoresARecordAsIdentifyDoes) {
  TempDir dir;
  const fs::path held_out = dir / "held_out.csv";
  constexpr double kOffsetUm = 25.0;
  WriteLabRecord(DataFile("heldout_sine_7V_0.5Hz.csv"), held_out, "position_um", kOffsetUm);
  const fs::path model = dir / "m.json";
  const auto identified =
      RunPiezotune("identify --structure hysteresis --data " + Quote(DataFile("sine_10V_1Hz.csv")) +
                   " --validate " + Quote(held_out) + " --out " + Quote(model));
  ASSERT_EQ(identified.exit_code, 0) << identified.err;
  const nlohmann::json scored =
      nlohmann::json::parse(ReadText(model)).at("fit_report").at("records").at(1);
  const double identify_fit = scored.at("simulation").at("fit_percent").get<double>();
  ASSERT_GT(identify_fit, 99.0);

  const auto v = RunPiezotune("validate --model " + Quote(model) + " --data " + Quote(held_out));
  ASSERT_EQ(v.exit_code, 0) << v.err;
  const nlohmann::json fitted = nlohmann::json::parse(v.out);
  EXPECT_EQ(fitted.at("refit"), (nlohmann::json{"offset"}));
  // The offset to within the quantiser's 50 nm step.
  EXPECT_NEAR(fitted.at("offset_m").get<double>(), kOffsetUm * 1e-6, 50e-9);
  // identify also fits h0 on a held-out record; the offset is what matters.
  EXPECT_NEAR(fitted.at("simulation").at("fit_percent").get<double>(), identify_fit, 0.1);

  const auto none = RunPiezotune("validate --model " + Quote(model) + " --data " + Quote(held_out) +
                                 " --refit none");
  ASSERT_EQ(none.exit_code, 0) << none.err;
  const nlohmann::json as_read = nlohmann::json::parse(none.out);
  EXPECT_EQ(as_read.at("offset_m").get<double>(), 0.0);
  EXPECT_EQ(as_read.at("refit"), nlohmann::json::array());
  EXPECT_LT(as_read.at("simulation").at("fit_percent").get<double>(), 50.0);
}

TEST(UserDataCliTest, TheModelKeepsTheColumnsUnitsAndInputDelayItWasIdentifiedWith) {
  TempDir dir;
  const fs::path out = dir / "m.json";
  const auto r = RunPiezotune("identify --data " + Quote(kYan9a) + kYan9aUnits +
                              " --max-delay 2 --out " + Quote(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json model = nlohmann::json::parse(ReadText(out));
  const nlohmann::json& columns = model.at("sources").at(0).at("columns");
  EXPECT_EQ(columns.at("time"), (nlohmann::json{{"name", "t"}, {"unit", "s"}}));
  EXPECT_EQ(columns.at("input"), (nlohmann::json{{"name", "u"}, {"unit", "V"}}));
  EXPECT_EQ(columns.at("output"), (nlohmann::json{{"name", "y"}, {"unit", "um"}}));
  EXPECT_EQ(model.at("input_delay").at("sample_time").get<double>(), 5e-3);
  EXPECT_EQ(model.at("input_delay").at("samples").get<int>(),
            model.at("fit_report").at("input_delay_samples").get<int>());
}

TEST(UserDataCliTest, WhatTheModelDoesNotKnowIsSaidWhereverItIsUsed) {
  TempDir dir;
  const fs::path model = dir / "metres.json";
  // The um record declared as metres: the fit runs, and the tool says dp is no piezo's.
  const auto r =
      RunPiezotune("identify --data " + Quote(kYan9a) +
                   " --time-unit s --input-unit V --output-unit m --out " + Quote(model));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("piezotune identify: warning: dp = "));
  EXPECT_THAT(r.err, HasSubstr("m/V is outside the range of piezo actuators"));
  // This record is a 1 Hz sine at 5 ms: a and b cannot be identified from it.
  EXPECT_THAT(
      r.err,
      HasSubstr("a and b were not identified (held at their start values): the resonance 2394 Hz"));
  const nlohmann::json doc = nlohmann::json::parse(ReadText(model));
  ASSERT_EQ(doc.at("warnings").size(), 2u) << doc.at("warnings");

  // Every command that uses the model repeats its warnings.
  const std::string gains = Quote(DataFile("../tests/report/data/paper_spec_tuned.json"));
  const auto simulated = RunPiezotune("simulate --model " + Quote(model) + " --gains " + gains);
  EXPECT_EQ(simulated.exit_code, 0) << simulated.err;
  EXPECT_THAT(simulated.err, HasSubstr("piezotune simulate: warning: " + model.string() +
                                       ": a and b were not identified"));
  // ... and simulate and report name a gain table made for another model.
  EXPECT_THAT(simulated.err,
              HasSubstr("paper_spec_tuned.json was made for another model (data/paper_model.json"));
  const auto report = RunPiezotune("report --quiet --model " + Quote(model) + " --gains " + gains +
                                   " --out " + Quote(dir / "r.html"));
  EXPECT_EQ(report.exit_code, 0) << report.err;
  EXPECT_THAT(report.err, HasSubstr("piezotune report: warning: "));
  EXPECT_THAT(report.err, HasSubstr("was made for another model"));
  const std::string html = ReadText(dir / "r.html");
  EXPECT_THAT(html, HasSubstr("<ul class=\"warnings\">"));
  EXPECT_THAT(html, HasSubstr("Warning: dp = "));
  EXPECT_THAT(html, HasSubstr("Note: "));

  // A model without warnings says nothing.
  const auto clean =
      RunPiezotune("simulate --model " + Quote(DataFile("paper_model.json")) + " --gains " + gains);
  EXPECT_EQ(clean.exit_code, 0) << clean.err;
  EXPECT_THAT(clean.err, Not(HasSubstr("warning")));
  EXPECT_THAT(clean.err, Not(HasSubstr("another model")));
}

TEST(UserDataCliTest, TheIdentifiedInputDelayIsTunesDefaultMeasurementDelay) {
  TempDir dir;
  nlohmann::json model = nlohmann::json::parse(ReadText(DataFile("paper_model.json")));
  model["input_delay"] = {{"samples", 2},
                          {"sample_time", 1e-4}};  // 0.2 ms: 1 sample at Ts = 0.2 ms
  WriteText(dir / "model.json", model.dump(2));
  nlohmann::json spec = testing_support::SmallSpecJson();  // gives no measurement delay
  spec["references"].erase(1);
  WriteText(dir / "spec.json", spec.dump(2));
  const auto r = RunPiezotune("tune --quiet --model " + Quote(dir / "model.json") + " --spec " +
                              Quote(dir / "spec.json") + " --out " + Quote(dir / "gains.json"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_THAT(r.out,
              HasSubstr("measurement delay: 1 sample, from " + (dir / "model.json").string() +
                        "'s identified input delay 0.2 ms (the spec gives none)"));
  EXPECT_THAT(r.out, HasSubstr("x delay 1 samples"));
  const nlohmann::json table = nlohmann::json::parse(ReadText(dir / "gains.json"));
  EXPECT_EQ(table.at("settings").at("spec").at("measurement").at("delay"),
            nlohmann::json::array({1}));

  // A spec that gives its delay keeps it.
  spec["measurement"]["delay"] = 0;
  WriteText(dir / "spec0.json", spec.dump(2));
  const auto given =
      RunPiezotune("tune --quiet --model " + Quote(dir / "model.json") + " --spec " +
                   Quote(dir / "spec0.json") + " --out " + Quote(dir / "gains0.json"));
  ASSERT_EQ(given.exit_code, 0) << given.err;
  EXPECT_THAT(given.out, Not(HasSubstr("measurement delay:")));

  // A delay the sensor model cannot hold is refused naming the model's field.
  model["input_delay"] = {{"samples", 1}, {"sample_time", 0.5}};
  WriteText(dir / "slow.json", model.dump(2));
  ExpectRefused(
      RunPiezotune("tune --quiet --model " + Quote(dir / "slow.json") + " --spec " +
                   Quote(dir / "spec.json") + " --out " + Quote(dir / "g.json")),
      "slow.json: /input_delay: the identified input delay 0.5 s is 2500 controller samples",
      "slow");
  EXPECT_FALSE(fs::exists(dir / "g.json"));
}

TEST(UserDataCliTest, ADocumentWhoseUnitsAreNotSiIsRefused) {
  TempDir dir;
  nlohmann::json spec = testing_support::SmallSpecJson();
  spec["units"] = "um, ms, mV";
  WriteText(dir / "spec.json", spec.dump(2));
  ExpectRefused(RunPiezotune("tune --model " + Quote(DataFile("paper_model.json")) + " --spec " +
                             Quote(dir / "spec.json") + " --out " + Quote(dir / "g.json")),
                "spec.json: /units: expected SI units", "spec units");
  nlohmann::json model = nlohmann::json::parse(ReadText(DataFile("paper_model.json")));
  model["units"] = "um";
  WriteText(dir / "model.json", model.dump(2));
  ExpectRefused(RunPiezotune("simulate --model " + Quote(dir / "model.json") + " --gains " +
                             Quote(DataFile("paper_table2.json"))),
                "model.json: /units: expected SI units", "model units");
}

TEST(UserDataCliTest, RunsTooLargeAreRefusedBeforeTheyStartAndTheTargetIsKept) {
  TempDir dir;
  const fs::path trace = dir / "trace.csv";
  WriteText(trace, "what the user had\n");
  const std::string model = Quote(DataFile("paper_model.json"));
  ExpectRefused(
      RunPiezotune("simulate --model " + model + " --gains " +
                   Quote(DataFile("paper_table2.json")) + " --duration 9e6 --trace " +
                   Quote(trace)),
      "--duration 9e+06 s at Ts = 2e-04 s: 45000000000 samples; a run is limited to 1000000000",
      "simulate 9e6 s");
  // Within the sample limit but not the trace limit: 5e8 samples x 14 values.
  ExpectRefused(
      RunPiezotune("simulate --model " + model + " --gains " +
                   Quote(DataFile("paper_table2.json")) + " --duration 1e5 --trace " +
                   Quote(trace)),
      "--trace " + trace.string() + ": the trace of 500000000 samples would need about 140 GB",
      "simulate trace");
  EXPECT_EQ(ReadText(trace), "what the user had\n");
  ExpectRefused(
      RunPiezotune(
          "generate --model " + model +
          " --experiment sine:amplitude=5,frequency=10 --sample-time 1e-5 --duration 1e5 --out " +
          Quote(trace)),
      "10000000000 samples; a run is limited to", "generate");
  EXPECT_EQ(ReadText(trace), "what the user had\n");
  std::vector<std::string> left;
  for (const auto& entry : fs::directory_iterator(dir.path()))
    left.push_back(entry.path().filename().string());
  EXPECT_THAT(left, ::testing::ElementsAre("trace.csv"));
}

// Renamed options keep their old spelling for one version, hidden from --help.
TEST(UserDataCliTest, RenamedOptionsStillWorkUnderTheirOldNamesAndAreHiddenFromHelp) {
  TempDir dir;
  const std::string generate =
      "generate --quiet --model " + Quote(DataFile("paper_model.json")) +
      " --experiment step:height=5,duration=0.002 --sample-time 1e-5 --noise-std 1e-8 ";
  ASSERT_EQ(
      RunPiezotune(generate + "--measurement-delay 2 --out " + Quote(dir / "new.csv")).exit_code,
      0);
  ASSERT_EQ(RunPiezotune(generate + "--delay 2 --out " + Quote(dir / "old.csv")).exit_code, 0);
  ASSERT_EQ(RunPiezotune(generate + "--out " + Quote(dir / "none.csv")).exit_code, 0);
  EXPECT_EQ(ReadText(dir / "new.csv"), ReadText(dir / "old.csv"));
  EXPECT_NE(ReadText(dir / "new.csv"), ReadText(dir / "none.csv"));
  const auto help = RunPiezotune("generate --help");
  EXPECT_THAT(help.out, HasSubstr("--measurement-delay"));
  EXPECT_THAT(help.out, Not(HasSubstr("--delay ")));
  const auto identify_help = RunPiezotune("identify --help");
  EXPECT_THAT(identify_help.out, HasSubstr("--model"));
  EXPECT_THAT(identify_help.out, Not(HasSubstr("--model-in")));
}

}  // namespace
}  // namespace piezotune
