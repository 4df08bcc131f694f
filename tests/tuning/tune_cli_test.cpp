// `piezotune tune` through the real binary: outputs, exit codes, determinism across
// thread counts, bad input, infeasible specs, SIGINT and SIGKILL.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "../cli_support.hpp"
#include "../test_support.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "small_spec.hpp"

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using testing_support::ChildOutcome;
using testing_support::DataFile;
using testing_support::Quote;
using testing_support::ReadText;
using testing_support::RunPiezotune;
using testing_support::SmallSpecJson;
using testing_support::SpawnPiezotune;
using testing_support::TempDir;
using testing_support::WaitForChild;
using testing_support::WaitForLog;
using testing_support::WriteText;

struct CliFixture {
  TempDir dir;
  std::filesystem::path model = DataFile("paper_model.json");
  std::filesystem::path Spec(const nlohmann::json& doc, const std::string& name = "spec.json") {
    WriteText(dir / name, doc.dump(2));
    return dir / name;
  }
};

TEST(TuneCliTest, WritesTheGainTableAndPrintsTunedAndBaselineRows) {
  CliFixture f;
  nlohmann::json doc = SmallSpecJson();
  doc["baseline"] = {{"file", DataFile("paper_table2.json")}, {"variant", "table"}};
  doc["references"][0]["name"] = "30Hz";
  const auto out = f.dir / "gains.json";
  const auto r = RunPiezotune("tune --model " + Quote(f.model) + " --spec " + Quote(f.Spec(doc)) +
                              " --out " + Quote(out) + " --time");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const GainTable table = ReadGainTable(out);
  EXPECT_TRUE(table.complete);
  ASSERT_EQ(table.columns.size(), 2u);
  EXPECT_EQ(table.columns[0].name, "30Hz");
  EXPECT_EQ(table.columns[1].name, "step");
  EXPECT_EQ(table.variant.control_law, ControlLawForm::kLyapunov);
  EXPECT_DOUBLE_EQ(table.sample_time, 2e-4);
  EXPECT_EQ(table.seed, 7u);
  EXPECT_FALSE(table.model_sha256.empty());
  const auto& metrics = table.columns[0].metrics;
  EXPECT_LE(metrics.at("reference").at("max_abs_u_cmd_V").get<double>(), 10.0);
  EXPECT_TRUE(metrics.at("tuning").at("feasible").get<bool>());
  EXPECT_EQ(table.settings.at("spec").at("schema"), "piezotune.spec");
  EXPECT_THAT(r.out, HasSubstr("tuned ("));
  EXPECT_THAT(r.out, HasSubstr("baseline "));
  EXPECT_THAT(r.out, HasSubstr("timing: wall"));
  EXPECT_THAT(r.out, HasSubstr("gain table: " + out.string()));
  EXPECT_THAT(r.err, HasSubstr("tune"));  // the progress line
}

TEST(TuneCliTest, SameSeedByteIdenticalGainTablesOnOneAndTwoThreadsAndAcrossRuns) {
  CliFixture f;
  const auto spec = f.Spec(SmallSpecJson());
  const auto a = f.dir / "a.json", b = f.dir / "b.json", c = f.dir / "c.json";
  const std::string common =
      "tune --quiet --model " + Quote(f.model) + " --spec " + Quote(spec) + " --seed 11";
  ASSERT_EQ(RunPiezotune(common + " --threads 1 --out " + Quote(a)).exit_code, 0);
  ASSERT_EQ(RunPiezotune(common + " --threads 2 --out " + Quote(b)).exit_code, 0);
  ASSERT_EQ(RunPiezotune(common + " --threads 2 --out " + Quote(c)).exit_code, 0);
  // The table holds no timestamp or timing: every byte must agree.
  const std::string ta = ReadText(a);
  EXPECT_EQ(ta, ReadText(b));
  EXPECT_EQ(ta, ReadText(c));
  EXPECT_EQ(ReadGainTable(a).seed, 11u);
}

// --seed reseeds the search alone (the spec's search_seed): the robust set's draws and noise
// stay the spec's. The feasibility lines depend on the plants only, so two search seeds
// print the same ones and the spec's own seed draws others; "search_seed" in the spec is
// --seed, byte for byte in the columns.
TEST(TuneCliTest, SeedReseedsTheSearchAloneOnTheSpecsRobustSet) {
  CliFixture f;
  nlohmann::json in_spec = SmallSpecJson();
  in_spec["search_seed"] = 11;
  nlohmann::json other_set = SmallSpecJson();
  other_set["seed"] = 11;
  struct Run {
    std::string out;
    nlohmann::json table;
  };
  auto tune = [&](const nlohmann::json& doc, const std::string& name, const std::string& extra) {
    const auto out = f.dir / (name + ".json");
    const auto r =
        RunPiezotune("tune --model " + Quote(f.model) + " --spec " +
                     Quote(f.Spec(doc, name + "_spec.json")) + " --out " + Quote(out) + extra);
    EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
    return Run{r.out, nlohmann::json::parse(ReadText(out))};
  };
  auto feasibility = [](const std::string& out) {
    std::string lines;
    std::size_t at = 0;
    while ((at = out.find(": bound ", at)) != std::string::npos) {
      const std::size_t end = out.find('\n', at);
      lines += out.substr(at, end - at) + "\n";
      at = end;
    }
    return lines;
  };
  const Run a = tune(SmallSpecJson(), "a", " --seed 11");
  const Run b = tune(SmallSpecJson(), "b", " --seed 12");
  const Run c = tune(in_spec, "c", "");
  const Run d = tune(other_set, "d", "");
  ASSERT_THAT(feasibility(a.out), HasSubstr("worst (draw "));  // a draw, with its parameters
  EXPECT_EQ(feasibility(a.out), feasibility(b.out));
  EXPECT_NE(feasibility(a.out), feasibility(d.out));
  EXPECT_NE(a.table.at("columns"), b.table.at("columns"));  // the search did reseed
  EXPECT_EQ(a.table.at("columns"), c.table.at("columns"));
  EXPECT_EQ(a.table.at("settings").at("spec"), c.table.at("settings").at("spec"));
  EXPECT_THAT(a.out, HasSubstr("; seed 7, search seed 11\n"));
  EXPECT_EQ(a.table.at("seed"), 11);
  EXPECT_EQ(a.table.at("settings").at("spec").at("seed"), 7);
  EXPECT_EQ(a.table.at("settings").at("spec").at("search_seed"), 11);
  EXPECT_FALSE(d.table.at("settings").at("spec").contains("search_seed"));
  EXPECT_EQ(d.table.at("seed"), 11);
}

TEST(TuneCliTest, SearchVariantsTunesEveryCandidateAndKeepsTheWinner) {
  CliFixture f;
  nlohmann::json doc = SmallSpecJson();
  doc["references"].erase(1);
  doc["variant_candidates"] = {{{"control_law", "paper"}}, nlohmann::json::object()};
  const auto spec = f.Spec(doc);
  const auto out = f.dir / "gains.json";
  const auto r = RunPiezotune("tune --quiet --search-variants --model " + Quote(f.model) +
                              " --spec " + Quote(spec) + " --out " + Quote(out));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("variants searched"));
  EXPECT_THAT(r.out, HasSubstr("    paper, n=none"));
  EXPECT_THAT(r.out, HasSubstr("lyapunov, n=none"));
  const GainTable table = ReadGainTable(out);
  const auto& searched = table.settings.at("variants_searched");
  ASSERT_EQ(searched.size(), 2u);
  const int winner = table.settings.at("winner").get<int>();
  EXPECT_EQ(VariantToJson(table.variant), searched.at(winner).at("variant"));

  doc.erase("variant_candidates");
  const auto r2 =
      RunPiezotune("tune --quiet --search-variants --model " + Quote(f.model) + " --spec " +
                   Quote(f.Spec(doc, "plain.json")) + " --out " + Quote(f.dir / "x.json"));
  EXPECT_EQ(r2.exit_code, 2);
  EXPECT_THAT(r2.err, HasSubstr("/variant_candidates: --search-variants needs"));
}

TEST(TuneCliTest, InfeasibleSpecExitsOneAndWritesNothing) {
  CliFixture f;
  nlohmann::json doc = SmallSpecJson();
  // Feeds forward 7.4 V whatever the gains; gamma <= 1e-3 keeps theta_hat from
  // cancelling it (as in TunerTest.SpecWithoutFeasibleGainsIsReportedNotThrown).
  doc["variant"]["nominal_term"] = "reference";
  doc["bounds"]["gamma"] = {1e-4, 1e-3};
  doc["requirements"] = {{"max_abs_u", 5.0}};  // U stays 10 V, above every plant's bound
  doc["references"].erase(1);
  const auto out = f.dir / "gains.json";
  const auto r = RunPiezotune("tune --quiet --model " + Quote(f.model) + " --spec " +
                              Quote(f.Spec(doc)) + " --out " + Quote(out));
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("infeasible: column 30Hz"));
  EXPECT_THAT(r.out, HasSubstr("no gain table written"));
  EXPECT_FALSE(std::filesystem::exists(out));
}

// max_sensitivity_db is a hard constraint checked after the search: a bound no loop meets
// (0 dB: |S| of a loop with gain rises above 1 somewhere) makes the column infeasible.
TEST(TuneCliTest, AMissedSensitivityBoundMakesTheColumnInfeasible) {
  CliFixture f;
  nlohmann::json doc = SmallSpecJson();
  doc["references"].erase(1);
  doc["references"][0]["requirements"]["max_sensitivity_db"] = 0.0;
  const auto out = f.dir / "gains.json";
  const auto r = RunPiezotune("tune --quiet --model " + Quote(f.model) + " --spec " +
                              Quote(f.Spec(doc)) + " --out " + Quote(out));
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_THAT(r.out, ::testing::ContainsRegex(
                         "infeasible: column 30Hz: misses a required margin, max_sensitivity_db: "
                         "[0-9.]+ \\(required <= 0\\), limited by .*delay 0"))
      << r.out;
  EXPECT_FALSE(std::filesystem::exists(out));
  doc["references"][0]["requirements"]["max_sensitivity_db"] = 40.0;
  const auto loose = RunPiezotune("tune --quiet --model " + Quote(f.model) + " --spec " +
                                  Quote(f.Spec(doc)) + " --out " + Quote(out));
  EXPECT_EQ(loose.exit_code, 0) << loose.out << loose.err;
  EXPECT_THAT(loose.out, ::testing::ContainsRegex(
                             "sensitivity: peak \\|S\\| [0-9.]+ dB \\(required <= 40 dB\\) at "))
      << loose.out;
}

// The paper plant's +-10 % box: the 8 corners with dp -10 %, A +10 %, B -10 % need more
// than U = 10 V for the exact inverse of a 50 um sine (10.22 V with C -10 %, 10.16 V with
// C +10 %; docs/design.md "Delay, amplifier range, feasibility", checked by an independent
// implementation) or step (10.10 and 10.05 V). Under "infeasible": "error", tune names them and
// writes nothing.
TEST(TuneCliTest, PlantsNoControllerCanTrackUnderUAreNamedAndRefusedUnderError) {
  CliFixture f;
  nlohmann::json doc = SmallSpecJson();
  doc["robustness"]["corners"] = true;
  doc["infeasible"] = "error";
  const auto out = f.dir / "gains.json";
  std::filesystem::copy_file(DataFile("paper_table2.json"), out);
  const std::string before = ReadText(out);
  const auto r = RunPiezotune("tune --quiet --model " + Quote(f.model) + " --spec " +
                              Quote(f.Spec(doc)) + " --out " + Quote(out));
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("30Hz: corner a -10 %, b -10 %, dp -10 %, A +10 %, B -10 %, C -10 "
                               "%: needs 10.22 V > U = 10.00 V"));
  EXPECT_THAT(
      r.out,
      HasSubstr(
          "step: corner a -10 %, b -10 %, dp -10 %, A +10 %, B -10 %, C +10 %: needs 10.05 V"));
  EXPECT_THAT(r.out, HasSubstr("no gain table written"));
  std::size_t lines = 0;
  for (std::size_t at = r.out.find("needs "); at != std::string::npos;
       at = r.out.find("needs ", at + 1))
    ++lines;
  EXPECT_EQ(lines, 16u);             // 8 corners x 2 columns
  EXPECT_EQ(ReadText(out), before);  // what the user had is untouched
}

TEST(TuneCliTest, BadSpecExitsTwoWithOneLineNamingFileAndPath) {
  CliFixture f;
  nlohmann::json doc = SmallSpecJson();
  doc["algorithm"]["global"] = "simplex";
  const auto spec = f.Spec(doc, "bad.json");
  const auto out = f.dir / "gains.json";
  const auto r = RunPiezotune("tune --model " + Quote(f.model) + " --spec " + Quote(spec) +
                              " --out " + Quote(out));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(spec.string() + ": /algorithm/global: 'simplex' is not one of"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

// The tuner's progress line (every 5 s when stderr is a file) ends with the best cost of
// each column, "-" before its first evaluation and "*" while it has no feasible point.
bool EveryColumnFeasible(const std::string& log) {
  const auto line = log.rfind("infeasible so far) ");
  if (line == std::string::npos) return false;
  const std::string costs = log.substr(line, log.find('\n', line) - line);
  return costs.find('*') == std::string::npos && costs.find(" -") == std::string::npos;
}

// Starts a `tune` with a budget of minutes, sends `signal` once every column has
// feasible gains (far short of the budget), and waits for it to end.
ChildOutcome SignalALongTuneMidRun(CliFixture& f, const std::filesystem::path& out, int signal) {
  nlohmann::json doc = SmallSpecJson();
  doc["algorithm"]["global_evaluations"] = 200000;
  const auto spec = f.Spec(doc);
  const auto log = f.dir / "log.txt";
  const pid_t pid = SpawnPiezotune({"tune", "--model", f.model, "--spec", spec, "--out", out}, log);
  if (pid <= 0) {
    ADD_FAILURE() << "fork failed";
    return {};
  }
  const bool ready = WaitForLog(log, EveryColumnFeasible, 300.0);
  kill(pid, signal);
  const ChildOutcome outcome = WaitForChild(pid);
  EXPECT_TRUE(ready) << "no progress line with every column feasible:\n" << ReadText(log);
  return outcome;
}

// An interrupted tune never replaces the table the user had (complete or not): it writes
// what it has beside it, as gains.partial.json, and says where.
TEST(TuneCliTest, SigintWritesTheBestFeasibleResultBesideTheTargetMarkedIncomplete) {
  CliFixture f;
  const auto out = f.dir / "gains.json";
  std::filesystem::copy_file(DataFile("paper_table2.json"), out);  // a complete table the user had
  const std::string previous = ReadText(out);
  const ChildOutcome outcome = SignalALongTuneMidRun(f, out, SIGINT);
  const std::string log = ReadText(f.dir / "log.txt");
  EXPECT_EQ(outcome.exit_code, 130) << log;
  EXPECT_EQ(ReadText(out), previous);
  const auto partial = f.dir / "gains.partial.json";
  ASSERT_TRUE(std::filesystem::exists(partial)) << log;
  const GainTable table = ReadGainTable(partial);
  EXPECT_FALSE(table.complete);
  EXPECT_EQ(table.columns.size(), 2u);
  EXPECT_THAT(log, HasSubstr("INTERRUPTED"));
  EXPECT_THAT(log, HasSubstr("gain table: " + partial.string()));
}

// Outputs are checked before any work: an output that is an input, a missing or
// unwritable folder, a folder given as the file, a read-only target. Each is exit 2 with
// one line naming the option and the path, and every file is byte-identical afterwards.
TEST(OutputCheckTest, OutputsThatWouldLoseTheUsersFilesAreRefusedBeforeAnyWork) {
  CliFixture f;
  const std::string spec = f.Spec(SmallSpecJson());
  const auto model_copy = f.dir / "model.json";
  std::filesystem::copy_file(f.model, model_copy);
  const std::string model_text = ReadText(model_copy);
  const auto link = f.dir / "model_link.json";
  std::filesystem::create_symlink(model_copy, link);
  const auto hard = f.dir / "model_hard.json";
  std::filesystem::create_hard_link(model_copy, hard);
  const auto record = f.dir / "record.csv";
  std::filesystem::copy_file(DataFile("step_5V_100kHz.csv"), record);
  const std::string record_text = ReadText(record);
  const auto gains = f.dir / "gains.json";
  std::filesystem::copy_file(DataFile("paper_table2.json"), gains);
  const std::string gains_text = ReadText(gains);
  const auto read_only = f.dir / "read_only.json";
  std::filesystem::copy_file(DataFile("paper_table2.json"), read_only);
  std::filesystem::permissions(
      read_only, std::filesystem::perms::owner_read | std::filesystem::perms::group_read);
  struct Case {
    std::string arguments, expect;
  };
  const std::vector<Case> cases = {
      {"identify --data " + Quote(record) + " --out " + Quote(record),
       "--out " + record.string() + ": is also the input --data"},
      {"tune --quiet --model " + Quote(model_copy) + " --spec " + Quote(spec) + " --out " +
           Quote(model_copy),
       "is also the input --model"},
      {"tune --quiet --model " + Quote(model_copy) + " --spec " + Quote(spec) + " --out " +
           Quote(link),
       "is also the input --model"},
      {"tune --quiet --model " + Quote(model_copy) + " --spec " + Quote(spec) + " --out " +
           Quote(hard),
       "is also the input --model"},
      {"export --gains " + Quote(gains) + " --format json --out " + Quote(gains),
       "is also the input --gains"},
      {"tune --quiet --model " + Quote(model_copy) + " --spec " + Quote(spec) + " --out " +
           Quote(f.dir / "nodir/g.json"),
       "does not exist"},
      {"identify --data " + Quote(record) + " --out " + Quote(f.dir / ""), "is a folder"},
      {"export --gains " + Quote(gains) + " --format csv --out " + Quote(read_only), "read-only"},
  };
  for (const Case& c : cases) {
    const auto r = RunPiezotune(c.arguments);
    EXPECT_EQ(r.exit_code, 2) << c.arguments << "\n" << r.out << r.err;
    EXPECT_THAT(r.err, HasSubstr(c.expect)) << c.arguments;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  EXPECT_EQ(ReadText(model_copy), model_text);
  EXPECT_EQ(ReadText(record), record_text);
  EXPECT_EQ(ReadText(gains), gains_text);
  EXPECT_EQ(std::filesystem::status(read_only).permissions() & std::filesystem::perms::owner_write,
            std::filesystem::perms::none);
  EXPECT_FALSE(std::filesystem::exists(f.dir / "nodir"));
}

// A replaced file keeps its permission bits.
TEST(OutputCheckTest, AReplacedFileKeepsItsMode) {
  CliFixture f;
  const auto out = f.dir / "gains.csv";
  WriteText(out, "old\n");
  std::filesystem::permissions(out, std::filesystem::perms::owner_read |
                                        std::filesystem::perms::owner_write |
                                        std::filesystem::perms::group_read);  // 0640
  const auto r = RunPiezotune("export --gains " + Quote(DataFile("paper_table2.json")) +
                              " --format csv --out " + Quote(out));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(ReadText(out), "old\n");
  EXPECT_EQ(std::filesystem::status(out).permissions() & std::filesystem::perms::all,
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write |
                std::filesystem::perms::group_read);
}

TEST(TuneCliTest, SigkillMidRunLeavesThePreviousGainTableUntouched) {
  CliFixture f;
  const auto out = f.dir / "gains.json";
  std::filesystem::copy_file(DataFile("paper_table2.json"), out);  // what the user had
  const std::string previous = ReadText(out);
  const ChildOutcome outcome = SignalALongTuneMidRun(f, out, SIGKILL);
  EXPECT_EQ(outcome.signal, SIGKILL);
  EXPECT_EQ(ReadText(out), previous);
  std::vector<std::string> left;
  for (const auto& entry : std::filesystem::directory_iterator(f.dir.path()))
    left.push_back(entry.path().filename().string());
  std::sort(left.begin(), left.end());
  // What the tune had evaluated stays, for --resume.
  EXPECT_THAT(
      left, ::testing::ElementsAre("gains.checkpoint.jsonl", "gains.json", "log.txt", "spec.json"));
}

// A batched search on the small spec (CMA-ES and lockstep polishes through two rounds):
// a few seconds of work in some hundred batches.
nlohmann::json ResumableSpecJson() {
  nlohmann::json doc = SmallSpecJson();
  doc["algorithm"] = {{"global", "cmaes"},
                      {"global_evaluations", 480},
                      {"starts", 4},
                      {"local", "cobyla"},
                      {"local_evaluations", 60}};
  doc["analysis"]["rounds"] = 2;
  return doc;
}

std::size_t LineCount(const std::filesystem::path& path) {
  const std::string text = ReadText(path);
  return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
}

// kill -9 at three points of the run (after 10, 60 and 200 recorded batches), then
// --resume: each ends with the uninterrupted run's table, byte for byte, and removes its
// checkpoint. The user's previous table is untouched until then.
TEST(TuneResumeTest, KilledAtThreeRoundsEachResumeWritesTheUninterruptedTable) {
  CliFixture f;
  const auto spec = f.Spec(ResumableSpecJson());
  const auto whole = f.dir / "whole.json";
  const auto r = RunPiezotune("tune --quiet --model " + Quote(f.model) + " --spec " + Quote(spec) +
                              " --out " + Quote(whole));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_FALSE(std::filesystem::exists(f.dir / "whole.checkpoint.jsonl"))
      << "a finished tune removes its checkpoint";
  const std::string expected = ReadText(whole);
  for (const std::size_t records : {10u, 60u, 200u}) {
    SCOPED_TRACE("killed after " + std::to_string(records) + " batches");
    const auto out = f.dir / ("resumed_" + std::to_string(records) + ".json");
    const auto checkpoint = f.dir / ("resumed_" + std::to_string(records) + ".checkpoint.jsonl");
    WriteText(out, "previous\n");
    const auto log = f.dir / "log.txt";
    const pid_t pid =
        SpawnPiezotune({"tune", "--quiet", "--model", f.model, "--spec", spec, "--out", out}, log);
    ASSERT_GT(pid, 0);
    const bool reached = WaitForLog(
        log,
        [&](const std::string&) {
          return std::filesystem::exists(checkpoint) && LineCount(checkpoint) > records;
        },
        120.0);
    kill(pid, SIGKILL);
    EXPECT_EQ(WaitForChild(pid).signal, SIGKILL);
    ASSERT_TRUE(reached) << ReadText(log);
    EXPECT_EQ(ReadText(out), "previous\n");
    const auto resumed = RunPiezotune("tune --quiet --resume --model " + Quote(f.model) +
                                      " --spec " + Quote(spec) + " --out " + Quote(out));
    ASSERT_EQ(resumed.exit_code, 0) << resumed.out << resumed.err;
    EXPECT_EQ(ReadText(out), expected);
    EXPECT_FALSE(std::filesystem::exists(checkpoint));
  }
}

// Refused with exit 2 and one line naming the checkpoint, nothing touched: --resume with
// no checkpoint, a checkpoint of another spec (here: another seed), and a new tune where
// an unfinished one's checkpoint is.
TEST(TuneResumeTest, MissingMismatchedAndUnfinishedCheckpointsAreRefused) {
  CliFixture f;
  nlohmann::json doc = ResumableSpecJson();
  const auto spec = f.Spec(doc);
  doc["seed"] = 8;
  const auto other = f.Spec(doc, "other.json");
  const auto out = f.dir / "gains.json";
  const auto checkpoint = f.dir / "gains.checkpoint.jsonl";
  WriteText(out, "previous\n");
  const std::string tune =
      "tune --quiet --model " + Quote(f.model) + " --out " + Quote(out) + " --spec ";

  const auto missing = RunPiezotune(tune + Quote(spec) + " --resume");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr(checkpoint.string() + ": no checkpoint to resume"));
  EXPECT_EQ(std::count(missing.err.begin(), missing.err.end(), '\n'), 1) << missing.err;

  // An unfinished tune's checkpoint: the header and some batches (a kill after 20).
  const pid_t pid = SpawnPiezotune(
      {"tune", "--quiet", "--model", f.model, "--spec", spec, "--out", out}, f.dir / "log.txt");
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(WaitForLog(
      f.dir / "log.txt",
      [&](const std::string&) {
        return std::filesystem::exists(checkpoint) && LineCount(checkpoint) > 20;
      },
      120.0));
  kill(pid, SIGKILL);
  WaitForChild(pid);
  const std::string recorded = ReadText(checkpoint);

  const auto mismatched = RunPiezotune(tune + Quote(other) + " --resume");
  EXPECT_EQ(mismatched.exit_code, 2);
  EXPECT_THAT(mismatched.err,
              HasSubstr(checkpoint.string() + ": /fingerprint: the checkpoint is of another spec"));
  EXPECT_EQ(std::count(mismatched.err.begin(), mismatched.err.end(), '\n'), 1) << mismatched.err;

  const auto fresh = RunPiezotune(tune + Quote(spec));
  EXPECT_EQ(fresh.exit_code, 2);
  EXPECT_THAT(fresh.err,
              HasSubstr(checkpoint.string() + ": a checkpoint of an unfinished tune is there"));

  WriteText(f.dir / "not_a_checkpoint.jsonl", "{\"schema\": \"piezotune.gains\"}\n");
  const auto foreign = RunPiezotune(tune + Quote(spec) + " --resume --checkpoint " +
                                    Quote(f.dir / "not_a_checkpoint.jsonl"));
  EXPECT_EQ(foreign.exit_code, 2);
  EXPECT_THAT(foreign.err, HasSubstr("not_a_checkpoint.jsonl: not a piezotune checkpoint"));

  // Records that are not this run's under this run's header (a checkpoint pieced
  // together): the first replayed batch asks for other points, and is refused.
  const auto other_out = f.dir / "pieced.json";
  const auto other_checkpoint = f.dir / "pieced.checkpoint.jsonl";
  const pid_t other_pid =
      SpawnPiezotune({"tune", "--quiet", "--model", f.model, "--spec", other, "--out", other_out},
                     f.dir / "log.txt");
  ASSERT_GT(other_pid, 0);
  ASSERT_TRUE(WaitForLog(
      f.dir / "log.txt",
      [&](const std::string&) {
        return std::filesystem::exists(other_checkpoint) && LineCount(other_checkpoint) > 2;
      },
      120.0));
  kill(other_pid, SIGKILL);
  WaitForChild(other_pid);
  const std::string other_text = ReadText(other_checkpoint);
  WriteText(other_checkpoint, other_text.substr(0, other_text.find('\n') + 1) +
                                  recorded.substr(recorded.find('\n') + 1));
  const auto pieced = RunPiezotune("tune --quiet --resume --model " + Quote(f.model) + " --spec " +
                                   Quote(other) + " --out " + Quote(other_out));
  EXPECT_EQ(pieced.exit_code, 2);
  EXPECT_THAT(pieced.err, HasSubstr("was recorded for other points than this run asks for"))
      << pieced.err;
  EXPECT_FALSE(std::filesystem::exists(other_out));

  EXPECT_EQ(ReadText(out), "previous\n");
  EXPECT_EQ(ReadText(checkpoint), recorded);
}

}  // namespace
}  // namespace piezotune

namespace piezotune {
namespace {

TEST(UnknownWordTest, MistypedCommandsAndOptionsAreNamedWithTheNearestValidName) {
  const struct {
    std::string arguments, expect;
  } cases[] = {
      {"identify --dat x.csv --out m.json",
       "unknown option --dat for 'identify'; did you mean --data?"},
      {"validte", "unknown command 'validte'; did you mean 'validate'?"},
      {"tune --model m.json --spec s.json --out g.json --thread 1", "did you mean --threads?"},
      {"export --gains g.json --format=json --outt g.h",
       "unknown option --outt for 'export'; did you mean --out?"},
  };
  for (const auto& c : cases) {
    const auto r = testing_support::RunPiezotune(c.arguments);
    EXPECT_EQ(r.exit_code, 2) << c.arguments;
    EXPECT_THAT(r.err, ::testing::HasSubstr(c.expect)) << r.err;
  }
}

}  // namespace
}  // namespace piezotune
