#include "piezotune/io/units.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "piezotune/error.hpp"

namespace piezotune {

namespace {

constexpr Unit kTimeUnits[] = {{"s", 1.0},          {"sec", 1.0},        {"ms", 1e-3}, {"us", 1e-6},
                               {"\xC2\xB5s", 1e-6}, {"\xCE\xBCs", 1e-6}, {"ns", 1e-9}};
constexpr Unit kVoltageUnits[] = {{"V", 1.0}, {"mV", 1e-3}, {"kV", 1e3}};
constexpr Unit kLengthUnits[] = {{"m", 1.0},          {"mm", 1e-3},
                                 {"um", 1e-6},        {"\xC2\xB5m", 1e-6},  // µm (micro sign)
                                 {"\xCE\xBCm", 1e-6},                       // μm (Greek mu)
                                 {"nm", 1e-9}};
constexpr Unit kFrequencyUnits[] = {{"Hz", 1.0}, {"kHz", 1e3}};

// Equal but for the case of ASCII letters (UTF-8 bytes compared as they are).
bool SameIgnoringCase(std::string_view a, std::string_view b) {
  auto fold = [](char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; };
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(),
                                            [&](char x, char y) { return fold(x) == fold(y); });
}

}  // namespace

std::span<const Unit> UnitsOf(Quantity q) {
  switch (q) {
    case Quantity::kTime:
      return kTimeUnits;
    case Quantity::kVoltage:
      return kVoltageUnits;
    case Quantity::kLength:
      return kLengthUnits;
    case Quantity::kFrequency:
      return kFrequencyUnits;
  }
  return {};
}

std::string_view QuantityName(Quantity q) {
  switch (q) {
    case Quantity::kTime:
      return "time";
    case Quantity::kVoltage:
      return "voltage";
    case Quantity::kLength:
      return "length";
    case Quantity::kFrequency:
      return "frequency";
  }
  return "";
}

std::string UnitList(Quantity q) {
  switch (q) {
    case Quantity::kTime:
      return "s, ms, us, ns";
    case Quantity::kVoltage:
      return "V, mV, kV";
    case Quantity::kLength:
      return "m, mm, um, nm";
    case Quantity::kFrequency:
      return "Hz, kHz";
  }
  return "";
}

const Unit* FindUnit(Quantity q, std::string_view name) {
  for (const Unit& u : UnitsOf(q))
    if (u.name == name) return &u;
  return nullptr;
}

std::string CaseHint(Quantity q, std::string_view unit) {
  for (const Unit& u : UnitsOf(q))
    if (SameIgnoringCase(u.name, unit))
      return "; prefixes are case-sensitive: did you mean " + std::string(u.name) + "?";
  return "";
}

double ParseQuantity(std::string_view text, Quantity q, std::string_view what) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  std::string_view unit = text.substr(static_cast<std::size_t>(end - text.data()));
  while (!unit.empty() && unit.front() == ' ') unit.remove_prefix(1);
  const Unit* u = error == std::errc() ? FindUnit(q, unit) : nullptr;
  if (!u || !std::isfinite(value))
    throw InputError(std::string(what) + ": '" + std::string(text) + "' is not a " +
                     std::string(QuantityName(q)) + " (expected a number and one of " +
                     UnitList(q) + CaseHint(q, unit) + ")");
  // A prefix below 1 divides by its whole reciprocal, so that 50um is 5e-05 m as written
  // (50 * 1e-6 is 4.9999999999999996e-05).
  return u->to_si >= 1.0 ? value * u->to_si : value / std::round(1.0 / u->to_si);
}

std::string FormatQuantity(double si, Quantity q) {
  const std::span<const Unit> units = UnitsOf(q);
  const Unit* best = nullptr;  // the largest unit not above |si|
  const Unit* smallest = &units.front();
  for (const Unit& u : units) {
    if (u.to_si < smallest->to_si) smallest = &u;
    if (std::abs(si) >= u.to_si && (!best || u.to_si > best->to_si)) best = &u;
  }
  if (si == 0.0) best = &units.front();
  if (!best) best = smallest;
  char number[32];  // 6 digits: 5e-05 m is "50 um", not "50.00000000000001 um"
  std::snprintf(number, sizeof(number), "%.6g", si / best->to_si);
  return std::string(number) + " " + std::string(best->name);
}

}  // namespace piezotune
