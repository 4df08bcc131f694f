#pragma once
// Gain-table exports for real-time targets. Every format carries, per
// column, the gains (beta, alpha, lambda1, lambda2, gamma, theta_max), Ts, U and the
// variant switches, in SI units, with numbers written in their shortest form that
// reads back to the identical double (FormatNumber, std::to_chars), so a value survives the round
// trip JSON -> export -> compiler/parser bit for bit.
//
// Formats:
//   json      the gain table itself (gains.json schema), restricted to the chosen columns.
//   c-header  (deprecated: `export --format c`, piezotune/io/export_c.hpp, writes the
//             controller itself, with prefixed names.)
//             C99/C++ header: enums for the variant switches, one typedef'd struct type
//             and one `static const` instance per column, `piezotune_gains_<name>`, plus
//             an array of pointers to them. No theta bound is has_theta_bound = 0 with
//             theta_max = DBL_MAX (so a plain clamp is harmless). Compiles warning-free
//             with -Wall -Wextra -Werror -pedantic as C99 and as C++.
//   matlab    MATLAB/Octave script: one struct per column, `piezotune_gains_<name>`, with
//             the same fields (theta_max = Inf when unbounded; variant switches both as
//             names and as the C enum codes), plus a cell array of all columns.
//   csv       one header row and one row per column; theta_max "inf" when unbounded.
//
// Column names become identifiers by replacing every character outside [A-Za-z0-9_]
// with '_'; two columns mapping to the same identifier is an InputError.

#include <string>

#include "piezotune/io/gain_table.hpp"

namespace piezotune {

enum class ExportFormat { kJson, kCHeader, kMatlab, kCsv };

// "json", "c-header", "matlab", "csv"; throws InputError listing them.
ExportFormat ParseExportFormat(const std::string& text);
std::string ToString(ExportFormat format);

// The integer codes of the variant enums in the C header and the MATLAB script.
int ExportCode(ControlLawForm value);          // paper 0, lyapunov 1
int ExportCode(NominalTerm value);             // none 0, state 1, reference 2
int ExportCode(ObserverModel value);           // paper 0, model_based 1
int ExportCode(ObserverDiscretization value);  // euler 0, implicit 1
int ExportCode(DelayCompensation value);       // none 0, aligned 1

// The identifier suffix for a column name ("1Hz" -> "1Hz", "30 Hz/a" -> "30_Hz_a").
std::string ColumnIdentifier(const std::string& name);

// `text` made safe inside a /* */ comment or after a % or #: no "*/", no line break.
std::string CommentText(std::string text);

// A number as the exports write it: FormatNumber, the shortest text of the exact double.
// Throws InputError "<where>: refusing to export a non-finite value" for NaN and inf.
std::string ExportNumber(double value, const std::string& where);

// Renders `table` (all its columns) in `format`. `source` names the gain-table file in
// the generated comments. Throws InputError for a non-finite gain or clashing names.
std::string ExportGainTable(const GainTable& table, ExportFormat format, const std::string& source);

}  // namespace piezotune
