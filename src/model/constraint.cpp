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

std::string FormatLimit(double value) {
  if (std::isfinite(value) && value == std::floor(value) && std::abs(value) < 1e15)
    return std::to_string(static_cast<long long>(value));
  return FormatNumber(value);
}

void detail::Require(bool ok, std::string_view field, double value, std::string_view condition) {
  if (ok) return;
  throw InputError::Field(std::string(field), FormatLimit(value), std::string(condition));
}

void detail::RequireText(bool ok, std::string_view field, std::string_view value_text,
                         std::string_view condition) {
  if (ok) return;
  throw InputError::Field(std::string(field), std::string(value_text), std::string(condition));
}

void detail::Within(std::string_view owner, const std::function<void()>& validate) {
  try {
    validate();
  } catch (const InputError& e) {
    if (e.field().empty()) throw;
    std::string_view member = e.field();
    const std::size_t colons = member.find("::");
    if (colons != std::string_view::npos) member.remove_prefix(colons + 2);
    throw InputError::Field(std::string(owner) + "." + std::string(member), e.value(),
                            e.condition());
  }
}

namespace {
std::string_view ShortName(std::string_view field) {
  const std::size_t colons = field.rfind("::");
  if (colons != std::string_view::npos) field.remove_prefix(colons + 2);
  const std::size_t dot = field.rfind('.');
  if (dot != std::string_view::npos) field.remove_prefix(dot + 1);
  const std::size_t index = field.find('[');  // "delays[1]": an element of delays
  if (index != std::string_view::npos) field = field.substr(0, index);
  return field;
}
std::string WithUnit(std::string condition, std::string_view unit) {
  if (!unit.empty()) condition += " [" + std::string(unit) + "]";
  return condition;
}
}  // namespace

void detail::RequireInRange(double value, double lo, double hi, std::string_view field,
                            std::string_view unit) {
  Require(
      lo <= value && value <= hi, field, value,
      WithUnit(FormatLimit(lo) + " <= " + std::string(ShortName(field)) + " <= " + FormatLimit(hi),
               unit));
}

void detail::RequireAtLeast(double value, double lo, std::string_view field,
                            std::string_view unit) {
  Require(std::isfinite(value) && lo <= value, field, value,
          WithUnit(std::string(ShortName(field)) + " >= " + FormatLimit(lo) + " (finite)", unit));
}

void detail::RequirePositive(double value, std::string_view field, std::string_view unit) {
  Require(std::isfinite(value) && value > 0.0, field, value,
          WithUnit(std::string(ShortName(field)) + " > 0 (finite)", unit));
}

}  // namespace piezotune
