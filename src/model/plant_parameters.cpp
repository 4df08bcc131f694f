#include "piezotune/model/plant_parameters.hpp"

#include <cmath>
#include <string>

#include "piezotune/error.hpp"
#include "piezotune/model/constraint.hpp"

namespace piezotune {

void PlantParameters::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  detail::Require(positive(a), "PlantParameters::a", a, "a > 0 (finite) [s^2]");
  detail::Require(positive(b), "PlantParameters::b", b, "b > 0 (finite) [s]");
  detail::Require(positive(dp), "PlantParameters::dp", dp, "dp > 0 (finite) [m/V]");
  detail::Require(positive(A), "PlantParameters::A", A, "A > 0 (finite) [m/V]");
  detail::Require(std::isfinite(C), "PlantParameters::C", C, "C finite [1/V]");
  detail::Require(std::isfinite(B) && B > std::abs(C), "PlantParameters::B", B,
          "B > |C| = " + FormatNumber(std::abs(C)) + " (Bouc-Wen boundedness) [1/V]");
  if (U.symmetric()) detail::Require(positive(U.max), "PlantParameters::U", U.max, "U > 0 (finite) [V]");
  detail::Require(U.valid(), "PlantParameters::U.min", U.min,
                  "U.min < U.max = " + FormatNumber(U.max) + " (finite) [V]");
  detail::Require(num_creep() <= kMaxCreepElements, "PlantParameters::creep.size()", num_creep(),
          "at most " + std::to_string(kMaxCreepElements) + " creep elements");
  for (int i = 0; i < num_creep(); ++i) {
    const std::string name = "PlantParameters::creep[" + std::to_string(i) + "]";
    detail::Require(positive(creep[i].tau), name + ".tau", creep[i].tau, "tau > 0 (finite) [s]");
    detail::Require(std::isfinite(creep[i].k), name + ".k", creep[i].k, "k finite [m/V]");
  }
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
