#pragma once
// Internal to the CSV reader (csv.cpp, csv_columns.cpp): the header's columns, their
// names and units, and the messages both files write. Not installed.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "piezotune/io/units.hpp"

namespace piezotune::csv_detail {

using piezotune::Quantity;
using piezotune::Unit;

constexpr std::string_view kTimeNames[] = {"t", "time"};
constexpr std::string_view kInputNames[] = {"u",         "voltage", "input", "v",
                                            "u_applied", "u_in",    "v_in"};
constexpr std::string_view kOutputNames[] = {"y", "displacement", "output",
                                             "x", "deflection",   "position"};
constexpr std::string_view kReferenceNames[] = {"xd", "x_d", "reference", "ref", "r", "y_ref", "y"};

// What the caller wants from the header: one column of a quantity.
struct ColumnSpec {
  std::string_view role;    // "time", "input", "output", "reference"
  std::string_view option;  // the CsvOptions field stem ("time": time_column, time_unit)
  Quantity quantity;
  std::span<const std::string_view> names;  // accepted names, best first
  std::string column;                       // chosen by option, empty: by name
  std::string unit;                         // given by option, empty: from the name's suffix
};

struct ColumnPick {
  std::size_t index = 0;       // field index in a row
  std::string name;            // as in the header
  const Unit* unit = nullptr;  // nullptr: neither the name nor the option gives one
};

struct Header {
  char delimiter = ',';
  std::vector<std::string> names;  // trimmed and unquoted, as written
  std::vector<std::string> lower;
};

// ---- messages (csv_columns.cpp) ----------------------------------------------------------
[[noreturn]] void Fail(const std::string& file, const std::string& what);
[[noreturn]] void Fail(const std::string& file, std::uint64_t line, const std::string& what);
std::string Short(double value);           // compact number: "0.005", "1.2e-05"
std::string Quote(std::string_view text);  // 'text', shortened, control characters visible
std::string_view Trim(std::string_view s);
std::string_view Unquote(std::string_view s);
std::string Lower(std::string_view text);  // ASCII only

// ---- columns (csv_columns.cpp) -----------------------------------------------------------
// The header row: delimiter detected, names trimmed and unquoted, duplicates refused.
Header ParseHeader(const std::string& file, std::string_view line);
// The column `spec` asks for and its unit (nullptr when neither its name nor the option
// gives one); throws InputError on a column missing, ambiguous or with a foreign unit.
ColumnPick PickColumn(const std::string& file, const Header& header, const ColumnSpec& spec);
// Throws one InputError naming every picked column without a unit (picks[i] is of
// specs[i]) and the two ways to give each: in the header or by its CsvOptions field.
void RequireUnits(const std::string& file, std::span<const ColumnSpec> specs,
                  std::span<const ColumnPick> picks);
std::string HeaderList(const Header& header);

}  // namespace piezotune::csv_detail
