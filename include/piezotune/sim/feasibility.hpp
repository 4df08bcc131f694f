#pragma once
// The feasibility bound of a plant and a reference (docs/design.md "Delay, amplifier range,
// feasibility"): the peak |u| of the exact continuous-time inverse of the plant,
//
//   dp*u(t) - h(t) + c(t) = a*xd''(t) + b*xd'(t) + xd(t),   h: Bouc-Wen driven by u,
//
// solved sample by sample from rest (u = 0, h = 0, creep at rest): at t_k the creep c_k is
// known from the past input, and u_k is the root of dp*u - BoucWenJump(h_{k-1}, u - u_{k-1})
// = a*xd'' + b*xd' + xd - c_k (monotone in u when dp exceeds the hysteresis slope, which
// B > |C| and dp > 2AB/(B+C) guarantee; otherwise the root nearest u_{k-1} is taken by
// bracketing). The plant is then advanced over the sample with u_k by the same
// DiscretePlant the simulator runs, so the hysteresis and creep states follow the model's
// own equations. Any controller that tracks xd exactly must apply this u, so none tracks it
// with less: if the bound exceeds the amplifier's limit U (or, for an asymmetric range, the
// needed [min u_k, max u_k] leaves the range), no controller meets the reference on that
// plant within U.
//
// The peak is taken after the first period for a sine (the start-up transient from rest is
// not part of the periodic loop) and over the whole run otherwise (a step: the static
// inverse of its height). Signals are evaluated exactly at the samples t_k = k*Ts of a run of
// `duration` seconds.

#include <limits>

#include "piezotune/model/plant_parameters.hpp"
#include "piezotune/sim/signal.hpp"

namespace piezotune {

struct FeasibilityBound {
  double peak_voltage = 0.0;  // max |u_k| over the measured part of the run [V]
  // min and max of u_k there [V]: the range the amplifier must give (VoltageRange::contains).
  double min_voltage = std::numeric_limits<double>::infinity();
  double max_voltage = -std::numeric_limits<double>::infinity();
  double time_of_peak = 0.0;  // t_k of that peak [s]
  bool solved = true;         // false if the inverse found no root at some sample
};

// Throws InputError for invalid plant parameters or a sweep reference.
FeasibilityBound InverseVoltageBound(const PlantParameters& plant, const Signal& reference,
                                     double sample_time, double duration);

}  // namespace piezotune
