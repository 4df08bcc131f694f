#pragma once
// Small HTML helpers for the report: escaping, numbers for people, tables.

#include <string>
#include <vector>

namespace piezotune::report {

// Escapes &, <, >, " and '.
std::string HtmlEscape(const std::string& text);

// A number with `digits` significant digits ("4.421e-09", "15.0"); "—" for NaN,
// "∞"/"−∞" for infinities.
std::string FormatValue(double value, int digits = 4);

// value * scale with its unit: FormatScaled(5e-5, 1e6, "µm") = "50 µm"; non-finite as above.
std::string FormatScaled(double value, double scale, const std::string& unit, int digits = 4);

// A <table>: header cells and rows of cells, each cell HTML already (escape text first).
// `classes` are set on the table element.
std::string HtmlTable(const std::vector<std::string>& header,
                      const std::vector<std::vector<std::string>>& rows,
                      const std::string& classes = "");

}  // namespace piezotune::report
