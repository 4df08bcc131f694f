#pragma once
// Validation messages in one form, after Ceres':
//   "<Struct>::<field> = <value>. Violated constraint: <condition>"

#include <functional>
#include <string>
#include <string_view>

namespace piezotune {

std::string FormatNumber(double value);  // shortest round-trip text of a double
// A limit or value in a message: a whole number as an integer (1000000, not 1e+06), else
// FormatNumber's text.
std::string FormatLimit(double value);

namespace detail {
// Internal to the library's Validate() functions: throws InputError
// (piezotune/error.hpp) with the message above unless `ok`.
void Require(bool ok, std::string_view field, double value, std::string_view condition);
// The same with the condition written from the bounds themselves, so that a message cannot
// drift from its check: "lo <= name <= hi" (name: the field's last part) and a unit
// ("[samples]") when given. RequireInRange also refuses NaN.
void RequireInRange(double value, double lo, double hi, std::string_view field,
                    std::string_view unit = "");
void RequireAtLeast(double value, double lo, std::string_view field,
                    std::string_view unit = "");  // finite
void RequirePositive(double value, std::string_view field,
                     std::string_view unit = "");  // finite, > 0
// A rule whose value is not a number: "<field> = <value_text>. Violated constraint: ...".
void RequireText(bool ok, std::string_view field, std::string_view value_text,
                 std::string_view condition);
// Runs `validate` (a member's Validate()) and names a broken rule's field from its owner:
// "Variant::substeps" within "TuningSpec::variant" is "TuningSpec::variant.substeps".
void Within(std::string_view owner, const std::function<void()>& validate);
}  // namespace detail

}  // namespace piezotune
