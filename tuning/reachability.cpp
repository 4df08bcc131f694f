#include "piezotune/tuning/reachability.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "piezotune/error.hpp"
#include "piezotune/io/units.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/tuning/tune_summary.hpp"

namespace piezotune {

namespace {

constexpr double kUnitStep = 1000.0;  // between nm, um, mm and m

// "; 886 times U, near 1000: is a length unit wrong (nm, um, mm)?" when needed/U is within
// kUnitSlipFactor of a power of 1000, else "".
std::string UnitHint(double ratio) {
  const double k = std::round(std::log10(ratio) / std::log10(kUnitStep));
  if (!(k >= 1.0)) return "";
  const double power = std::pow(kUnitStep, k);
  if (ratio < power / kUnitSlipFactor || ratio > power * kUnitSlipFactor) return "";
  return "; " + FixedText(ratio, 0) + " times U, near " + FormatLimit(power) +
         ": is a length unit wrong (nm, um, mm)?";
}

double Peak(const Signal& reference) { return std::abs(reference.offset) + reference.scale(); }

}  // namespace

void RequireReachable(const Signal& reference, const FeasibilityBound& bound,
                      const VoltageRange& range, std::string_view where, std::string_view plant) {
  if (range.contains(bound.min_voltage, bound.max_voltage)) return;
  const std::string needs = range.symmetric() ? FixedText(bound.peak_voltage, 2) + " V"
                                              : "[" + FixedText(bound.min_voltage, 2) + ", " +
                                                    FixedText(bound.max_voltage, 2) + "] V";
  throw InputError(std::string(where) + ": " + reference.ToString() + " (peak " +
                   FormatQuantity(Peak(reference), Quantity::kLength) + ") needs " + needs +
                   " on " + std::string(plant) + ", more than U = " + range.text() +
                   " V: no controller can track it" + UnitHint(bound.peak_voltage / range.scale()));
}

void RequireReachableColumns(const TuningSpec& spec, const ScenarioFactory& factory,
                             const std::vector<ReferenceFeasibility>& feasibility) {
  for (std::size_t c = 0; c < spec.columns.size(); ++c) {
    const SpecColumn& column = spec.columns[c];
    const std::string where =
        spec.file + ": /references/" + std::to_string(c) + " (" + column.name + ")";
    RequireReachable(column.reference,
                     InverseVoltageBound(factory.nominal(), column.reference, spec.sample_time,
                                         DefaultDuration(column.reference)),
                     factory.saturation(), where, "the nominal plant");
    const ReferenceFeasibility& f = feasibility[c];
    if (!f.included.empty() || f.excess.empty()) continue;
    const std::size_t least = static_cast<std::size_t>(
        std::min_element(f.excess.begin(), f.excess.end()) - f.excess.begin());
    RequireReachable(
        column.reference, f.bounds[least], factory.saturation(), where,
        "every plant of the robust set (the least: " + factory.plants()[least].label + ")");
  }
}

}  // namespace piezotune
