// CSV reader throughput and memory (parsing >= 50 MB/s; a 10-million-row file
// must not need more than a few times its numeric size in memory).
//
// Rows per case: PIEZOTUNE_CSV_BENCH_ROWS (comma-separated, default 1000000,10000000).
// Each case writes a temporary t_s,u_V,y_m file (shortest round-trip numbers, as
// WriteRecordCsv writes them, ~50 bytes a row), reads it with ReadRecord and reports
// MB/s (bytes_per_second) and, as counters, the peak resident set size during the reads
// (getrusage ru_maxrss, after resetting the peak through /proc/self/clear_refs so each
// case is measured on its own) and its ratio to the numeric size (3 doubles a row).
//   build-csv/bench/csv_benchmark --benchmark_filter=CsvRead/10000000

#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "piezotune/io/csv.hpp"

namespace piezotune {
namespace {

namespace fs = std::filesystem;

constexpr double kSampleTime = 1e-5;  // 100 kHz, as the bundled step record [s]
constexpr std::size_t kWriteChunk = std::size_t{1} << 20;

// A temporary record file, removed when the benchmark ends.
class GeneratedCsv {
 public:
  explicit GeneratedCsv(std::size_t rows)
      : path_(fs::temp_directory_path() / ("piezotune_csv_benchmark_" + std::to_string(::getpid()) +
                                           "_" + std::to_string(rows) + ".csv")) {
    std::unique_ptr<std::FILE, decltype(&std::fclose)> out(std::fopen(path_.c_str(), "wb"),
                                                           &std::fclose);
    if (!out) throw std::runtime_error("cannot write " + path_.string());
    std::string text = "t_s,u_V,y_m\n";
    char number[32];
    auto append = [&](double v, char end) {
      text.append(number, std::to_chars(number, number + sizeof(number), v).ptr);
      text.push_back(end);
    };
    for (std::size_t k = 0; k < rows; ++k) {
      const double t = static_cast<double>(k) * kSampleTime;
      const double u = 5.0 * std::sin(2.0 * 3.141592653589793 * 10.0 * t);  // 10 Hz, 5 V [V]
      const double y = 3.4e-5 * std::sin(2.0 * 3.141592653589793 * 10.0 * t - 0.3) +
                       2e-8 * std::cos(1.7e4 * t);  // [m]
      append(t, ',');
      append(u, ',');
      append(y, '\n');
      if (text.size() >= kWriteChunk) {
        std::fwrite(text.data(), 1, text.size(), out.get());
        text.clear();
      }
    }
    std::fwrite(text.data(), 1, text.size(), out.get());
    if (std::fflush(out.get()) != 0) throw std::runtime_error("cannot write " + path_.string());
    bytes_ = fs::file_size(path_);
  }
  GeneratedCsv(const GeneratedCsv&) = delete;
  GeneratedCsv& operator=(const GeneratedCsv&) = delete;
  ~GeneratedCsv() {
    std::error_code ignored;
    fs::remove(path_, ignored);
  }
  const fs::path& path() const { return path_; }
  std::uintmax_t bytes() const { return bytes_; }

 private:
  fs::path path_;
  std::uintmax_t bytes_ = 0;
};

double PeakRssBytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) * 1024.0;  // Linux: kilobytes
}

// Resets the kernel's peak-RSS mark (Linux >= 4.0); false when not possible.
bool ResetPeakRss() {
  std::ofstream clear("/proc/self/clear_refs");
  clear << "5";
  clear.flush();
  return static_cast<bool>(clear);
}

// Generated once per size (Google Benchmark calls a case several times), removed at exit.
const GeneratedCsv& CsvWithRows(std::size_t rows) {
  static std::map<std::size_t, std::unique_ptr<GeneratedCsv>> files;
  auto& file = files[rows];
  if (!file) file = std::make_unique<GeneratedCsv>(rows);
  return *file;
}

void BM_CsvRead(benchmark::State& state) {
  const auto rows = static_cast<std::size_t>(state.range(0));
  const GeneratedCsv& csv = CsvWithRows(rows);
  const bool reset = ResetPeakRss();
  std::size_t samples = 0;
  for (auto _ : state) {
    const Record record = ReadRecord(csv.path());
    samples = record.size();
    benchmark::DoNotOptimize(record.y.data());
  }
  if (samples != rows) state.SkipWithError("wrong number of samples read");
  const double peak = PeakRssBytes();
  const double numeric = static_cast<double>(rows) * 3.0 * sizeof(double);
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(csv.bytes()));
  state.counters["file_MB"] = static_cast<double>(csv.bytes()) / 1e6;
  state.counters["numeric_MB"] = numeric / 1e6;
  state.counters["peak_rss_MB"] = peak / 1e6;
  state.counters["rss_per_numeric"] = peak / numeric;
  state.counters["peak_reset"] = reset ? 1.0 : 0.0;  // 0: peak of the whole process so far
}

std::vector<std::int64_t> RowCounts() {
  const char* text = std::getenv("PIEZOTUNE_CSV_BENCH_ROWS");
  const std::string list = text ? text : "1000000,10000000";
  std::vector<std::int64_t> out;
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t end = std::min(list.find(',', start), list.size());
    double value = 0.0;
    const auto [ptr, error] = std::from_chars(list.data() + start, list.data() + end, value);
    if (error == std::errc() && ptr == list.data() + end && value >= 2.0)
      out.push_back(static_cast<std::int64_t>(value));
    start = end + 1;
  }
  return out;
}

const bool kRegistered = [] {
  for (const std::int64_t rows : RowCounts())
    benchmark::RegisterBenchmark("CsvRead", BM_CsvRead)
        ->Arg(rows)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  return true;
}();

}  // namespace
}  // namespace piezotune
