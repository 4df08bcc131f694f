#include "piezotune/model/plant_parameters.hpp"

#include <cmath>
#include <string>

#include "piezotune/error.hpp"
#include "piezotune/model/constraint.hpp"

namespace piezotune {

void PlantParameters::Validate() const {
  detail::RequirePositive(a, "PlantParameters::a", "s^2");
  detail::RequirePositive(b, "PlantParameters::b", "s");
  detail::RequirePositive(dp, "PlantParameters::dp", "m/V");
  detail::RequirePositive(A, "PlantParameters::A", "m/V");
  detail::Require(std::isfinite(C), "PlantParameters::C", C, "C finite [1/V]");
  detail::Require(std::isfinite(B) && B > std::abs(C), "PlantParameters::B", B,
                  "B > |C| = " + FormatNumber(std::abs(C)) + " (Bouc-Wen boundedness) [1/V]");
  if (U.symmetric()) detail::RequirePositive(U.max, "PlantParameters::U", "V");
  detail::Require(U.valid(), "PlantParameters::U.min", U.min,
                  "U.min < U.max = " + FormatNumber(U.max) + " (finite) [V]");
  detail::Require(
      num_creep() <= kMaxCreepElements, "PlantParameters::creep", num_creep(),
      "at most " + std::to_string(kMaxCreepElements) + " creep elements (kMaxCreepElements)");
  for (int i = 0; i < num_creep(); ++i) {
    const std::string name = "PlantParameters::creep[" + std::to_string(i) + "]";
    detail::RequirePositive(creep[i].tau, name + ".tau", "s");
    detail::Require(std::isfinite(creep[i].k), name + ".k", creep[i].k, "k finite [m/V]");
  }
}

PlantParameters WithActuatorGain(PlantParameters plant, double k) {
  plant.dp *= k;
  plant.A *= k;
  plant.B *= k;
  plant.C *= k;
  for (CreepElement& c : plant.creep) c.k *= k;
  return plant;
}

std::string VoltageRange::text() const {
  return symmetric() ? FormatNumber(max) : "[" + FormatNumber(min) + ", " + FormatNumber(max) + "]";
}

double PlantParameters::natural_frequency() const { return 1.0 / std::sqrt(a); }
double PlantParameters::damping_ratio() const { return b / (2.0 * std::sqrt(a)); }
double PlantParameters::hysteresis_saturation() const { return A / (B + C); }

std::string IntersampleName(Intersample intersample) {
  return intersample == Intersample::kFoh ? "foh" : "zoh";
}

Intersample ParseIntersample(std::string_view text, std::string_view what) {
  if (text == "zoh") return Intersample::kZoh;
  if (text == "foh") return Intersample::kFoh;
  throw InputError(std::string(what) + " '" + std::string(text) +
                   "': expected zoh (input held over each sample) or foh (linear between samples)");
}

}  // namespace piezotune
