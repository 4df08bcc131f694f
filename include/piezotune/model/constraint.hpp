#pragma once
// Validation messages in one form, after Ceres':
//   "<Struct>::<field> = <value>. Violated constraint: <condition>"

#include <string>
#include <string_view>

namespace piezotune {

std::string FormatNumber(double value);  // shortest round-trip text of a double

namespace detail {
// Internal to the library's Validate() functions: throws InputError
// (piezotune/error.hpp) with the message above unless `ok`.
void Require(bool ok, std::string_view field, double value, std::string_view condition);
// The same with the condition written from the bounds themselves, so that a message cannot
// drift from its check: "lo <= name <= hi" (name: the field's last part) and a unit
// ("[samples]") when given. RequireInRange also refuses NaN.
void RequireInRange(double value, double lo, double hi, std::string_view field, std::string_view unit = "");
void RequireAtLeast(double value, double lo, std::string_view field, std::string_view unit = "");
void RequirePositive(double value, std::string_view field, std::string_view unit = "");  // finite, > 0
}  // namespace detail

}  // namespace piezotune
