#include "piezotune/model/constraint.hpp"

#include <charconv>
#include <cmath>
#include <stdexcept>

#include "piezotune/error.hpp"

namespace piezotune {

std::string FormatNumber(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

void detail::Require(bool ok, std::string_view field, double value, std::string_view condition) {
  if (ok) return;
  throw InputError(std::string(field) + " = " + FormatNumber(value) +
                              ". Violated constraint: " + std::string(condition));
}

}  // namespace piezotune
