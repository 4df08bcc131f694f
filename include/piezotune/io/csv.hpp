#pragma once
// Recorded data from CSV (DESIGN section 10; issue 3 item 1). Header row; time, input
// and output columns found by name or chosen by option; unit suffixes on the names
// (_s _ms _us, _V _mV, _m _mm _um _nm) or units given by option; converted to SI once,
// here. Comma or semicolon, CRLF, UTF-8 BOM. Checks: strictly increasing time, uniform
// sampling within a tolerance (jitter reported; resampling only on request), finite
// values, enough samples, the columns present. Streams the file: memory is the
// numeric columns kept, not the text.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "piezotune/sim/signal.hpp"

namespace piezotune {

struct CsvOptions {
  std::string time_column, input_column, output_column;  // empty: found by name
  std::string time_unit, input_unit, output_unit;        // empty: from suffix, else SI
  double jitter_tolerance = 0.01;  // max |dt - Ts| / Ts accepted without --resample
  bool resample = false;           // linear resampling to a uniform grid, on request
  std::size_t min_samples = 10;
};

// A uniformly sampled record in SI units: t [s], u [V], y [m].
struct Record {
  std::string file;
  std::vector<double> t, u, y;
  double sample_time = 0.0;  // [s]
  double jitter = 0.0;       // max |dt - Ts| / Ts seen in the file [-]
  bool resampled = false;
  std::string time_column, input_column, output_column;  // as found in the header
  std::size_t size() const { return t.size(); }
};

// Throws InputError "<file>: line <n>: <what>" for every bad case.
Record ReadRecord(const std::filesystem::path& path, const CsvOptions& options = {});

// Loads the file of a csv reference signal (columns t and xd, or the first two numeric
// columns; units as above, SI default) into `signal.samples`.
void LoadCsvReference(Signal& signal);

}  // namespace piezotune
