#pragma once
// Recorded data from CSV (docs/design.md, "Files"), converted to SI once, here.
//
// Format. A header row, then one row per sample. Delimiter ',' ';' or tab, detected
// from the header (with ';' or tab a decimal comma in a cell is accepted). CRLF or LF,
// an optional UTF-8 BOM, optional double quotes around a field (no delimiter inside
// them), blank lines only at the end. Columns that are not used are not parsed (they
// may hold text).
//
// Columns. Found by name, case-insensitively, best name first:
//   time:      t, time
//   input:     u, voltage, input, v, u_applied, u_in, v_in
//   output:    y, displacement, output, x, deflection, position
//   reference: xd, x_d, reference, ref, r, y_ref, y            (LoadCsvReference)
// each followed by a unit as a suffix `_<unit>` or in brackets `[<unit>]` or
// `(<unit>)`: "t_ms", "u_mV", "y_um", "Displacement [µm]", "time (s)". Or chosen by
// CsvOptions::*_column (the whole header name, case-insensitive).
//
// Units, case-sensitive (M is mega, m is milli): time s, sec, ms, us, µs, ns; voltage V,
// mV, kV; length m, mm, um, µm, nm. Units are never guessed: a used column needs a unit,
// from its name or from CsvOptions::*_unit, else one error names every such column and
// both ways to give each (messages name the fields, time_unit ...; the command line its
// flags, --time-unit ...). A unit given in CsvOptions::*_unit applies to the column
// whatever its name says, except that a name carrying a different known unit is an error.
// A column whose suffix is not a unit of its quantity is an error naming it.
//
// Errors: InputError "<file>: line <n>: <what>" (line 1 is the header) or
// "<file>: <what>" for whole-file problems: cannot open, empty file, no data rows, too
// few samples, a missing, ambiguous or duplicate column, an unknown unit, a cell that is
// empty, not a number, NaN/inf or out of range (naming the column), a row with the wrong
// number of fields, a blank line inside the data, time not strictly increasing, and
// sampling that is not uniform within CsvOptions::jitter_tolerance (the worst interval
// and its line are named) unless CsvOptions::resample is set.
//
// Streams the file in fixed-size chunks: memory is the numeric columns kept (8 bytes per
// value, reserved from an estimate of the row count), not the text.

#include <algorithm>
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "piezotune/sim/signal.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune {

struct CsvOptions {
  std::string time_column, input_column, output_column;  // empty: found by name
  std::string time_unit, input_unit, output_unit;        // empty: from the name's suffix
  // Max |dt - Ts| / Ts accepted without resampling [-]; 1% is well above the rounding of
  // time stamps printed with 6 significant digits and well below a dropped sample.
  double jitter_tolerance = 0.01;
  // On jitter above the tolerance: resample u and y linearly to the uniform grid
  // t0 + k*Ts (same first and last time, same number of samples) instead of failing.
  bool resample = false;
  std::size_t min_samples = 10;  // fewer data rows is an error (at least 2 always)
};

// A uniformly sampled record in SI units: t [s], u [V], y [m].
struct Record {
  std::string file;
  std::vector<double> t, u, y;
  double sample_time = 0.0;  // mean interval (t.back() - t.front()) / (size() - 1) [s]
  double jitter = 0.0;       // max |dt - Ts| / Ts seen in the file, before resampling [-]
  bool resampled = false;    // true when jitter > tolerance and options.resample
  // How the input behaves between samples: not in the file, but a property of the rig
  // (identify/validate --intersample); the fits honour it.
  Intersample intersample = Intersample::kZoh;
  // The fits count residuals from this sample on; the samples before it only carry the
  // plant's state from rest into the part scored (identify --split-check's second halves).
  std::size_t scored_from = 0;
  std::size_t scored_size() const { return t.size() - std::min(scored_from, t.size()); }
  std::string time_column, input_column, output_column;  // as found in the header
  std::string time_unit, input_unit, output_unit;        // as used: "s", "V", "um", ...
  std::size_t size() const { return t.size(); }
};

// Sets Record::intersample from `values` ("zoh" | "foh"): one value for every record, or
// one per record in order. Throws InputError naming `what` on a bad value or a count that
// fits neither. No values: the records keep theirs.
void ApplyIntersample(const std::vector<std::string>& values, const std::vector<Record*>& records,
                      const std::string& what);

// Throws InputError for every bad case listed above.
Record ReadRecord(const std::filesystem::path& path, const CsvOptions& options = {});

// A record from samples in SI units (t [s], u [V], y [m]) held in memory, as from Python:
// the checks and the resampling of ReadRecord (equal lengths, options.min_samples, finite
// values, strictly increasing time, jitter_tolerance), errors naming `name` and the
// element ("name: t[12]: ..."). Columns are named t, u, y; a column or unit in `options`
// is refused (it is for a file's header).
Record RecordFromSamples(std::string name, std::vector<double> t, std::vector<double> u,
                         std::vector<double> y, const CsvOptions& options = {});

// The record an open-loop run would have produced: t, the applied voltage and the
// measured output y of `trace`, named `file`, sampled at `sample_time`.
Record RecordFromTrace(const Trace& trace, std::string file, double sample_time);

// Loads the file `signal.csv_path` of a csv reference (a time column and a reference
// column, names and units as above, non-uniform sampling allowed, at least 2 samples)
// into `signal.samples`, the interpolating natural cubic spline of xd(t) [m]. The time
// and output fields of `options` choose the time and reference columns and their units.
// Throws InputError.
void LoadCsvReference(Signal& signal, const CsvOptions& options = {});

}  // namespace piezotune
