// Fuzzes the CSV reader through a real file: any bytes either give a record that keeps
// the reader's promises (strictly increasing time, finite values, equal lengths,
// uniform sampling within the tolerance) or InputError. Nothing else.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "piezotune/error.hpp"
#include "piezotune/io/csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = (std::filesystem::temp_directory_path() /
                                   ("piezotune_csv_fuzz_" + std::to_string(::getpid()) + ".csv"))
                                      .string();
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  piezotune::CsvOptions options;
  options.min_samples = 2;
  options.resample = size % 2 == 1;  // exercise both paths
  piezotune::Record r;
  try {
    r = piezotune::ReadRecord(path, options);
  } catch (const piezotune::InputError&) {
    return 0;
  }
  if (r.t.size() != r.u.size() || r.t.size() != r.y.size() || r.t.size() < 2) std::abort();
  for (std::size_t i = 0; i < r.t.size(); ++i) {
    if (!std::isfinite(r.t[i]) || !std::isfinite(r.u[i]) || !std::isfinite(r.y[i])) std::abort();
    if (i > 0 && !(r.t[i] > r.t[i - 1])) std::abort();
  }
  if (!(r.sample_time > 0.0)) std::abort();
  if (!r.resampled && r.jitter > options.jitter_tolerance) std::abort();
  return 0;
}
