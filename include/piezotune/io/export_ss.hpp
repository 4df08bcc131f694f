#pragma once
// The identified linear part of a model as state-space models for MATLAB/Octave and
// python-control (`piezotune export --format ss-matlab | ss-python`, docs/formats.md).
//
// Input v [V], the applied voltage (after the amplifier's limit); output x [m], the tip
// deflection; states q = [x (m), x' (m/s), c_1..c_N (m)]. From the plant's linear part
// (docs/design.md, "Plant") with the Bouc-Wen state h at 0:
//   a*x'' + b*x' + x = dp*v + sum c_i,   tau_i*c_i' + c_i = k_i*v,
//   q' = A*q + B*v,   x = C*q + D*v   (D = 0).
// The hysteresis enters the force as -h, i.e. x'' gets -h/a; the exports carry the
// Bouc-Wen A, B, C and the amplifier range as named constants beside the matrices.
// The discrete model is the zero-order hold at Ts: Ad = Phi and Bd = Gamma_v of
// DiscretePlant (piezotune/model/discrete_plant.hpp), the simulator's own propagation bit
// for bit, not a second matrix exponential; Cd = C, Dd = D.
//
// Numbers are written in their shortest text that reads back to the identical double
// (FormatNumber), as in the gain-table exports.

#include <optional>
#include <string>
#include <vector>

#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/model/plant_parameters.hpp"

namespace piezotune {

// A single-input single-output state-space model with n states.
struct StateSpace {
  int n = 0;
  std::vector<double> a;  // n x n, row-major
  std::vector<double> b;  // n (a column)
  std::vector<double> c;  // n (a row)
  double d = 0.0;
};

// The continuous linear part of `plant` (above).
StateSpace ContinuousStateSpace(const PlantParameters& plant);
// Its zero-order hold at `sample_time` [s], from DiscretePlant.
StateSpace DiscreteStateSpace(const PlantParameters& plant, double sample_time);

enum class StateSpaceFormat { kMatlab, kPython };
// "ss-matlab" | "ss-python"; nullopt for any other name.
std::optional<StateSpaceFormat> FindStateSpaceFormat(const std::string& name);

// The files the exported model came from, named in its header comment.
struct StateSpaceSources {
  std::string model_file, model_sha256;  // model.json and its checksum
  std::string gains_file;                // the gain table, whose Ts the discrete model uses
};

// The model's linear part, continuous and discrete at the table's Ts, with its Bouc-Wen
// A, B, C, dp, the table's amplifier range (the simulator's) and the identified input
// delay (input_delay_s, and input_delay_samples: rounded to samples of Ts, as tune takes
// it) as named constants.
//   kMatlab: a script that builds sys_c = ss(A, B, C, D) and sys_d = ss(Ad, Bd, Cd, Dd, Ts)
//            with state, input and output names, in MATLAB and in Octave's control package;
//            in MATLAB also the units and the InputDelay (seconds for sys_c, samples for
//            sys_d), which Octave's control package does not have.
//   kPython: a module with the numpy arrays A, B, C, D, Ad, Bd, Cd, Dd and the constants at
//            top level, and sys_c, sys_d as python-control ss when python-control is
//            importable (else None). python-control has no delay: the delay is only the
//            constants.
std::string ExportStateSpace(const ModelFile& model, const GainTable& table,
                             StateSpaceFormat format, const StateSpaceSources& sources);

}  // namespace piezotune
