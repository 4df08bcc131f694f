#include "piezotune/report/html.hpp"

#include <cmath>
#include <cstdio>

namespace piezotune::report {

std::string HtmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char ch : text) {
    switch (ch) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += ch;
    }
  }
  return out;
}

std::string FormatValue(double value, int digits) {
  if (std::isnan(value)) return "—";
  if (std::isinf(value)) return value > 0 ? "∞" : "−∞";
  char text[48];
  std::snprintf(text, sizeof text, "%.*g", digits, value);
  return text;
}

std::string FormatScaled(double value, double scale, const std::string& unit, int digits) {
  if (!std::isfinite(value)) return FormatValue(value, digits);
  return FormatValue(value * scale, digits) + (unit.empty() ? "" : " " + unit);
}

std::string HtmlTable(const std::vector<std::string>& header,
                      const std::vector<std::vector<std::string>>& rows,
                      const std::string& classes) {
  std::string out = "<table" + (classes.empty() ? std::string() : " class=\"" + classes + "\"") +
                    ">\n<thead><tr>";
  for (const auto& cell : header) out += "<th>" + cell + "</th>";
  out += "</tr></thead>\n<tbody>\n";
  for (const auto& row : rows) {
    out += "<tr>";
    for (const auto& cell : row) out += "<td>" + cell + "</td>";
    out += "</tr>\n";
  }
  return out + "</tbody></table>\n";
}

}  // namespace piezotune::report
