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
}  // namespace detail

}  // namespace piezotune
