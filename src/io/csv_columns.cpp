// The CSV header: columns found by name, units from the name or an option, never guessed.
#include "piezotune/internal/io/csv_columns.hpp"

#include <algorithm>
#include <array>
#include <cstdio>
#include <limits>
#include <optional>

#include "piezotune/error.hpp"

namespace piezotune::csv_detail {

namespace {
constexpr std::size_t kMaxCellEcho = 40;  // chars of a bad cell quoted back
}  // namespace

// ---- messages -------------------------------------------------------------------------

[[noreturn]] void Fail(const std::string& file, const std::string& what) {
  throw InputError(file, "", what);
}
[[noreturn]] void Fail(const std::string& file, std::uint64_t line, const std::string& what) {
  throw InputError(file, "line " + std::to_string(line), what);
}

// Compact number for messages ("0.005", "1.2e-05").
std::string Short(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", value);
  return buffer;
}

// 'text' for messages, shortened, with control characters (a stray \r) made visible.
std::string Quote(std::string_view text) {
  std::string out(1, '\'');
  for (const char c : text.substr(0, kMaxCellEcho)) {
    if (static_cast<unsigned char>(c) < 0x20) {
      char escaped[8];
      std::snprintf(escaped, sizeof(escaped), "\\x%02X", static_cast<unsigned>(c));
      out.append(escaped);
    } else {
      out.push_back(c);
    }
  }
  if (text.size() > kMaxCellEcho) out.append("...");
  out.push_back('\'');
  return out;
}

// ---- names and units ------------------------------------------------------------------

std::string_view ExampleUnit(Quantity q) {
  switch (q) {
    case Quantity::kTime:
      return "ms";
    case Quantity::kVoltage:
      return "mV";
    case Quantity::kLength:
      return "um";
    case Quantity::kFrequency:
      return "kHz";
  }
  return "";
}

std::string Lower(std::string_view text) {  // ASCII only: leaves UTF-8 bytes alone
  std::string out(text);
  for (char& c : out)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return out;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::string_view Unquote(std::string_view s) {
  s = Trim(s);
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = Trim(s.substr(1, s.size() - 2));
  return s;
}

// A lower-case header name split into a base name and a unit: "y [um]" and "y(um)" ->
// ("y", "um"); with `underscore_base` given, "y_um" -> ("y", "um") when the name starts
// with that base; without it, the text after the last '_' is the unit.
struct NameParts {
  std::string_view base, unit;
  bool has_unit = false;
};

std::optional<NameParts> BracketParts(std::string_view name) {
  if (name.empty()) return std::nullopt;
  const char close = name.back();
  if (close != ']' && close != ')') return std::nullopt;
  const std::size_t open = name.rfind(close == ']' ? '[' : '(');
  if (open == std::string_view::npos || open == 0) return std::nullopt;
  return NameParts{Trim(name.substr(0, open)), Trim(name.substr(open + 1, name.size() - open - 2)),
                   true};
}

// Whether `name` is `base` with an optional unit; the unit is returned in `unit`.
bool MatchesBase(std::string_view name, std::string_view base, NameParts& parts) {
  if (const auto bracket = BracketParts(name)) {
    if (bracket->base != base) return false;
    parts = *bracket;
    return true;
  }
  if (name == base) {
    parts = NameParts{name, {}, false};
    return true;
  }
  if (name.size() > base.size() + 1 && name.substr(0, base.size()) == base &&
      name[base.size()] == '_') {
    parts = NameParts{base, name.substr(base.size() + 1), true};
    return true;
  }
  return false;
}

NameParts SplitExplicit(std::string_view name) {
  if (const auto bracket = BracketParts(name)) return *bracket;
  const std::size_t underscore = name.rfind('_');
  if (underscore == std::string_view::npos || underscore + 1 == name.size())
    return {name, {}, false};
  return {name.substr(0, underscore), name.substr(underscore + 1), true};
}

std::string NameList(std::span<const std::string_view> names) {
  std::string out;
  for (std::string_view n : names) out += (out.empty() ? "" : ", ") + std::string(n);
  return out;
}

// The CsvOptions field that gives a column or its unit, for messages: "time_unit".
std::string Option(const ColumnSpec& spec, std::string_view field) {
  return std::string(spec.option) + "_" + std::string(field);
}

std::string HeaderList(const Header& header) {
  std::string out;
  for (const std::string& n : header.names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

Header ParseHeader(const std::string& file, std::string_view line) {
  Header header;
  const std::array<char, 3> candidates = {',', ';', '\t'};
  std::size_t best = 0;
  for (char c : candidates) {
    const auto count = static_cast<std::size_t>(std::count(line.begin(), line.end(), c));
    if (count > best) {
      best = count;
      header.delimiter = c;
    }
  }
  std::size_t start = 0;
  while (true) {
    const std::size_t end = line.find(header.delimiter, start);
    const std::string_view field =
        line.substr(start, end == std::string_view::npos ? end : end - start);
    header.names.emplace_back(Unquote(field));
    header.lower.push_back(Lower(header.names.back()));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  for (std::size_t i = 0; i < header.lower.size(); ++i) {
    if (header.lower[i].empty()) continue;
    for (std::size_t j = 0; j < i; ++j)
      if (header.lower[j] == header.lower[i])
        Fail(file, 1,
             "duplicate column name '" + header.names[i] + "' (columns " + std::to_string(j + 1) +
                 " and " + std::to_string(i + 1) + ")");
  }
  return header;
}

// The unit of column `index` from its name's unit (`parts`, views into the lower-case
// name) and the option's unit; nullptr when it has neither (units are never guessed: the
// caller names every such column at once, FailMissingUnits).
const Unit* ResolveUnit(const std::string& file, const ColumnSpec& spec, const Header& header,
                        std::size_t index, const NameParts& parts) {
  const std::string& column = header.names[index];
  // The unit as written (lower-casing keeps positions).
  const std::string unit_text(
      parts.has_unit ? std::string_view(column).substr(
                           static_cast<std::size_t>(parts.unit.data() - header.lower[index].data()),
                           parts.unit.size())
                     : std::string_view());
  const Unit* from_name = parts.has_unit ? FindUnit(spec.quantity, unit_text) : nullptr;
  if (!spec.unit.empty()) {
    const Unit* given = FindUnit(spec.quantity, spec.unit);
    if (!given)
      Fail(file, Option(spec, "unit") + " '" + spec.unit + "' is not a " +
                     std::string(QuantityName(spec.quantity)) + " unit (" +
                     UnitList(spec.quantity) + CaseHint(spec.quantity, spec.unit) + ")");
    if (parts.has_unit && from_name && from_name->to_si != given->to_si)
      Fail(file, 1,
           "column '" + column + "' is in " + unit_text + " but " + Option(spec, "unit") + " is '" +
               spec.unit + "' (rename the column or drop the option)");
    return given;
  }
  if (!parts.has_unit) return nullptr;
  if (!from_name)
    Fail(file, 1,
         "column '" + column + "': unit '" + unit_text + "' is not a " +
             std::string(QuantityName(spec.quantity)) + " unit (" + UnitList(spec.quantity) +
             CaseHint(spec.quantity, unit_text) + "; or give " + Option(spec, "unit") + ")");
  return from_name;
}

// "a", "a and b", "a, b and c".
std::string JoinAnd(const std::vector<std::string>& items) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i)
    out += (i == 0 ? "" : i + 1 == items.size() ? " and " : ", ") + items[i];
  return out;
}

void RequireUnits(const std::string& file, std::span<const ColumnSpec> specs,
                  std::span<const ColumnPick> picks) {
  std::vector<std::size_t> missing;
  for (std::size_t i = 0; i < picks.size(); ++i)
    if (!picks[i].unit) missing.push_back(i);
  if (missing.empty()) return;
  const bool one = missing.size() == 1;
  std::vector<std::string> columns, examples, options;
  for (const std::size_t i : missing) {
    const std::string& name = picks[i].name;
    const std::string unit(ExampleUnit(specs[i].quantity));
    columns.push_back("'" + name + "' (" + std::string(specs[i].role) + ")");
    examples.push_back(name + "_" + unit + (one ? " or '" + name + " [" + unit + "]'" : ""));
    options.push_back(Option(specs[i], "unit"));
  }
  Fail(file, 1,
       (one ? "column " : "columns ") + JoinAnd(columns) + (one ? " has" : " have") +
           " no unit: write " + (one ? "it" : "them") + " in the header, as " + JoinAnd(examples) +
           ", or give " + JoinAnd(options));
}

ColumnPick PickColumn(const std::string& file, const Header& header, const ColumnSpec& spec) {
  if (!spec.column.empty()) {
    const std::string wanted = Lower(Unquote(spec.column));
    for (std::size_t i = 0; i < header.lower.size(); ++i) {
      if (header.lower[i] != wanted) continue;
      return {i, header.names[i],
              ResolveUnit(file, spec, header, i, SplitExplicit(header.lower[i]))};
    }
    Fail(file, 1,
         "no column '" + spec.column + "' (" + Option(spec, "column") +
             "); header: " + HeaderList(header));
  }
  // Best-ranked column whose name is an accepted name with a unit of its quantity (or
  // none); a column that matches a name but carries a foreign suffix is only reported
  // when nothing better exists.
  constexpr std::size_t kNoRank = std::numeric_limits<std::size_t>::max();
  std::size_t best_rank = kNoRank, best = 0, tied = kNoRank;
  std::optional<std::pair<std::size_t, NameParts>> rejected;
  for (std::size_t i = 0; i < header.lower.size(); ++i) {
    for (std::size_t rank = 0; rank < spec.names.size() && rank <= best_rank; ++rank) {
      NameParts parts;
      if (!MatchesBase(header.lower[i], spec.names[rank], parts)) continue;
      if (parts.has_unit && spec.unit.empty() &&
          !FindUnit(spec.quantity, std::string_view(header.names[i])
                                       .substr(static_cast<std::size_t>(parts.unit.data() -
                                                                        header.lower[i].data()),
                                               parts.unit.size()))) {
        if (!rejected) rejected.emplace(i, parts);
        continue;
      }
      if (rank < best_rank) {
        best_rank = rank;
        best = i;
        tied = kNoRank;
      } else if (rank == best_rank) {
        tied = i;
      }
      break;
    }
  }
  if (best_rank != kNoRank) {
    if (tied != kNoRank)
      Fail(file, 1,
           "columns '" + header.names[best] + "' and '" + header.names[tied] + "' both name the " +
               std::string(spec.role) + " (rename one; or give " + Option(spec, "column") + ")");
    NameParts parts;
    MatchesBase(header.lower[best], spec.names[best_rank], parts);
    return {best, header.names[best], ResolveUnit(file, spec, header, best, parts)};
  }
  if (rejected) ResolveUnit(file, spec, header, rejected->first, rejected->second);  // throws
  Fail(file, 1,
       "no " + std::string(spec.role) + " column (accepted names: " + NameList(spec.names) +
           ", with a unit suffix such as _" + std::string(ExampleUnit(spec.quantity)) +
           "; or give " + Option(spec, "column") + "); header: " + HeaderList(header));
}

}  // namespace piezotune::csv_detail
