#pragma once
// Parameters of the piezocantilever plant (docs/design.md "Plant"), SI units throughout:
//
//   a*x'' + b*x' + x = dp*sat(u) - h + c            x: tip deflection [m]
//   sat(u) = min(max(u, U.min), U.max)               u: command voltage [V]
//   h' = A*v' - B*|v'|*h - C*v'*|h|,  v = sat(u)     Bouc-Wen, n = 1
//   c = sum_i c_i,  tau_i*c_i' + c_i = k_i*v         creep, 0..kMaxCreepElements
//
// Defaults are the seed paper's identified values (Table 1 and section 4).

#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "piezotune/model/fields.hpp"

namespace piezotune {

// How a recorded input behaves between its samples (discrete_plant.hpp): held over each
// sample, as a DAC does (zoh), or linear to the next sample, the description of an input
// that varies continuously, as from a function generator or an analog chain (foh).
enum class Intersample { kZoh, kFoh };
std::string IntersampleName(Intersample intersample);  // "zoh" | "foh"
// "zoh" | "foh"; throws InputError naming `what`.
Intersample ParseIntersample(std::string_view text, std::string_view what);

// The amplifier's output range [V]: a number U means [-U, U], as "U": 10 does in the files;
// a unipolar stack amplifier is e.g. {0, 150}.
struct VoltageRange {
  double min = -10.0;
  double max = 10.0;

  constexpr VoltageRange() = default;
  constexpr VoltageRange(double limit) : min(-limit), max(limit) {}  // NOLINT: +-U, as in the files
  constexpr VoltageRange(double lo, double hi) : min(lo), max(hi) {}

  bool symmetric() const { return min == -max; }
  // Finite ends with min < max (for +-U: U > 0): the one condition every reader checks.
  bool valid() const { return std::isfinite(min) && std::isfinite(max) && min < max; }
  // The largest |v| in the range (U when symmetric): the scale of "% of the limit used".
  double scale() const { return std::max(std::abs(min), std::abs(max)); }
  double clamp(double v) const { return v < min ? min : max < v ? max : v; }  // std::clamp
  // Volts by which [lo, hi] leaves the range (<= 0 inside); peak - U when symmetric.
  double excess(double lo, double hi) const { return std::max(hi - max, min - lo); }
  bool contains(double lo, double hi) const { return excess(lo, hi) <= 0.0; }
  // "10" when symmetric, else "[0, 150]" (FormatNumber digits).
  std::string text() const;
  friend bool operator==(const VoltageRange&, const VoltageRange&) = default;
};

template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, VoltageRange>&&...) void VisitFields(F&& f,
                                                                                     P&... p) {
  f("min", p.min...);
  f("max", p.max...);
}

inline constexpr int kMaxCreepElements = 4;

struct CreepElement {
  double tau = 1.0;  // time constant [s]
  double k = 0.0;    // static gain [m/V]
};

template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, CreepElement>&&...) void VisitFields(F&& f,
                                                                                     P&... p) {
  f("tau", p.tau...);
  f("k", p.k...);
}

struct PlantParameters {
  double a = 4.4209e-9;             // inertia coefficient [s^2]            (seed paper, sec. 4)
  double b = 3.7378e-6;             // damping coefficient [s]              (seed paper, sec. 4)
  double dp = 6.8e-6;               // piezoelectric gain [m/V]             (seed paper, Table 1)
  double A = 3.08e-6;               // Bouc-Wen A [m/V]                     (seed paper, Table 1)
  double B = 0.2556;                // Bouc-Wen B [1/V]                     (seed paper, Table 1)
  double C = 0.0411;                // Bouc-Wen C [1/V]                     (seed paper, Table 1)
  VoltageRange U = 10.0;            // amplifier output range [V]; +-10 V   (seed paper, sec. 5)
  std::vector<CreepElement> creep;  // off by default: the paper gives no creep figures

  // Throws InputError naming the field and the violated condition, e.g.
  // "PlantParameters::B = 0.01. Violated constraint: B > |C| (Bouc-Wen boundedness)".
  void Validate() const;

  double natural_frequency() const;      // 1/sqrt(a) [rad/s]
  double damping_ratio() const;          // b/(2 sqrt(a)) [-]
  double hysteresis_saturation() const;  // A/(B+C) [m], |h| limit under monotone input
  int num_creep() const { return static_cast<int>(creep.size()); }
};

template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, PlantParameters>&&...) void VisitFields(F&& f,
                                                                                        P&... p) {
  f("a", p.a...);
  f("b", p.b...);
  f("dp", p.dp...);
  f("A", p.A...);
  f("B", p.B...);
  f("C", p.C...);
  f("U", p.U...);
  f("creep", p.creep...);
}

// The plant behind an amplifier whose applied voltage is k times v = sat(u) (a gain drift of
// the amplifier or the actuator): exactly the plant of v with dp, A, B, C and every creep
// gain k_i times k (h' = A k v' - B k |v'| h - C k v' |h| is the Bouc-Wen of k v). U is
// unchanged: the saturation acts on the command, before the gain. k > 0.
PlantParameters WithActuatorGain(PlantParameters plant, double k);

}  // namespace piezotune
