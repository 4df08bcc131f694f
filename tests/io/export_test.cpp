// Gain-table exports: the C header compiles as C99 and C++ with warnings as errors, a
// program built from it prints back the exact doubles of the gain table, and the
// header, MATLAB and CSV texts parse back to the same numbers.
#include "piezotune/io/export.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <regex>
#include <sstream>

#include "../test_support.hpp"
#include "piezotune/error.hpp"

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using namespace testing_support;

// A table whose numbers are awkward in decimal (0.1 + 0.2, 1/3, 1e-300, 2^53 + 2), so
// that any rounding on the way would show as a bit difference.
GainTable AwkwardTable() {
  GainTable t;
  t.model_file = "model */ with a comment end.json";
  t.model_sha256 = "abc123";
  t.sample_time = 1.0 / 30000.0;
  t.saturation = VoltageRange(0.1 + 0.2, 150.0 / 7.0);  // an off-zero range, awkward ends
  t.variant.control_law = ControlLawForm::kLyapunov;
  t.variant.nominal_term = NominalTerm::kReference;
  t.variant.hysteresis_feedforward = true;
  t.variant.observer_model = ObserverModel::kModelBased;
  t.variant.discretization = ObserverDiscretization::kImplicit;
  t.variant.substeps = 1;  // implicit takes one sub-step; 1 also differs from the default 20
  t.seed = 42;
  GainColumn a;
  a.name = "1Hz";
  a.reference = ParseSignal("sine:amplitude=5e-05,frequency=1", "test");
  a.gains = {1.0 / 3.0, 9007199254740994.0, 1e-300, 6.02214076e23, 0.0, 2.5e-7};
  GainColumn b;
  b.name = "30 Hz \"fast\"?";  // quotes, a space and a '?' (trigraph bait)
  b.reference = ParseSignal("step:height=5e-05", "test");
  b.gains = {120, 2000, 1500, 1500, 0.3, std::numeric_limits<double>::infinity()};
  t.columns = {a, b};
  return t;
}

// The table as read back from its own JSON file, as the export command sees it.
GainTable ThroughFile(const GainTable& table, const TempDir& dir) {
  const auto path = dir / "gains.json";
  WriteGainTable(path, table);
  return ReadGainTable(path);
}

std::map<std::string, double> Numbers(const GainTable& t, const GainColumn& c) {
  return {{"beta", c.gains.beta},         {"alpha", c.gains.alpha},
          {"lambda1", c.gains.lambda1},   {"lambda2", c.gains.lambda2},
          {"gamma", c.gains.gamma},       {"theta_max", c.gains.theta_max},
          {"sample_time", t.sample_time}, {"saturation", t.saturation.scale()},
          {"u_min", t.saturation.min},    {"u_max", t.saturation.max}};
}

// Bit-exact comparison of doubles (EXPECT_EQ on doubles is exact; this names the field).
void ExpectSameBits(double got, double want, const std::string& what) {
  if (std::isinf(want)) {
    EXPECT_TRUE(std::isinf(got) && got > 0) << what << ": got " << got;
  } else {
    EXPECT_EQ(got, want) << what;
  }
}

double ParseNumber(const std::string& text) {
  if (text == "DBL_MAX") return std::numeric_limits<double>::max();
  if (text == "Inf" || text == "inf") return std::numeric_limits<double>::infinity();
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  EXPECT_EQ(*end, '\0') << "not a whole number: '" << text << "'";
  return v;
}

TEST(ExportTest, HeaderNumbersParseBackToTheJsonValuesBitForBit) {
  const TempDir dir;
  const GainTable table = ThroughFile(AwkwardTable(), dir);
  const std::string header = ExportGainTable(table, ExportFormat::kCHeader, "gains.json");
  // Each struct: "static const piezotune_gains piezotune_gains_<id> ... = {", then one
  // "  <value>,  /* <field> */" line per field, then "};".
  const std::regex open(
      R"(static const piezotune_gains (piezotune_gains_\w+) PIEZOTUNE_UNUSED = \{)");
  const std::regex field(R"(^  (.*),\s*/\* (\w+) \*/$)");
  std::istringstream in(header);
  std::vector<std::map<std::string, std::string>> blocks;
  std::vector<std::string> names;
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (std::regex_search(line, m, open)) {
      inside = true;
      names.push_back(m[1]);
      blocks.emplace_back();
    } else if (inside && line == "};") {
      inside = false;
    } else if (inside && std::regex_match(line, m, field)) {
      blocks.back()[m[2]] = m[1];
    }
  }
  ASSERT_EQ(blocks.size(), 2u);
  EXPECT_EQ(names[0], "piezotune_gains_1Hz");
  EXPECT_EQ(names[1], "piezotune_gains_30_Hz__fast__");
  for (std::size_t i = 0; i < 2; ++i) {
    const auto want = Numbers(table, table.columns[i]);
    for (const auto& [key, value] : want) {
      ASSERT_TRUE(blocks[i].count(key)) << key;
      const double got = ParseNumber(blocks[i][key]);
      if (key == "theta_max" && std::isinf(value)) {
        EXPECT_EQ(blocks[i]["has_theta_bound"], "0");
        EXPECT_EQ(got, std::numeric_limits<double>::max());
      } else {
        ExpectSameBits(got, value, names[i] + "." + key);
      }
    }
    EXPECT_EQ(blocks[i]["control_law"], "PIEZOTUNE_CONTROL_LAW_LYAPUNOV");
    EXPECT_EQ(blocks[i]["nominal_term"], "PIEZOTUNE_NOMINAL_TERM_REFERENCE");
    EXPECT_EQ(blocks[i]["observer_model"], "PIEZOTUNE_OBSERVER_MODEL_MODEL_BASED");
    EXPECT_EQ(blocks[i]["discretization"], "PIEZOTUNE_DISCRETIZATION_IMPLICIT");
    EXPECT_EQ(blocks[i]["hysteresis_feedforward"], "1");
    EXPECT_EQ(blocks[i]["substeps"], "1");
  }
  EXPECT_EQ(blocks[0]["has_theta_bound"], "1");
  EXPECT_EQ(blocks[1]["name"], R"("30 Hz \"fast\"\?")");
  // The model name's "*/" must not end the comment early.
  EXPECT_THAT(header, HasSubstr("model * / with a comment end.json"));
}

// Compiles `source` with `compiler` and `flags`, runs it, returns its stdout; skips the
// test when the compiler is absent.
std::string CompileAndRun(const std::string& compiler, const std::string& flags,
                          const std::filesystem::path& source, const TempDir& dir) {
  const auto binary = dir / ("prog_" + source.stem().string());
  const auto log = dir / "compile.log";
  const std::string compile = "'" + compiler + "' " + flags + " -I'" + dir.path().string() + "' '" +
                              source.string() + "' -o '" + binary.string() + "' >'" + log.string() +
                              "' 2>&1";
  const int status = std::system(compile.c_str());
  EXPECT_EQ(status, 0) << compile << "\n" << ReadText(log);
  if (status != 0) return "";
  const auto out = dir / "run.out";
  EXPECT_EQ(std::system(("'" + binary.string() + "' >'" + out.string() + "'").c_str()), 0);
  return ReadText(out);
}

// Prints every number of every column with %a (exact hexadecimal), one per line:
// "<column index> <field> <value>".
const char* kPrintProgram = R"(#include <math.h>
#include <stdio.h>
#include "gains.h"
int main(void) {
  int i;
  for (i = 0; i < PIEZOTUNE_NUM_COLUMNS; ++i) {
    const piezotune_gains *g = piezotune_gain_columns[i];
    printf("%d name %s\n", i, g->name);
    printf("%d beta %a\n", i, g->beta);
    printf("%d alpha %a\n", i, g->alpha);
    printf("%d lambda1 %a\n", i, g->lambda1);
    printf("%d lambda2 %a\n", i, g->lambda2);
    printf("%d gamma %a\n", i, g->gamma);
    printf("%d theta_max %a\n", i, g->has_theta_bound ? g->theta_max : (double)INFINITY);
    printf("%d sample_time %a\n", i, g->sample_time);
    printf("%d saturation %a\n", i, g->saturation);
    printf("%d u_min %a\n", i, g->u_min);
    printf("%d u_max %a\n", i, g->u_max);
    printf("%d codes %d %d %d %d %d %d\n", i, (int)g->control_law, (int)g->nominal_term,
           g->hysteresis_feedforward, (int)g->observer_model, (int)g->discretization, g->substeps);
  }
  return 0;
}
)";

void CheckCompiledOutput(const std::string& output, const GainTable& table) {
  std::istringstream in(output);
  std::map<std::pair<int, std::string>, std::string> values;
  for (std::string line; std::getline(in, line);) {
    std::istringstream words(line);
    int index;
    std::string key;
    words >> index >> key;
    std::string rest;
    std::getline(words, rest);
    values[{index, key}] = rest.substr(1);
  }
  ASSERT_EQ(values.size(), 12u * table.columns.size()) << output;
  const Variant& v = table.variant;
  const std::string codes =
      std::to_string(ExportCode(v.control_law)) + " " + std::to_string(ExportCode(v.nominal_term)) +
      " " + (v.hysteresis_feedforward ? "1 " : "0 ") +
      std::to_string(ExportCode(v.observer_model)) + " " +
      std::to_string(ExportCode(v.discretization)) + " " + std::to_string(v.substeps);
  for (std::size_t i = 0; i < table.columns.size(); ++i) {
    const int index = static_cast<int>(i);
    EXPECT_EQ(values[std::pair(index, std::string("name"))], table.columns[i].name);
    EXPECT_EQ(values[std::pair(index, std::string("codes"))], codes);
    for (const auto& [key, want] : Numbers(table, table.columns[i]))
      ExpectSameBits(std::strtod(values[{index, key}].c_str(), nullptr), want,
                     table.columns[i].name + "." + key);
  }
}

TEST(ExportTest, HeaderCompilesAsC99AndCxxWithWarningsAsErrorsAndCarriesExactValues) {
  const TempDir dir;
  for (const auto& [label, original] :
       {std::pair{"awkward", AwkwardTable()},
        std::pair{"table2", ReadGainTable(DataFile("paper_table2.json"))}}) {
    SCOPED_TRACE(label);
    const GainTable table = ThroughFile(original, dir);
    WriteText(dir / "gains.h", ExportGainTable(table, ExportFormat::kCHeader, "gains.json"));
    WriteText(dir / "print.c", kPrintProgram);
    WriteText(dir / "print.cpp", kPrintProgram);
    // Two inclusions in one unit: the include guard must hold.
    WriteText(dir / "twice.c",
              "#include \"gains.h\"\n#include \"gains.h\"\nint main(void) { return 0; }\n");
    const std::string strict = "-Wall -Wextra -Werror -pedantic";
    CheckCompiledOutput(
        CompileAndRun(PIEZOTUNE_C_COMPILER, "-std=c99 " + strict, dir / "print.c", dir), table);
    CheckCompiledOutput(
        CompileAndRun(PIEZOTUNE_CXX_COMPILER, "-std=c++11 " + strict, dir / "print.cpp", dir),
        table);
    // Unused constants must not warn even with the strictest unused-variable level.
    CompileAndRun(PIEZOTUNE_C_COMPILER, "-std=c99 " + strict + " -Wunused-const-variable=2",
                  dir / "twice.c", dir);
  }
}

TEST(ExportTest, MatlabScriptDefinesTheSameValues) {
  const TempDir dir;
  const GainTable table = ThroughFile(AwkwardTable(), dir);
  const std::string script = ExportGainTable(table, ExportFormat::kMatlab, "gains.json");
  const std::regex assignment(R"(^(piezotune_gains_\w+)\.(\w+) = (.*);$)");
  std::map<std::string, std::map<std::string, std::string>> fields;
  std::istringstream in(script);
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (std::regex_match(line, m, assignment)) {
      fields[m[1]][m[2]] = m[3];
    } else if (!line.empty()) {
      EXPECT_TRUE(line[0] == '%' || line.find(" = struct();") != std::string::npos ||
                  line.rfind("piezotune_gain_columns = {", 0) == 0)
          << "unexpected line: " << line;
    }
  }
  ASSERT_EQ(fields.size(), 2u);
  const std::string ids[] = {"piezotune_gains_1Hz", "piezotune_gains_30_Hz__fast__"};
  for (std::size_t i = 0; i < 2; ++i) {
    auto& f = fields[ids[i]];
    for (const auto& [key, want] : Numbers(table, table.columns[i]))
      ExpectSameBits(ParseNumber(f[key]), want, ids[i] + "." + key);
    EXPECT_EQ(f["control_law"], "'lyapunov'");
    EXPECT_EQ(f["control_law_code"], "1");
    EXPECT_EQ(f["nominal_term_code"], "2");
    EXPECT_EQ(f["observer_model"], "'model_based'");
    EXPECT_EQ(f["discretization_code"], "1");
    EXPECT_EQ(f["hysteresis_feedforward"], "true");
    EXPECT_EQ(f["substeps"], "1");
  }
  EXPECT_EQ(fields[ids[0]]["has_theta_bound"], "true");
  EXPECT_EQ(fields[ids[1]]["has_theta_bound"], "false");
  EXPECT_EQ(fields[ids[1]]["name"], "'30 Hz \"fast\"?'");
  EXPECT_THAT(
      script,
      HasSubstr("piezotune_gain_columns = {piezotune_gains_1Hz, piezotune_gains_30_Hz__fast__};"));
}

TEST(ExportTest, CsvHasOneRowPerColumnWithTheSameValues) {
  const TempDir dir;
  const GainTable table = ThroughFile(AwkwardTable(), dir);
  const std::string csv = ExportGainTable(table, ExportFormat::kCsv, "gains.json");
  std::istringstream in(csv);
  std::string header, row1, row2, extra;
  std::getline(in, header);
  std::getline(in, row1);
  std::getline(in, row2);
  EXPECT_FALSE(std::getline(in, extra));
  EXPECT_EQ(
      header,
      "name,reference,beta,alpha,lambda1,lambda2,gamma,theta_max_m,sample_time_s,saturation_V,u_"
      "min_V,u_max_V,"
      "control_law,nominal_term,hysteresis_feedforward,observer_model,discretization,substeps,"
      "delay_compensation,compensated_delay,harmonics,harmonic_gain,harmonic_phase,frequency_Hz");
  auto split = [](const std::string& line) {
    std::vector<std::string> cells;
    std::string cell;
    bool quoted = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
      const char ch = line[i];
      if (quoted && ch == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cell += '"';
        ++i;
      } else if (ch == '"')
        quoted = !quoted;
      else if (ch == ',' && !quoted) {
        cells.push_back(cell);
        cell.clear();
      } else
        cell += ch;
    }
    cells.push_back(cell);
    return cells;
  };
  const auto first = split(row1), second = split(row2);
  ASSERT_EQ(first.size(), 24u);
  ASSERT_EQ(second.size(), 24u);
  EXPECT_EQ(second[0], "30 Hz \"fast\"?");
  EXPECT_EQ(first[1], "sine:amplitude=5e-05,frequency=1");
  const char* keys[] = {"beta",      "alpha",       "lambda1",    "lambda2", "gamma",
                        "theta_max", "sample_time", "saturation", "u_min",   "u_max"};
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& cells = i == 0 ? first : second;
    const auto want = Numbers(table, table.columns[i]);
    for (std::size_t k = 0; k < 10; ++k)
      ExpectSameBits(ParseNumber(cells[2 + k]), want.at(keys[k]), keys[k]);
    EXPECT_EQ(cells[12], "lyapunov");
    EXPECT_EQ(cells[17], "1");
  }
  EXPECT_EQ(second[7], "inf");
}

TEST(ExportTest, JsonExportReadsBackAsTheSameTable) {
  const TempDir dir;
  const GainTable table = ThroughFile(AwkwardTable(), dir);
  WriteText(dir / "again.json", ExportGainTable(table, ExportFormat::kJson, "gains.json"));
  const GainTable again = ReadGainTable(dir / "again.json");
  ASSERT_EQ(again.columns.size(), table.columns.size());
  for (std::size_t i = 0; i < table.columns.size(); ++i)
    for (const auto& [key, want] : Numbers(table, table.columns[i]))
      ExpectSameBits(Numbers(again, again.columns[i]).at(key), want, key);
  EXPECT_EQ(again.variant.substeps, 1);
}

TEST(ExportTest, RefusesClashingIdentifiersAndNonFiniteGains) {
  GainTable t = AwkwardTable();
  t.columns[1].name = "1Hz?";  // -> 1Hz_
  t.columns.push_back(t.columns[1]);
  t.columns[2].name = "1Hz!";  // -> 1Hz_ as well
  EXPECT_THAT(
      [&] { ExportGainTable(t, ExportFormat::kCHeader, "g.json"); },
      ::testing::ThrowsMessage<InputError>(HasSubstr("columns '1Hz?' and '1Hz!' both export")));
  GainTable n = AwkwardTable();
  n.columns[0].gains.alpha = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT([&] { ExportGainTable(n, ExportFormat::kCsv, "g.json"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("/columns/0/gains/alpha")));
  GainTable c = AwkwardTable();
  c.columns[0].name = "tab\there";
  EXPECT_THAT([&] { ExportGainTable(c, ExportFormat::kMatlab, "g.json"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("control character")));
  EXPECT_THAT([] { ParseExportFormat("xml"); }, ::testing::ThrowsMessage<std::invalid_argument>(
                                                    HasSubstr("json, c-header, matlab, csv")));
}

}  // namespace
}  // namespace piezotune

namespace piezotune {
namespace {

// Version 2 of the gain table adds per-column variants and delay compensation; a
// version 1 table (no such fields) still reads, every column on the table's variant.
TEST(GainTableVersionTest, AVersionOneTableStillReadsAndAColumnVariantRoundTrips) {
  const nlohmann::json v1 = nlohmann::json::parse(R"({
    "schema": "piezotune.gains", "version": 1, "sample_time": 2e-4, "saturation": 10,
    "variant": {"control_law": "lyapunov", "nominal_term": "reference", "discretization": "implicit"},
    "columns": [{"name": "1Hz", "reference": "sine:amplitude=5e-05,frequency=1",
                 "gains": {"beta": 1, "alpha": 2, "lambda1": 3, "lambda2": 4, "gamma": 0.5}}]})");
  GainTable table = GainTableFromJson(v1, "v1.json");
  ASSERT_EQ(table.columns.size(), 1u);
  EXPECT_FALSE(table.columns[0].variant.has_value());
  EXPECT_EQ(table.variant_of(table.columns[0]).delay_compensation, DelayCompensation::kNone);
  EXPECT_EQ(table.variant_of(table.columns[0]).compensated_delay, 0);

  GainColumn step = table.columns[0];
  step.name = "step";
  step.variant = table.variant;
  step.variant->nominal_term = NominalTerm::kNone;
  step.variant->delay_compensation = DelayCompensation::kAligned;
  step.variant->compensated_delay = 1;
  table.columns.push_back(step);
  const nlohmann::json written = GainTableToJson(table);
  EXPECT_EQ(written.at("version"), 2);
  const GainTable back = GainTableFromJson(written, "v2.json");
  EXPECT_FALSE(back.columns[0].variant.has_value());
  ASSERT_TRUE(back.columns[1].variant.has_value());
  EXPECT_EQ(back.variant_of(back.columns[1]).nominal_term, NominalTerm::kNone);
  EXPECT_EQ(back.variant_of(back.columns[1]).delay_compensation, DelayCompensation::kAligned);
  EXPECT_EQ(back.variant_of(back.columns[1]).compensated_delay, 1);
  EXPECT_EQ(ScenarioForColumn(PlantParameters{}, back, back.columns[1]).variant.compensated_delay,
            1);
  EXPECT_EQ(ScenarioForColumn(PlantParameters{}, back, back.columns[0]).variant.nominal_term,
            NominalTerm::kReference);
}

}  // namespace
}  // namespace piezotune
