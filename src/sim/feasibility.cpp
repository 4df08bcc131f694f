#include "piezotune/sim/feasibility.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "piezotune/error.hpp"
#include "piezotune/model/bouc_wen.hpp"
#include "piezotune/model/discrete_plant.hpp"

namespace piezotune {

namespace {

constexpr int kMaxBracketDoublings = 60;     // bracket growth from 1 V: up to ~1e18 V
constexpr int kMaxIterations = 200;          // safeguarded Newton/bisection steps per sample
constexpr double kVoltageTolerance = 1e-12;  // relative to max(1 V, |u|)

// g(u) = dp*u - h(u), h the Bouc-Wen state after the jump from u_prev to u.
struct Inverse {
  double dp;
  BoucWenBranches<double> hysteresis;
  double h_prev, u_prev;
  double Residual(double u, double target) const {
    return dp * u - BoucWenJump(h_prev, u - u_prev, hysteresis) - target;
  }
};

// Root of Residual in u by bracketing then bisection with secant steps (Illinois).
bool Solve(const Inverse& f, double target, double& u) {
  double lo = f.u_prev, hi = f.u_prev;
  double f_lo = f.Residual(lo, target), f_hi = f_lo;
  if (f_lo == 0.0) {
    u = lo;
    return true;
  }
  // Expand towards the root: g increases with u when dp exceeds the hysteresis slope.
  const double direction = f_lo < 0.0 ? 1.0 : -1.0;
  double step = 1.0;
  int doublings = 0;
  for (;; step *= 2.0) {
    if (++doublings > kMaxBracketDoublings) return false;
    hi = f.u_prev + direction * step;
    f_hi = f.Residual(hi, target);
    if (!std::isfinite(f_hi)) return false;
    if ((f_hi > 0.0) != (f_lo > 0.0) || f_hi == 0.0) break;
    lo = hi;
    f_lo = f_hi;
  }
  int side = 0;
  for (int i = 0; i < kMaxIterations; ++i) {
    double mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);  // regula falsi
    if (!(std::isfinite(mid)) || mid <= std::min(lo, hi) || mid >= std::max(lo, hi))
      mid = 0.5 * (lo + hi);
    const double f_mid = f.Residual(mid, target);
    if (f_mid == 0.0 || std::abs(hi - lo) <= kVoltageTolerance * std::max(1.0, std::abs(mid))) {
      u = mid;
      return true;
    }
    if ((f_mid > 0.0) == (f_hi > 0.0)) {
      hi = mid;
      f_hi = f_mid;
      if (side == 1) f_lo *= 0.5;  // Illinois: halve the stale end
      side = 1;
    } else {
      lo = mid;
      f_lo = f_mid;
      if (side == -1) f_hi *= 0.5;
      side = -1;
    }
  }
  u = 0.5 * (lo + hi);
  return true;
}

}  // namespace

FeasibilityBound InverseVoltageBound(const PlantParameters& plant, const Signal& reference,
                                     double sample_time, double duration) {
  plant.Validate();
  if (reference.kind == SignalKind::kSweep)
    throw InputError("InverseVoltageBound: a sweep is a set of sines; expand it first");
  if (!(sample_time > 0.0) || !(duration > 0.0))
    throw InputError("InverseVoltageBound: sample_time and duration must be > 0");
  PlantParameters unlimited = plant;
  unlimited.U = std::numeric_limits<double>::max();  // +-max
  const DiscretePlant<double> discrete(PlantCoefficients<double>::FromParameters(unlimited),
                                       sample_time);
  const BoucWenBranches<double>& hysteresis = discrete.update().hysteresis;
  PlantState<double> state;
  const auto n = static_cast<std::int64_t>(std::llround(duration / sample_time));
  const double measured_from = reference.period();  // after the first period of a sine
  FeasibilityBound bound;
  for (std::int64_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * sample_time;
    const SignalSample r = reference.Evaluate(t);
    double creep = 0.0;
    for (int i = 2; i < discrete.num_linear_states(); ++i) creep += state.q[i];
    const double target = plant.a * r.acceleration + plant.b * r.rate + r.value - creep;
    const Inverse f{plant.dp, hysteresis, state.h, state.v_prev};
    double u = state.v_prev;
    if (!Solve(f, target, u)) {
      bound.solved = false;
      bound.peak_voltage = bound.max_voltage = std::numeric_limits<double>::infinity();
      bound.min_voltage = -bound.peak_voltage;
      bound.time_of_peak = t;
      return bound;
    }
    if (t >= measured_from - 0.5 * sample_time) {
      if (std::abs(u) > bound.peak_voltage) {
        bound.peak_voltage = std::abs(u);
        bound.time_of_peak = t;
      }
      bound.min_voltage = std::min(bound.min_voltage, u);
      bound.max_voltage = std::max(bound.max_voltage, u);
    }
    discrete.Step(state, u);
  }
  return bound;
}

}  // namespace piezotune
