// The `export` subcommand through the real binary.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "../test_support.hpp"

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using namespace testing_support;

const std::string kTable = DataFile("paper_table2.json");

TEST(ExportCliTest, PrintsToStdoutOrWritesTheFile) {
  const TempDir dir;
  auto r = RunPiezotune("export --gains " + kTable + " --format csv");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1 + 3);  // header + 3 columns
  EXPECT_THAT(
      r.out,
      HasSubstr("\n10Hz,\"sine:amplitude=5e-05,frequency=10\",2000,9e+05,3000,3000,0.3,inf,"));

  const auto header = dir / "gains.h";
  r = RunPiezotune("export --gains " + kTable + " --format c-header --column 30Hz --out " +
                   header.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "");  // the file, not stdout
  EXPECT_THAT(r.err, HasSubstr("wrote " + header.string()));
  const std::string text = ReadText(header);
  EXPECT_THAT(text, HasSubstr("piezotune_gains_30Hz"));
  EXPECT_THAT(text, Not(HasSubstr("piezotune_gains_1Hz")));
  EXPECT_THAT(text, HasSubstr("#define PIEZOTUNE_NUM_COLUMNS 1"));

  r = RunPiezotune("export --gains " + kTable + " --format json --column 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["columns"].size(), 1u);
  EXPECT_EQ(j["columns"][0]["name"], "10Hz");
  EXPECT_EQ(j["columns"][0]["gains"]["alpha"], 9e5);

  r = RunPiezotune("export --gains " + kTable + " --format matlab");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("piezotune_gains_30Hz.alpha = 5800000;"));
}

TEST(ExportCliTest, BadInputIsExitCode2AndLeavesNoFile) {
  const TempDir dir;
  const auto out = dir / "gains.h";
  auto r = RunPiezotune("export --gains " + kTable + " --format xml --out " + out.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--format"));
  r = RunPiezotune("export --gains " + kTable + " --format c-header --column 99Hz --out " +
                   out.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("no column '99Hz'"));
  WriteText(dir / "bad.json", R"({"schema": "piezotune.gains", "version": 1, "sample_time": -1})");
  r = RunPiezotune("export --gains " + (dir / "bad.json").string() + " --format csv --out " +
                   out.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("bad.json: /sample_time"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_FALSE(std::filesystem::exists(out));
  // No temporary file left behind either.
  for (const auto& entry : std::filesystem::directory_iterator(dir.path()))
    EXPECT_EQ(entry.path().filename(), "bad.json");
}

TEST(ExportCliTest, TheControllerAsCIsTwoFilesOrNothing) {
  const TempDir dir;
  const std::string model = DataFile("paper_model.json");
  const auto source = dir / "stage.c";
  auto r = RunPiezotune("export --gains " + kTable + " --model " + model +
                        " --format c --prefix stage --out " + source.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("wrote " + source.string() + " and " + (dir / "stage.h").string()));
  EXPECT_THAT(ReadText(source), HasSubstr("#include \"stage.h\""));
  EXPECT_THAT(ReadText(dir / "stage.h"), HasSubstr("double stage_step(stage_state *s, double y"));
  EXPECT_THAT(ReadText(dir / "stage.h"), HasSubstr("#ifndef STAGE_H_"));

  const TempDir empty;
  const auto out = empty / "x.c";
  for (const std::string& args : {
           " --format c --out " + out.string(),  // no --model
           " --model " + model + " --format c --prefix 9x --out " +
               out.string(),  // not an identifier
           " --model " + model + " --format c --out " + (empty / "x.txt").string(),  // not FILE.c
           " --model " + model + " --format c",                                      // no --out
           " --model " + model + " --format json",  // --model without c
       }) {
    SCOPED_TRACE(args);
    r = RunPiezotune("export --gains " + kTable + args);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.out, "");
  }
  EXPECT_TRUE(std::filesystem::is_empty(empty.path()));
}

TEST(ExportCliTest, TheModelAsStateSpaceNeedsTheModelAndNoColumn) {
  const TempDir dir;
  const std::string model = DataFile("paper_model.json");
  const auto out = dir / "plant.m";
  auto r = RunPiezotune("export --gains " + kTable + " --model " + model +
                        " --format ss-matlab --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "piezotune export: wrote " + out.string() + " (ss-matlab, Ts = 2e-04 s)\n");
  EXPECT_THAT(ReadText(out), HasSubstr("\nsys_c = ss(A, B, C, D, 'StateName', state_names"));
  r = RunPiezotune("export --gains " + kTable + " --model " + model + " --format ss-python");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("\nAd = np.array([\n"));

  // Refused: one line, exit 2, the existing output untouched.
  WriteText(out, "kept");
  WriteText(dir / "bad_model.json", R"({"schema": "piezotune.model", "version": 1,
    "parameters": {"a": 4.4209e-9, "b": 3.7378e-6, "dp": 6.8e-6, "A": 3.08e-6, "B": 0.01,
                   "C": 0.0411, "U": 10}})");
  const std::string to = " --out " + out.string();
  const std::pair<std::string, std::string> cases[] = {
      {" --format ss-python" + to, "--format ss-python: --model is required (the model to export)"},
      {" --model " + model + " --format ss-matlab --column 1Hz" + to,
       "--column: --format ss-matlab exports the model at the table's Ts, which every column "
       "shares; drop --column"},
      {" --model " + model + " --format ss-matlab --prefix stage" + to,
       "--prefix is an option of --format c"},
      {" --model " + model + " --format csv" + to,
       "--model is an option of --format c, ss-matlab and ss-python"},
      {" --model " + out.string() + " --format ss-python --out " + out.string(),
       "--out " + out.string() + ": is also the input --model " + out.string() +
           "; refusing to overwrite it (choose another output file)"},
      {" --model " + (dir / "bad_model.json").string() + " --format ss-python" + to,
       (dir / "bad_model.json").string() + ": /parameters/B"},
  };
  for (const auto& [args, message] : cases) {
    SCOPED_TRACE(args);
    r = RunPiezotune("export --gains " + kTable + args);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_THAT(r.err, HasSubstr("piezotune export: error: " + message));
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(ReadText(out), "kept");
  }
}

}  // namespace
}  // namespace piezotune
