#include "piezotune/io/csv.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <system_error>

#include "piezotune/error.hpp"
#include "piezotune/internal/io/csv_columns.hpp"

namespace piezotune {

namespace {

using namespace csv_detail;

constexpr std::size_t kChunkBytes = std::size_t{1} << 20;    // one read; lines may span two
constexpr std::size_t kMaxLineBytes = std::size_t{1} << 24;  // a longer line is not CSV data
constexpr std::size_t kRowsBeforeEstimate = 4096;            // rows sampled for bytes/row
constexpr double kCapacitySlack = 1.05;                      // margin on the row estimate
constexpr std::size_t kMinRecordSamples = 2;                 // a sample time needs two
constexpr std::size_t kMinReferenceSamples = 2;              // a spline needs two knots

// ---- streaming ------------------------------------------------------------------------

// Lines of a file, read in chunks; a line is valid until the next call.
class LineReader {
 public:
  LineReader(const std::filesystem::path& path, const std::string& file)
      : file_(file), stream_(std::fopen(path.c_str(), "rb"), &std::fclose) {
    if (!stream_) Fail(file_, "cannot open (" + std::string(std::strerror(errno)) + ")");
    std::error_code error;
    const auto size = std::filesystem::file_size(path, error);
    file_size_ = error ? 0 : size;
    buffer_.resize(kChunkBytes);
  }

  // The next line without its line end (LF or CRLF); false at the end of the file.
  bool Next(std::string_view& line) {
    while (true) {
      const char* begin = buffer_.data() + begin_;
      if (const void* nl = std::memchr(begin, '\n', end_ - begin_)) {
        const char* stop = static_cast<const char*>(nl);
        const std::size_t consumed = static_cast<std::size_t>(stop - begin) + 1;
        begin_ += consumed;
        offset_ += consumed;
        if (stop > begin && stop[-1] == '\r') --stop;
        line = std::string_view(begin, static_cast<std::size_t>(stop - begin));
        ++line_number_;
        return true;
      }
      if (eof_) {
        if (begin_ == end_) return false;
        line = std::string_view(begin, end_ - begin_);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        offset_ += end_ - begin_;
        begin_ = end_;
        ++line_number_;
        return true;
      }
      Refill();
    }
  }

  std::uint64_t line_number() const { return line_number_; }
  std::uint64_t offset() const { return offset_; }  // bytes consumed, BOM included
  std::uint64_t file_size() const { return file_size_; }

 private:
  void Refill() {
    const std::size_t left = end_ - begin_;
    if (left == buffer_.size()) {  // one line fills the buffer
      if (buffer_.size() >= kMaxLineBytes)
        Fail(file_, line_number_ + 1,
             "line longer than " + std::to_string(kMaxLineBytes >> 20) +
                 " MiB (not a CSV text file?)");
      buffer_.resize(buffer_.size() * 2);
    }
    std::memmove(buffer_.data(), buffer_.data() + begin_, left);
    begin_ = 0;
    end_ = left;
    const std::size_t got =
        std::fread(buffer_.data() + end_, 1, buffer_.size() - end_, stream_.get());
    if (got == 0) {
      if (std::ferror(stream_.get()))
        Fail(file_, "read error (" + std::string(std::strerror(errno)) + ")");
      eof_ = true;
    }
    if (first_read_) {
      first_read_ = false;
      if (got >= 3 && std::memcmp(buffer_.data(), "\xEF\xBB\xBF", 3) == 0) {  // UTF-8 BOM
        begin_ = 3;
        offset_ = 3;
      }
    }
    end_ += got;
  }

  std::string file_;
  std::unique_ptr<std::FILE, decltype(&std::fclose)> stream_;
  std::vector<char> buffer_;
  std::size_t begin_ = 0, end_ = 0;
  std::uint64_t offset_ = 0, line_number_ = 0, file_size_ = 0;
  bool eof_ = false, first_read_ = true;
};

enum class CellStatus { kOk, kEmpty, kNotNumber, kNotFinite, kOutOfRange };

// One numeric cell: surrounding blanks and quotes, a leading '+' and (when the
// delimiter is not ',') a decimal comma are accepted.
CellStatus ParseCell(const char* begin, const char* end, bool decimal_comma, double& value) {
  while (begin < end && (*begin == ' ' || *begin == '\t')) ++begin;
  while (end > begin && (end[-1] == ' ' || end[-1] == '\t')) --end;
  if (end - begin >= 2 && *begin == '"' && end[-1] == '"') {
    ++begin;
    --end;
  }
  if (begin == end) return CellStatus::kEmpty;
  if (*begin == '+') {
    ++begin;  // std::from_chars rejects a leading '+'
    if (begin == end || *begin == '-' || *begin == '+') return CellStatus::kNotNumber;
  }
  char copy[64];
  if (decimal_comma && std::memchr(begin, ',', static_cast<std::size_t>(end - begin))) {
    const auto n = static_cast<std::size_t>(end - begin);
    if (n > sizeof(copy)) return CellStatus::kNotNumber;
    std::replace_copy(begin, end, copy, ',', '.');
    begin = copy;
    end = copy + n;
  }
  const auto [stop, error] = std::from_chars(begin, end, value);
  if (error == std::errc::result_out_of_range) return CellStatus::kOutOfRange;
  if (error != std::errc() || stop != end) return CellStatus::kNotNumber;
  if (!std::isfinite(value)) return CellStatus::kNotFinite;
  return CellStatus::kOk;
}

// The numeric columns of a file; columns[0] is time, strictly increasing.
struct Table {
  std::vector<std::vector<double>> columns;
  std::vector<ColumnPick> picks;
  double dt_min = std::numeric_limits<double>::infinity(), dt_max = 0.0;
  std::uint64_t dt_min_line = 0, dt_max_line = 0;
  std::size_t rows() const { return columns.front().size(); }
};

// The header row; fails on an empty file or one of blank lines only.
Header ReadHeader(LineReader& reader, const std::string& file) {
  std::string_view line;
  constexpr std::string_view kExpected =
      "expected a header row such as t_s,u_V,y_um, then data rows";
  if (!reader.Next(line)) Fail(file, "empty file (" + std::string(kExpected) + ")");
  if (Trim(line).empty()) {
    std::string_view next;
    while (reader.Next(next))
      if (!Trim(next).empty()) Fail(file, 1, "empty header (" + std::string(kExpected) + ")");
    Fail(file, "empty file (" + std::string(kExpected) + ")");
  }
  return ParseHeader(file, line);
}

// Picks each spec's column into `table.picks`; the slot of each header field (-1: not read).
std::vector<int> PickColumns(const std::string& file, const Header& header,
                             std::span<const ColumnSpec> specs, Table& table) {
  std::vector<int> slot_of_field(header.names.size(), -1);
  for (const ColumnSpec& spec : specs) {
    ColumnPick pick = PickColumn(file, header, spec);
    if (slot_of_field[pick.index] >= 0)
      Fail(file, 1,
           "column '" + pick.name + "' cannot be both the " +
               std::string(specs[static_cast<std::size_t>(slot_of_field[pick.index])].role) +
               " and the " + std::string(spec.role));
    slot_of_field[pick.index] = static_cast<int>(table.picks.size());
    table.picks.push_back(std::move(pick));
  }
  RequireUnits(file, specs, table.picks);
  table.columns.resize(specs.size());
  return slot_of_field;
}

[[noreturn]] void FailCell(const std::string& file, std::uint64_t line_number, CellStatus status,
                           const std::string& column_name, std::string_view cell) {
  const std::string column = "column '" + column_name + "': ";
  switch (status) {
    case CellStatus::kEmpty:
      Fail(file, line_number, column + "empty cell");
    case CellStatus::kNotFinite:
      Fail(file, line_number, column + Quote(cell) + " is not finite");
    case CellStatus::kOutOfRange:
      Fail(file, line_number, column + Quote(cell) + " is out of the range of a double");
    default:
      Fail(file, line_number, column + Quote(cell) + " is not a number");
  }
}

// The read cells of one data line into `values` (by slot, in the file's units); fails on
// a bad cell or on a field count other than the header's.
void ParseRow(const std::string& file, std::uint64_t line_number, std::string_view line,
              char delimiter, const std::vector<int>& slot_of_field, const Table& table,
              std::array<double, 4>& values) {
  const bool decimal_comma = delimiter != ',';
  const std::size_t num_fields = slot_of_field.size();
  const char* p = line.data();
  const char* const end = p + line.size();
  std::size_t field = 0;
  while (true) {
    const auto* d =
        static_cast<const char*>(std::memchr(p, delimiter, static_cast<std::size_t>(end - p)));
    const char* field_end = d ? d : end;
    if (field < num_fields && slot_of_field[field] >= 0) {
      const auto slot = static_cast<std::size_t>(slot_of_field[field]);
      const CellStatus status = ParseCell(p, field_end, decimal_comma, values[slot]);
      if (status != CellStatus::kOk)
        FailCell(file, line_number, status, table.picks[slot].name,
                 Trim(std::string_view(p, static_cast<std::size_t>(field_end - p))));
    }
    ++field;
    if (!d) break;
    p = d + 1;
  }
  if (field != num_fields)
    Fail(file, line_number,
         std::to_string(field) + " fields, expected " + std::to_string(num_fields) +
             " as in the header");
}

// Time must increase strictly; the smallest and largest step and where they are.
void CheckTimeStep(const std::string& file, std::uint64_t line_number, double t, double t_previous,
                   Table& table) {
  const double dt = t - t_previous;
  if (!(dt > 0.0))
    Fail(file, line_number,
         "time " + Short(t) + " s is not after " + Short(t_previous) +
             " s on the previous row (time must increase strictly)");
  if (dt < table.dt_min) {
    table.dt_min = dt;
    table.dt_min_line = line_number;
  }
  if (dt > table.dt_max) {
    table.dt_max = dt;
    table.dt_max_line = line_number;
  }
}

// Reserve from the bytes per row seen so far instead of letting the vectors double
// (a doubling copy would hold three times the data for a moment).
void ReserveRows(Table& table, const LineReader& reader, std::uint64_t data_start,
                 std::size_t row) {
  if (!(row >= kRowsBeforeEstimate &&
        (row == kRowsBeforeEstimate || row == table.columns[0].capacity()) &&
        reader.file_size() > reader.offset()))
    return;
  const double per_row =
      static_cast<double>(reader.offset() - data_start) / static_cast<double>(row + 1);
  const double left = static_cast<double>(reader.file_size() - reader.offset()) / per_row;
  // At least 1/8 more each time, so a short estimate cannot cause many copies.
  const std::size_t capacity =
      std::max(row + static_cast<std::size_t>(left * kCapacitySlack) + 16, row + row / 8);
  for (auto& column : table.columns) column.reserve(capacity);
}

Table ReadTable(const std::filesystem::path& path, const std::string& file,
                std::span<const ColumnSpec> specs, std::size_t min_samples) {
  LineReader reader(path, file);
  const Header header = ReadHeader(reader, file);
  Table table;
  const std::vector<int> slot_of_field = PickColumns(file, header, specs, table);
  const std::uint64_t data_start = reader.offset();

  std::string_view line;
  std::array<double, 4> values{};
  double t_previous = 0.0;
  std::uint64_t blank_line = 0;
  while (reader.Next(line)) {
    const std::uint64_t line_number = reader.line_number();
    if (Trim(line).empty()) {
      if (blank_line == 0) blank_line = line_number;
      continue;
    }
    if (blank_line != 0)
      Fail(file, blank_line, "blank line inside the data (only trailing blank lines are allowed)");
    ParseRow(file, line_number, line, header.delimiter, slot_of_field, table, values);
    const std::size_t row = table.columns[0].size();
    const double t = values[0] * table.picks[0].unit->to_si;
    if (row > 0) CheckTimeStep(file, line_number, t, t_previous, table);
    t_previous = t;
    ReserveRows(table, reader, data_start, row);
    for (std::size_t s = 0; s < specs.size(); ++s)
      table.columns[s].push_back(s == 0 ? t : values[s] * table.picks[s].unit->to_si);
  }
  const std::size_t rows = table.columns[0].size();
  if (rows == 0) Fail(file, "no data rows after the header");
  if (rows < min_samples)
    Fail(file,
         std::to_string(rows) + " samples, at least " + std::to_string(min_samples) + " needed");
  for (auto& column : table.columns)
    if (column.capacity() > column.size() + column.size() / 4) column.shrink_to_fit();
  return table;
}

ColumnSpec Spec(std::string_view role, Quantity quantity, std::span<const std::string_view> names,
                const std::string& column, const std::string& unit) {
  return {role, role, quantity, names, column, unit};
}

// u and y linearly interpolated at t0 + k*Ts, then t replaced by that grid.
void ResampleUniform(Record& r) {
  const std::size_t n = r.t.size();
  const double t0 = r.t.front(), ts = r.sample_time;
  auto grid = [&](std::size_t k) {
    return k + 1 == n ? r.t.back() : t0 + static_cast<double>(k) * ts;
  };
  for (std::vector<double>* values : {&r.u, &r.y}) {
    std::vector<double> out(n);
    std::size_t j = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const double tk = grid(k);
      while (j + 2 < n && r.t[j + 1] <= tk) ++j;
      const double w = std::clamp((tk - r.t[j]) / (r.t[j + 1] - r.t[j]), 0.0, 1.0);
      out[k] = (*values)[j] + w * ((*values)[j + 1] - (*values)[j]);
    }
    values->swap(out);
  }
  for (std::size_t k = 0; k < n; ++k) r.t[k] = grid(k);
}

// The shortest and the longest sampling interval of a record, and where each is.
struct Interval {
  double dt;
  std::string where;  // "line 12" (a file) or "t[11]" (arrays)
};

// Sets the record's mean sample time and jitter from its extreme intervals, then fails on
// non-uniform sampling above the tolerance, or resamples if asked.
void CheckSampling(Record& r, const Interval& shortest, const Interval& longest,
                   const CsvOptions& options) {
  const std::size_t n = r.t.size();
  r.sample_time = (r.t.back() - r.t.front()) / static_cast<double>(n - 1);
  const double above = (longest.dt - r.sample_time) / r.sample_time;
  const double below = (r.sample_time - shortest.dt) / r.sample_time;
  r.jitter = std::max({above, below, 0.0});
  if (r.jitter > options.jitter_tolerance) {
    if (!options.resample) {
      const Interval& worst = above >= below ? longest : shortest;
      throw InputError(r.file, worst.where,
                       "non-uniform sampling: interval " + Short(worst.dt) + " s vs mean " +
                           Short(r.sample_time) + " s (jitter " + Short(100.0 * r.jitter) +
                           "% > jitter_tolerance " + Short(100.0 * options.jitter_tolerance) +
                           "%; set resample to interpolate onto a uniform grid)");
    }
    ResampleUniform(r);
    r.resampled = true;
  }
}

// A record made in memory: its columns' names, in SI units (s, V, m).
void NameSiColumns(Record& r, const char* time, const char* input, const char* output) {
  r.time_column = time;
  r.input_column = input;
  r.output_column = output;
  r.time_unit = "s";
  r.input_unit = "V";
  r.output_unit = "m";
}

// Samples in memory have no header and are in SI units: a column or unit is for a file.
void RequireNoColumnOptions(const std::string& name, const CsvOptions& options) {
  for (const auto& [field, value] :
       {std::pair{"time_column", &options.time_column},
        std::pair{"input_column", &options.input_column},
        std::pair{"output_column", &options.output_column},
        std::pair{"time_unit", &options.time_unit}, std::pair{"input_unit", &options.input_unit},
        std::pair{"output_unit", &options.output_unit}})
    if (!value->empty())
      Fail(name, std::string(field) + " '" + *value +
                     "' is for the columns of a CSV file; arrays are in s, V and m");
}

void CheckJitterTolerance(const std::string& file, const CsvOptions& options) {
  if (!(options.jitter_tolerance >= 0.0))
    Fail(file, "jitter_tolerance " + Short(options.jitter_tolerance) + " must be >= 0");
}

}  // namespace

Record ReadRecord(const std::filesystem::path& path, const CsvOptions& options) {
  const std::string file = path.string();
  CheckJitterTolerance(file, options);
  const std::array<ColumnSpec, 3> specs = {
      Spec("time", Quantity::kTime, kTimeNames, options.time_column, options.time_unit),
      Spec("input", Quantity::kVoltage, kInputNames, options.input_column, options.input_unit),
      Spec("output", Quantity::kLength, kOutputNames, options.output_column, options.output_unit)};
  Table table = ReadTable(path, file, specs, std::max(options.min_samples, kMinRecordSamples));

  Record r;
  r.file = file;
  r.time_column = table.picks[0].name;
  r.input_column = table.picks[1].name;
  r.output_column = table.picks[2].name;
  r.time_unit = table.picks[0].unit->name;
  r.input_unit = table.picks[1].unit->name;
  r.output_unit = table.picks[2].unit->name;
  r.t = std::move(table.columns[0]);
  r.u = std::move(table.columns[1]);
  r.y = std::move(table.columns[2]);
  CheckSampling(r, {table.dt_min, "line " + std::to_string(table.dt_min_line)},
                {table.dt_max, "line " + std::to_string(table.dt_max_line)}, options);
  return r;
}

Record RecordFromSamples(std::string name, std::vector<double> t, std::vector<double> u,
                         std::vector<double> y, const CsvOptions& options) {
  CheckJitterTolerance(name, options);
  RequireNoColumnOptions(name, options);
  if (u.size() != t.size() || y.size() != t.size())
    Fail(name, "t, u and y have " + std::to_string(t.size()) + ", " + std::to_string(u.size()) +
                   " and " + std::to_string(y.size()) + " samples; they must be equal");
  const std::size_t min_samples = std::max(options.min_samples, kMinRecordSamples);
  if (t.size() < min_samples)
    Fail(name, std::to_string(t.size()) + " samples, at least " + std::to_string(min_samples) +
                   " needed");
  Interval shortest{std::numeric_limits<double>::infinity(), ""}, longest{0.0, ""};
  for (std::size_t k = 0; k < t.size(); ++k) {
    for (const auto& [column, values] :
         {std::pair{"t", &t}, std::pair{"u", &u}, std::pair{"y", &y}})
      if (!std::isfinite((*values)[k]))
        throw InputError(name, std::string(column) + "[" + std::to_string(k) + "]",
                         "is not finite");
    if (k == 0) continue;
    const double dt = t[k] - t[k - 1];
    const std::string where = "t[" + std::to_string(k) + "]";
    if (!(dt > 0.0))
      throw InputError(name, where,
                       Short(t[k]) + " s is not after t[" + std::to_string(k - 1) +
                           "] = " + Short(t[k - 1]) + " s (time must increase strictly)");
    if (dt < shortest.dt) shortest = {dt, where};
    if (dt > longest.dt) longest = {dt, where};
  }
  Record r;
  r.file = std::move(name);
  r.t = std::move(t);
  r.u = std::move(u);
  r.y = std::move(y);
  NameSiColumns(r, "t", "u", "y");
  CheckSampling(r, shortest, longest, options);
  return r;
}

void LoadCsvReference(Signal& signal, const CsvOptions& options) {
  if (signal.csv_path.empty()) throw InputError("csv reference: no file given (expected csv:PATH)");
  const std::filesystem::path path(signal.csv_path);
  const std::array<ColumnSpec, 2> specs = {
      ColumnSpec{"time", "time", Quantity::kTime, kTimeNames, options.time_column,
                 options.time_unit},
      ColumnSpec{"reference", "output", Quantity::kLength, kReferenceNames, options.output_column,
                 options.output_unit}};
  Table table = ReadTable(path, path.string(), specs, kMinReferenceSamples);
  signal.samples =
      std::make_shared<const CubicSpline>(std::move(table.columns[0]), std::move(table.columns[1]));
}

Record RecordFromTrace(const Trace& trace, std::string file, double sample_time) {
  Record r;
  r.file = std::move(file);
  r.t = trace.t;
  r.u = trace.u_applied;
  r.y = trace.y;
  r.sample_time = sample_time;
  NameSiColumns(r, "t_s", "u_V", "y_m");
  return r;
}

void ApplyIntersample(const std::vector<std::string>& values, const std::vector<Record*>& records,
                      const std::string& what) {
  if (values.empty()) return;
  if (values.size() != 1 && values.size() != records.size())
    throw InputError(what + ": " + std::to_string(values.size()) + " values for " +
                     std::to_string(records.size()) +
                     " records; give one for all or one per record");
  for (std::size_t r = 0; r < records.size(); ++r)
    records[r]->intersample = ParseIntersample(values[values.size() == 1 ? 0 : r], what);
}

}  // namespace piezotune
