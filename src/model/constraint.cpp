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
  throw InputError::Field(std::string(field), FormatNumber(value), std::string(condition));
}

namespace {
std::string_view ShortName(std::string_view field) {
  const std::size_t colons = field.rfind("::");
  if (colons != std::string_view::npos) field.remove_prefix(colons + 2);
  const std::size_t dot = field.rfind('.');
  if (dot != std::string_view::npos) field.remove_prefix(dot + 1);
  return field;
}
std::string WithUnit(std::string condition, std::string_view unit) {
  if (!unit.empty()) condition += " [" + std::string(unit) + "]";
  return condition;
}
}  // namespace

void detail::RequireInRange(double value, double lo, double hi, std::string_view field, std::string_view unit) {
  Require(lo <= value && value <= hi, field, value,
          WithUnit(FormatNumber(lo) + " <= " + std::string(ShortName(field)) + " <= " + FormatNumber(hi), unit));
}

void detail::RequireAtLeast(double value, double lo, std::string_view field, std::string_view unit) {
  Require(lo <= value, field, value, WithUnit(std::string(ShortName(field)) + " >= " + FormatNumber(lo), unit));
}

void detail::RequirePositive(double value, std::string_view field, std::string_view unit) {
  Require(std::isfinite(value) && value > 0.0, field, value,
          WithUnit(std::string(ShortName(field)) + " > 0", unit));
}

}  // namespace piezotune
