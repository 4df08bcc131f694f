#pragma once
// Physical quantities as people write them: a number and a unit ("50um", "7.5 ms", "10Hz").
// One table of units per quantity, for the CSV reader's headers and options and for the
// command line's values. Prefixes are case-sensitive (M is mega, m is milli).

#include <span>
#include <string>
#include <string_view>

namespace piezotune {

enum class Quantity { kTime, kVoltage, kLength, kFrequency };

struct Unit {
  std::string_view name;  // as written
  double to_si;           // the SI value of 1 unit (um: 1e-6 m)
};

std::span<const Unit> UnitsOf(Quantity q);
std::string_view QuantityName(Quantity q);                // "time", "length", ...
std::string UnitList(Quantity q);                         // "s, ms, us, ns"
const Unit* FindUnit(Quantity q, std::string_view name);  // nullptr: not a unit of q
// "; prefixes are case-sensitive: did you mean mV?" when only the case is wrong, else "".
std::string CaseHint(Quantity q, std::string_view unit);

// "50um" or "50 um" -> 5e-05 (SI): a finite number, then one of q's units. Throws
// InputError "<what>: '50 pm' is not a length (expected a number and one of m, mm, um, nm)".
double ParseQuantity(std::string_view text, Quantity q, std::string_view what);

// 5e-05 -> "50 um": the value in the largest of q's units that writes it >= 1 (SI when 0).
std::string FormatQuantity(double si, Quantity q);

}  // namespace piezotune
