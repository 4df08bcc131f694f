#pragma once
// The controller as C code for a real-time target (`piezotune export --format c`,
// docs/target.md): FILE.h and FILE.c, C99, no allocation, no global state, <math.h> only,
// usable from C++. Every exported name starts with the prefix (a C identifier), the
// include guard too, so exports with different prefixes link into one program:
//
//   typedef struct { ... } PREFIX_state;      observer, adaptation, the controller's model
//                                             (h_hat, creep), the last unlimited command
//   int    PREFIX_column_index(const char* name);              -1 if unknown
//   void   PREFIX_init(PREFIX_state* s, int column);
//   int    PREFIX_state_size(void);                            sizeof(PREFIX_state), for FFI
//   callers double PREFIX_step(PREFIX_state* s, double y, double xd, double xd_dot, double
//   xd_ddot); double PREFIX_step_at(PREFIX_state* s, double y, double xd, double xd_dot, double
//   xd_ddot,
//                         double xd_fb, double xd_fb_dot);
//
// One call is one controller sample, in the simulator's order (docs/design.md, "Scenarios
// and metrics"): u_k from y_k, the observer at t_k and theta_hat_k; theta_hat_k+1; v_k =
// the amplifier limit of u_k; the controller's model follows v_k; the observer integrates
// to t_k+1 with y_k and v_k held. It returns v_k [V]; u_k stays in the state (u_cmd).
// PREFIX_step_at takes the feedback reference of an aligned delay compensation, xd(t_k -
// d_c Ts) and its rate, from the caller; PREFIX_step computes it from the references of
// earlier calls (the sample itself for an integer d_c; cubic Hermite interpolation between
// two samples for a fractional one), and for a column without compensation it is the
// reference at t_k.
//
// The constants of every column (Ts, the limits, the gains, the variant, the nominal model
// and its exact ZOH discretisation) are computed here with the functions the simulator
// uses and written as the shortest text of each exact double, so the C code reproduces
// SimulateScenario's commands (tests/io/export_c_test.cpp: to 1e-12 relative, for every
// variant).
#include <string>

#include "piezotune/io/gain_table.hpp"
#include "piezotune/model/plant_parameters.hpp"

namespace piezotune {

struct ControllerCode {
  std::string header, source;  // FILE.h and FILE.c
};

// `prefix`: a C identifier ([A-Za-z_][A-Za-z0-9_]*, InputError otherwise); `header_name`:
// the name FILE.c includes ("gains.h"); `model` the controller's (nominal) model, whose U
// the table's saturation replaces; `source` and `model_source` name the files in comments.
ControllerCode ExportController(const GainTable& table, const PlantParameters& model,
                                const std::string& prefix, const std::string& header_name,
                                const std::string& source, const std::string& model_source);

}  // namespace piezotune
