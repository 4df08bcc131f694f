#include "piezotune/io/csv.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "piezotune/error.hpp"
#include "piezotune/io/results_io.hpp"

namespace piezotune {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::ThrowsMessage;

// Unit conversions and values printed with few digits are exact to a few ulps.
constexpr double kRelativeTolerance = 1e-12;

// A real file in the temporary directory, unique per process and test, removed at the end.
class TempCsv {
 public:
  explicit TempCsv(const std::string& content, const std::string& name = "record") {
    static std::atomic<int> counter{0};
    path_ = fs::temp_directory_path() / ("piezotune_csv_test_" + std::to_string(::getpid()) + "_" +
                                         std::to_string(counter++) + "_" + name + ".csv");
    std::ofstream out(path_, std::ios::binary);
    out << content;
  }
  TempCsv(const TempCsv&) = delete;
  TempCsv& operator=(const TempCsv&) = delete;
  ~TempCsv() {
    std::error_code ignored;
    fs::remove(path_, ignored);
  }
  const fs::path& path() const { return path_; }
  std::string file() const { return path_.string(); }

 private:
  fs::path path_;
};

// n rows "t,u,y" with t = k*ts, u = 1 + k, y = 2*k (in the header's units).
std::string Rows(int n, double ts = 0.001, const std::string& delimiter = ",",
                 const std::string& eol = "\n") {
  std::string out;
  for (int k = 0; k < n; ++k) {
    char line[96];
    std::snprintf(line, sizeof(line), "%.6f%s%d%s%d%s", k * ts, delimiter.c_str(), 1 + k,
                  delimiter.c_str(), 2 * k, eol.c_str());
    out += line;
  }
  return out;
}

void ExpectNear(double actual, double expected) {
  EXPECT_NEAR(actual, expected, kRelativeTolerance * std::abs(expected)) << "expected " << expected;
}

// Reads `content` with `options` and expects an InputError containing the file name
// and every fragment.
template <typename... Fragments>
void ExpectError(const std::string& content, const CsvOptions& options,
                 const Fragments&... fragments) {
  const TempCsv csv(content);
  EXPECT_THAT(
      [&] { ReadRecord(csv.path(), options); },
      ThrowsMessage<InputError>(AllOf(HasSubstr(csv.file() + ": "), HasSubstr(fragments)...)))
      << content.substr(0, 200);
}

// ---- good formats ----------------------------------------------------------------------

TEST(CsvReadRecordTest, ReadsPlainSiColumns) {
  const TempCsv csv("t_s,u_V,y_m\n" + Rows(20));
  const Record r = ReadRecord(csv.path());
  ASSERT_EQ(r.size(), 20u);
  EXPECT_EQ(r.file, csv.file());
  EXPECT_EQ(r.time_column, "t_s");
  EXPECT_EQ(r.input_column, "u_V");
  EXPECT_EQ(r.output_column, "y_m");
  EXPECT_EQ(r.time_unit, "s");
  EXPECT_EQ(r.input_unit, "V");
  EXPECT_EQ(r.output_unit, "m");
  ExpectNear(r.sample_time, 0.001);
  EXPECT_LT(r.jitter, 1e-9);
  EXPECT_FALSE(r.resampled);
  ExpectNear(r.t[19], 0.019);
  EXPECT_EQ(r.u[3], 4.0);
  EXPECT_EQ(r.y[3], 6.0);
}

TEST(CsvReadRecordTest, ConvertsUnitSuffixesToSi) {
  const TempCsv csv("t_ms,u_mV,y_um\n" + Rows(12, 1.0));
  const Record r = ReadRecord(csv.path());
  ExpectNear(r.sample_time, 1e-3);
  ExpectNear(r.t[5], 5e-3);
  ExpectNear(r.u[5], 6e-3);
  ExpectNear(r.y[5], 10e-6);
  EXPECT_EQ(r.time_column, "t_ms");
  EXPECT_EQ(r.output_column, "y_um");
}

TEST(CsvReadRecordTest, AcceptsEveryUnitOfEachQuantity) {
  struct Case {
    const char* header;
    double time_scale, input_scale, output_scale;
  };
  for (const Case& c :
       {Case{"time_s,voltage_V,displacement_m", 1, 1, 1}, Case{"t_us,u_kV,y_nm", 1e-6, 1e3, 1e-9},
        Case{"t_ns,input_V,output_mm", 1e-9, 1, 1e-3},
        Case{"TIME_ms,VOLTAGE_mV,Y_um", 1e-3, 1e-3, 1e-6}, Case{"t_sec,v_V,x_m", 1, 1, 1},
        Case{"t_\xC2\xB5s,u_V,deflection_\xC2\xB5m", 1e-6, 1, 1e-6},
        Case{"time_s,u_applied_V,position_um", 1, 1, 1e-6}}) {
    SCOPED_TRACE(c.header);
    const TempCsv csv(std::string(c.header) + "\n" + Rows(12, 1.0));
    const Record r = ReadRecord(csv.path());
    ExpectNear(r.t[4], 4.0 * c.time_scale);
    ExpectNear(r.u[4], 5.0 * c.input_scale);
    ExpectNear(r.y[4], 8.0 * c.output_scale);
  }
}

TEST(CsvReadRecordTest, ReadsSemicolonsCrlfBomBracketUnitsAndDecimalCommas) {
  std::string content =
      "\xEF\xBB\xBF"
      "Time [ms];Voltage (V);Displacement [um]\r\n";
  for (int k = 0; k < 12; ++k)
    content += std::to_string(k) + ",5;" + std::to_string(k) + ",25;-" + std::to_string(k) + "\r\n";
  const TempCsv csv(content);
  const Record r = ReadRecord(csv.path());
  ASSERT_EQ(r.size(), 12u);
  EXPECT_EQ(r.time_column, "Time [ms]");
  EXPECT_EQ(r.input_column, "Voltage (V)");
  ExpectNear(r.t[0], 0.5e-3);
  ExpectNear(r.t[3], 3.5e-3);
  ExpectNear(r.u[3], 3.25);
  ExpectNear(r.y[3], -3e-6);
  ExpectNear(r.sample_time, 1e-3);
}

TEST(CsvReadRecordTest, ReadsTabsQuotesSpacesPlusSignsAndTextColumns) {
  std::string content = "\"note\"\t \"t_ms\" \t\"u_V\"\t\"y_nm\"\n";
  for (int k = 0; k < 12; ++k)
    content += "run a, take " + std::to_string(k) + "\t " + std::to_string(k) + " \t\"+" +
               std::to_string(k) + "\"\t" + std::to_string(k) + "e1\n";
  const TempCsv csv(content);
  const Record r = ReadRecord(csv.path());
  ASSERT_EQ(r.size(), 12u);
  EXPECT_EQ(r.time_column, "t_ms");
  ExpectNear(r.t[7], 7e-3);
  EXPECT_EQ(r.u[7], 7.0);
  ExpectNear(r.y[7], 70e-9);
}

TEST(CsvReadRecordTest, AcceptsTrailingBlankLinesAndAMissingFinalNewline) {
  for (const std::string& tail :
       {std::string("\n\n"), std::string("\r\n  \r\n"), std::string("")}) {
    std::string rows = Rows(12);
    if (tail.empty()) rows.pop_back();  // no newline after the last row
    const TempCsv csv("t_s,u_V,y_m\n" + rows + tail);
    EXPECT_EQ(ReadRecord(csv.path()).size(), 12u);
  }
}

TEST(CsvReadRecordTest, ColumnsAndUnitsChosenByOption) {
  const TempCsv csv("Stamp,Cmd,Pos,y\n" + [] {
    std::string out;
    for (int k = 0; k < 12; ++k)
      out += std::to_string(k) + "," + std::to_string(k) + "," + std::to_string(3 * k) + ",junk\n";
    return out;
  }());
  CsvOptions options;
  options.time_column = "stamp";  // case-insensitive
  options.input_column = "Cmd";
  options.output_column = "POS";
  options.time_unit = "ms";
  options.input_unit = "mV";
  options.output_unit = "um";
  const Record r = ReadRecord(csv.path(), options);
  EXPECT_EQ(r.time_column, "Stamp");
  EXPECT_EQ(r.input_column, "Cmd");
  EXPECT_EQ(r.output_column, "Pos");
  ExpectNear(r.t[2], 2e-3);
  ExpectNear(r.u[2], 2e-3);
  ExpectNear(r.y[2], 6e-6);
}

TEST(CsvReadRecordTest, OptionUnitOverridesAnUnrecognisedSuffixAndAgreesWithAMatchingOne) {
  const TempCsv csv("t_ms,u_V,y_raw\n" + Rows(12, 1.0));
  CsvOptions options;
  options.output_unit = "nm";
  options.time_unit = "ms";  // same as the suffix: fine
  const Record r = ReadRecord(csv.path(), options);
  EXPECT_EQ(r.output_column, "y_raw");
  ExpectNear(r.y[3], 6e-9);
  ExpectNear(r.t[3], 3e-3);
}

TEST(CsvReadRecordTest, PrefersTheBestNameAndIgnoresNamesWithForeignSuffixes) {
  // y beats x; y_hat is not a unit suffix and is passed over since y_um exists.
  const TempCsv csv("t_s,u_V,x_m,y_hat,y_um\n" + [] {
    std::string out;
    for (int k = 0; k < 12; ++k) out += std::to_string(k) + ",1,2,3," + std::to_string(k) + "\n";
    return out;
  }());
  const Record r = ReadRecord(csv.path());
  EXPECT_EQ(r.output_column, "y_um");
  ExpectNear(r.y[5], 5e-6);
}

TEST(CsvReadRecordTest, ReadsBackWhatResultsIoWrites) {
  Trace trace;
  for (int k = 0; k < 50; ++k) {
    const double t = 2e-4 * k;
    for (auto* v :
         {&trace.xd, &trace.x, &trace.x1_hat, &trace.x2_hat, &trace.x_dot, &trace.x_dot_mean,
          &trace.u_cmd, &trace.h, &trace.theta_hat, &trace.harmonic_p, &trace.harmonic_q})
      v->push_back(-1.0);
    trace.t.push_back(t);
    trace.u_applied.push_back(std::sin(1e3 * t) * 7.0);
    trace.y.push_back(std::cos(1e3 * t) * 3.3e-5);
    trace.xd.back() = 1e-5 * t;
  }
  const TempCsv record_file("", "record_written");
  WriteRecordCsv(record_file.path(), trace);
  const Record r = ReadRecord(record_file.path());
  EXPECT_EQ(r.t, trace.t);  // shortest round-trip text: exact
  EXPECT_EQ(r.u, trace.u_applied);
  EXPECT_EQ(r.y, trace.y);

  const TempCsv trace_file("", "trace_written");
  WriteTraceCsv(trace_file.path(), trace);
  const Record from_trace = ReadRecord(trace_file.path());
  EXPECT_EQ(from_trace.input_column, "u_applied_V");
  EXPECT_EQ(from_trace.output_column, "y_m");
  EXPECT_EQ(from_trace.u, trace.u_applied);

  Signal reference = ParseSignal("csv:" + trace_file.file(), "test");
  LoadCsvReference(reference);
  ASSERT_TRUE(reference.samples);
  EXPECT_DOUBLE_EQ(reference.Evaluate(trace.t[10]).value, trace.xd[10]);  // xd_m, not y_m
}

TEST(CsvReadRecordTest, StreamsAcrossChunkBoundariesAndLongLines) {
  // ~2.5 MB: several 1 MiB chunks, so rows are split between reads; a header longer than
  // one chunk makes the buffer grow.
  constexpr int kRows = 100000;
  const std::string long_name(1500000, 'n');
  const TempCsv csv("t_us,u_V,y_nm," + long_name + "\n" + [] {
    std::string out;
    for (int k = 0; k < kRows; ++k)
      out +=
          std::to_string(10 * k) + "," + std::to_string(k % 977) + "," + std::to_string(k) + ",\n";
    return out;
  }());
  const Record r = ReadRecord(csv.path());
  ASSERT_EQ(r.size(), static_cast<std::size_t>(kRows));
  for (int k = 0; k < kRows; k += 7919) {
    ExpectNear(r.t[k], 10e-6 * k);
    EXPECT_EQ(r.u[k], k % 977);
    ExpectNear(r.y[k], 1e-9 * k);
  }
  ExpectNear(r.sample_time, 10e-6);
}

TEST(CsvReadRecordTest, AcceptsJitterWithinTheToleranceAndReportsIt) {
  // dt alternates 0.995 ms and 1.005 ms: jitter 0.5%.
  std::string content = "t_ms,u_V,y_m\n";
  double t = 0.0;
  for (int k = 0; k < 21; ++k) {
    content += std::to_string(t) + ",0,0\n";
    t += (k % 2 == 0) ? 0.995 : 1.005;
  }
  const TempCsv csv(content);
  const Record r = ReadRecord(csv.path());
  ExpectNear(r.sample_time, 1e-3);
  EXPECT_NEAR(r.jitter, 0.005, 1e-9);
  EXPECT_FALSE(r.resampled);
}

TEST(CsvReadRecordTest, ResamplesNonUniformDataOnlyOnRequest) {
  // Non-uniform times; u and y linear in t, so linear resampling reproduces them exactly.
  const std::vector<double> times = {0.0, 1.0, 2.5, 3.0, 4.0, 5.5, 6.0, 7.0, 8.2, 9.0, 10.0};
  std::string content = "t_s,u_V,y_um\n";
  for (double t : times)
    content +=
        std::to_string(t) + "," + std::to_string(2 * t + 1) + "," + std::to_string(-3 * t) + "\n";
  const TempCsv csv(content);
  CsvOptions options;
  options.resample = true;
  const Record r = ReadRecord(csv.path(), options);
  EXPECT_TRUE(r.resampled);
  ExpectNear(r.sample_time, 1.0);
  EXPECT_NEAR(r.jitter, 0.5, 1e-12);  // worst interval: 1.5 s vs 1 s
  ASSERT_EQ(r.size(), times.size());
  for (std::size_t k = 0; k < r.size(); ++k) {
    EXPECT_NEAR(r.t[k], static_cast<double>(k), 1e-12);
    EXPECT_NEAR(r.u[k], 2.0 * k + 1.0, 1e-12);
    EXPECT_NEAR(r.y[k], -3e-6 * k, 1e-18);
  }
  // The same file without resample: an error, never a silent fix.
  EXPECT_THROW(ReadRecord(csv.path()), InputError);
}

// ---- bad input -------------------------------------------------------------------------

TEST(CsvReadRecordErrorTest, EmptyAndHeaderOnlyFiles) {
  ExpectError("", {}, "empty file");
  ExpectError("\xEF\xBB\xBF", {}, "empty file");
  ExpectError("\n  \n\r\n", {}, "empty file");
  ExpectError("\n1,2,3\n", {}, "line 1: empty header");
  ExpectError("t_s,u_V,y_m\n", {}, "no data rows after the header");
  ExpectError("t_s,u_V,y_m\r\n\r\n", {}, "no data rows after the header");
}

TEST(CsvReadRecordErrorTest, TooFewSamples) {
  ExpectError("t_s,u_V,y_m\n" + Rows(9), {}, "9 samples, at least 10 needed");
  CsvOptions options;
  options.min_samples = 50;
  ExpectError("t_s,u_V,y_m\n" + Rows(12), options, "12 samples, at least 50 needed");
}

TEST(CsvReadRecordErrorTest, MissingColumns) {
  ExpectError("t_s,u_V\n" + Rows(12), {},
              "line 1: no output column (accepted names: y, displacement", "or give output_column",
              "header: t_s, u_V");
  ExpectError("time_s,y_m,x_m\n" + Rows(12), {}, "line 1: no input column");
  ExpectError("stamp,u_V,y_m\n" + Rows(12), {}, "line 1: no time column");
  CsvOptions options;
  options.output_column = "pos";
  ExpectError("t_s,u_V,y_m\n" + Rows(12), options,
              "line 1: no column 'pos' (output_column); header: t_s, u_V, y_m");
}

TEST(CsvReadRecordErrorTest, DuplicateAndAmbiguousColumns) {
  ExpectError("t_s,u_V,y,Y\n" + Rows(12), {},
              "line 1: duplicate column name 'Y' (columns 3 and 4)");
  ExpectError("t_s,u_V,y_m,y_um\n" + Rows(12), {},
              "line 1: columns 'y_m' and 'y_um' both name the output", "output_column");
  CsvOptions options;
  options.time_column = "y_m";
  options.time_unit = "s";
  ExpectError("t_s,u_V,y_m\n" + Rows(12), options,
              "line 1: column 'y_m' cannot be both the time and the output");
}

TEST(CsvReadRecordErrorTest, AColumnWithoutAUnitIsRefusedNamingBothWaysToGiveIt) {
  // A bare header used to be read as SI: a um record gave dp 22.3 m/V and exit 0.
  CsvOptions pos;
  pos.output_column = "pos";
  ExpectError("t_s,u_V,pos\n" + Rows(12), pos,
              "line 1: column 'pos' (output) has no unit: write it in the header, as pos_um or "
              "'pos [um]', or give output_unit");
  ExpectError("t_s,u,y_m\n" + Rows(12), {}, "column 'u' (input) has no unit", "u_mV", "input_unit");
  ExpectError("t_s,u_V,Displacement\n" + Rows(12), {}, "column 'Displacement' (output) has no unit",
              "Displacement_um", "'Displacement [um]'", "output_unit");
  // Every column without one is named in one message, not one a run.
  ExpectError("t,u,y\n" + Rows(12), {},
              "line 1: columns 't' (time), 'u' (input) and 'y' (output) have no unit: write them "
              "in the header, as t_ms, u_mV and y_um, or give time_unit, input_unit and "
              "output_unit");
  ExpectError("t,u_V,y\n" + Rows(12), {},
              "line 1: columns 't' (time) and 'y' (output) have no unit: write them in the "
              "header, as t_ms and y_um, or give time_unit and output_unit");
  // Either way gives it.
  CsvOptions options;
  options.time_unit = "ms";
  options.input_unit = "V";
  options.output_unit = "um";
  const TempCsv csv("t,u,y\n" + Rows(12, 1.0));
  const Record r = ReadRecord(csv.path(), options);
  ExpectNear(r.t[3], 3e-3);
  ExpectNear(r.y[3], 6e-6);
  EXPECT_EQ(r.output_unit, "um");
}

TEST(CsvReadRecordErrorTest, UnitPrefixesAreCaseSensitive) {
  // M is mega, m is milli: 'MV' is not mV, and a header in capitals is not guessed.
  ExpectError("t_s,u_MV,y_m\n" + Rows(12), {},
              "column 'u_MV': unit 'MV' is not a voltage unit (V, mV, kV",
              "prefixes are case-sensitive: did you mean mV?");
  ExpectError("T_MS,u_V,y_m\n" + Rows(12), {}, "column 'T_MS': unit 'MS' is not a time unit",
              "did you mean ms?");
  ExpectError("t_s,u_V,y_UM\n" + Rows(12), {}, "unit 'UM' is not a length unit",
              "did you mean um?");
  CsvOptions options;
  options.input_unit = "MV";
  ExpectError("t_s,u,y_m\n" + Rows(12), options, "input_unit 'MV' is not a voltage unit",
              "did you mean mV?");
  options.input_unit = "mV";
  const TempCsv csv("t_s,u,y_m\n" + Rows(12));
  ExpectNear(ReadRecord(csv.path(), options).u[3], 4e-3);
}

TEST(CsvReadRecordErrorTest, UnknownUnits) {
  ExpectError(
      "t_s,u_V,y_furlong\n" + Rows(12), {},
      "line 1: column 'y_furlong': unit 'furlong' is not a length unit (m, mm, um, nm; or give "
      "output_unit)");
  ExpectError("t_s,u_mA,y_m\n" + Rows(12), {},
              "line 1: column 'u_mA': unit 'mA' is not a voltage unit");
  ExpectError("t_s,u_V,y_ms\n" + Rows(12), {}, "column 'y_ms': unit 'ms' is not a length unit");
  ExpectError("time [h],u_V,y_m\n" + Rows(12), {},
              "column 'time [h]': unit 'h' is not a time unit");
  CsvOptions options;
  options.output_unit = "parsec";
  ExpectError("t_s,u_V,y_m\n" + Rows(12), options, "output_unit 'parsec' is not a length unit");
  options.output_unit = "um";
  ExpectError("t_s,u_V,y_nm\n" + Rows(12), options,
              "line 1: column 'y_nm' is in nm but output_unit is 'um'");
  CsvOptions by_name;
  by_name.input_column = "cmd_x";
  ExpectError("t_s,cmd_x,y_m\n" + Rows(12), by_name,
              "column 'cmd_x': unit 'x' is not a voltage unit");
}

TEST(CsvReadRecordErrorTest, BadCellsNameLineAndColumn) {
  const std::string head = "t_s,u_V,y_m\n" + Rows(3);  // rows on lines 2-4, the bad row on line 5
  const std::string tail = Rows(12).substr(Rows(4).size());
  ExpectError(head + "0.003,abc,6\n" + tail, {}, "line 5: column 'u_V': 'abc' is not a number");
  ExpectError(head + "0.003,1.5x,6\n" + tail, {}, "line 5: column 'u_V': '1.5x' is not a number");
  ExpectError(head + "0.003,4,\n" + tail, {}, "line 5: column 'y_m': empty cell");
  ExpectError(head + "0.003,4,nan\n" + tail, {}, "line 5: column 'y_m': 'nan' is not finite");
  ExpectError(head + "0.003,inf,6\n" + tail, {}, "line 5: column 'u_V': 'inf' is not finite");
  ExpectError(head + "0.003,4,-Infinity\n" + tail, {},
              "line 5: column 'y_m': '-Infinity' is not finite");
  ExpectError(head + "0.003,4,1e999\n" + tail, {},
              "line 5: column 'y_m': '1e999' is out of the range");
  ExpectError(head + "x,4,6\n" + tail, {}, "line 5: column 't_s': 'x' is not a number");
  ExpectError(head + "0.003,+-4,6\n" + tail, {}, "line 5: column 'u_V': '+-4' is not a number");
  ExpectError(head + "0.003,4\r,6\n" + tail, {}, "line 5: column 'u_V': '4\\x0D' is not a number");
  // Decimal commas only with ';' or tab delimiters; here "1,5" is two fields.
  ExpectError(head + "0.003,1,5,6\n" + tail, {}, "line 5: 4 fields, expected 3 as in the header");
}

TEST(CsvReadRecordErrorTest, WrongFieldCountsAndBlankLines) {
  const std::string head = "t_s,u_V,y_m\n" + Rows(3);
  const std::string tail = Rows(12).substr(Rows(4).size());
  ExpectError(head + "0.003,4\n" + tail, {}, "line 5: 2 fields, expected 3 as in the header");
  ExpectError(head + "0.003,4,6,\n" + tail, {}, "line 5: 4 fields, expected 3 as in the header");
  ExpectError(head + "\n" + Rows(12).substr(Rows(3).size()), {},
              "line 5: blank line inside the data (only trailing blank lines are allowed)");
}

TEST(CsvReadRecordErrorTest, TimeMustIncreaseStrictly) {
  ExpectError("t_s,u_V,y_m\n0,0,0\n0.002,0,0\n0.001,0,0\n" + Rows(12).substr(Rows(3).size()), {},
              "line 4: time 0.001 s is not after 0.002 s on the previous row (time must increase "
              "strictly)");
  ExpectError("t_ms,u_V,y_m\n0,0,0\n1,0,0\n1,0,0\n" + Rows(12).substr(Rows(3).size()), {},
              "line 4: time 0.001 s is not after 0.001 s");
}

TEST(CsvReadRecordErrorTest, NonUniformSamplingNamesTheWorstIntervalAndItsLine) {
  // 1 ms steps except one 3 ms gap ending on line 8: mean 20/18 ms, jitter 170%.
  std::string content = "t_ms,u_V,y_m\n";
  for (int k = 0; k < 19; ++k) content += std::to_string(k < 6 ? k : k + 2) + ",0,0\n";
  CsvOptions options;
  ExpectError(
      content, options, "line 8: non-uniform sampling: interval 0.003 s vs mean 0.00111111 s",
      "(jitter 170% > jitter_tolerance 1%; set resample to interpolate onto a uniform grid)");
  // A raised tolerance accepts it and reports the jitter.
  options.jitter_tolerance = 2.0;
  const TempCsv csv(content);
  EXPECT_NEAR(ReadRecord(csv.path(), options).jitter, 1.7, 1e-9);
}

TEST(CsvReadRecordErrorTest, MissingFile) {
  const fs::path missing = fs::temp_directory_path() / "piezotune_csv_test_does_not_exist.csv";
  EXPECT_THAT(
      [&] { ReadRecord(missing); },
      ThrowsMessage<InputError>(HasSubstr(missing.string() + ": cannot open (No such file")));
}

// ---- csv references ---------------------------------------------------------------------

TEST(CsvReferenceTest, LoadsTimeAndReferenceIntoASpline) {
  std::string content = "t_ms,note,xd_um\n";
  for (int k = 0; k <= 10; ++k)
    content += std::to_string(k * k) + ",a," + std::to_string(5 * k) + "\n";
  const TempCsv csv(content, "reference");
  Signal s = ParseSignal("csv:" + csv.file(), "--reference");
  LoadCsvReference(s);
  ASSERT_TRUE(s.samples);
  EXPECT_DOUBLE_EQ(s.samples->start(), 0.0);
  ExpectNear(s.samples->end(), 0.1);
  ExpectNear(s.Evaluate(16e-3).value, 20e-6);  // a knot, non-uniform spacing allowed
  ExpectNear(s.scale(), 50e-6);
}

TEST(CsvReferenceTest, AcceptsOtherReferenceNames) {
  for (const char* header : {"time_s,reference_m", "t_s,r_mm", "t_ms,y_um", "t [s];ref [nm]"}) {
    SCOPED_TRACE(header);
    const std::string h = header;
    const std::string d = h.find(';') != std::string::npos ? ";" : ",";
    const TempCsv csv(h + "\n0" + d + "1\n1" + d + "2\n2" + d + "3\n", "reference");
    Signal s = ParseSignal("csv:" + csv.file(), "--reference");
    LoadCsvReference(s);
    EXPECT_GT(s.samples->max_abs(), 0.0);
  }
}

TEST(CsvReferenceTest, TakesTheTimeAndOutputOptionsForItsColumnsAndUnits) {
  const TempCsv csv("stamp,xd\n0,1\n1,2\n2,3\n", "reference");
  Signal s = ParseSignal("csv:" + csv.file(), "--reference");
  EXPECT_THAT(
      [&] { LoadCsvReference(s); },
      ThrowsMessage<InputError>(AllOf(HasSubstr("no time column"), HasSubstr("time_column"))));
  CsvOptions options;
  options.time_column = "stamp";
  EXPECT_THAT([&] { LoadCsvReference(s, options); },
              ThrowsMessage<InputError>(HasSubstr(
                  "columns 'stamp' (time) and 'xd' (reference) have no unit: write them in the "
                  "header, as stamp_ms and xd_um, or give time_unit and output_unit")));
  options.time_unit = "ms";
  EXPECT_THAT([&] { LoadCsvReference(s, options); },
              ThrowsMessage<InputError>(AllOf(HasSubstr("column 'xd' (reference) has no unit"),
                                              HasSubstr("output_unit"))));
  options.output_unit = "um";
  LoadCsvReference(s, options);
  ExpectNear(s.samples->end(), 2e-3);
  ExpectNear(s.samples->max_abs(), 3e-6);
}

TEST(CsvReferenceTest, ReportsBadFilesWithFileAndLine) {
  const TempCsv missing_column("t_s,u_V\n0,1\n1,2\n", "reference");
  Signal s = ParseSignal("csv:" + missing_column.file(), "--reference");
  EXPECT_THAT([&] { LoadCsvReference(s); },
              ThrowsMessage<InputError>(
                  AllOf(HasSubstr(missing_column.file() + ": line 1: no reference column"),
                        HasSubstr("xd, x_d, reference"))));
  const TempCsv backwards("t_s,xd_m\n0,1\n2,2\n1,3\n", "reference");
  s = ParseSignal("csv:" + backwards.file(), "--reference");
  EXPECT_THAT([&] { LoadCsvReference(s); },
              ThrowsMessage<InputError>(
                  HasSubstr(backwards.file() + ": line 4: time 1 s is not after 2 s")));
  const TempCsv one_row("t_s,xd_m\n0,1\n", "reference");
  s = ParseSignal("csv:" + one_row.file(), "--reference");
  EXPECT_THAT(
      [&] { LoadCsvReference(s); },
      ThrowsMessage<InputError>(HasSubstr(one_row.file() + ": 1 samples, at least 2 needed")));
  Signal empty;
  empty.kind = SignalKind::kCsv;
  EXPECT_THROW(LoadCsvReference(empty), InputError);
}

// ---- real data ---------------------------------------------------------------------------

TEST(CsvRealDataTest, ReadsTheYan9aPiezoRecord) {
  const fs::path file =
      fs::path(PIEZOTUNE_SOURCE_DIR) / "data/yan9a/piezo_yan9a_P885_identification_1Hz.csv";
  ASSERT_TRUE(fs::exists(file)) << file << " is bundled with the project";
  CsvOptions options;
  options.time_unit = "s";  // the README: t in s, u in V, y in um, no units in the header
  options.input_unit = "V";
  options.output_unit = "um";
  const Record r = ReadRecord(file, options);
  ASSERT_EQ(r.size(), 8027u);
  EXPECT_NEAR(r.sample_time, 5e-3, 1e-12);
  EXPECT_LE(r.jitter, options.jitter_tolerance);
  EXPECT_FALSE(r.resampled);
  // First row of the file: 0.000000,1.800000,-123.059139
  EXPECT_EQ(r.t[0], 0.0);
  EXPECT_DOUBLE_EQ(r.u[0], 1.8);
  EXPECT_DOUBLE_EQ(r.y[0], -123.059139e-6);
  // The README: about 49 um peak to peak, input between 0 and 3.6 V.
  const auto [y_min, y_max] = std::minmax_element(r.y.begin(), r.y.end());
  EXPECT_NEAR(*y_max - *y_min, 49e-6, 2e-6);
  const auto [u_min, u_max] = std::minmax_element(r.u.begin(), r.u.end());
  EXPECT_NEAR(*u_min, 0.0, 0.05);
  EXPECT_NEAR(*u_max, 3.6, 0.05);
}

}  // namespace
}  // namespace piezotune
