#pragma once
// Internal: the plain data one lockstep group of the lane path hands to the kernel
// (src/sim/lanes_kernel.hpp). The kernel translation units are compiled with wider
// instruction sets (-mavx2, -mavx512f), so they include nothing but this header, xsimd
// and <cmath>: any inline function they shared with the rest of the library could be
// emitted there with AVX-512 code and picked by the linker for every caller. Everything
// else (plants' exact discretisation, metric tolerances, noise draws, Finish) is done in
// lanes.cpp, compiled for the baseline.

#include <cstdint>

#include "piezotune/control/gain_set.hpp"
#include "piezotune/sim/signal.hpp"

namespace piezotune::internal {

inline constexpr int kMaxLanes = 8;
inline constexpr int kLaneMaxStates = 6;   // kMaxLinearStates
inline constexpr int kLaneMaxDelay = 64;   // kMaxMeasurementDelay

struct LanePlant {
  int n = 2;
  double phi[kLaneMaxStates][kLaneMaxStates][kMaxLanes];
  double gv[kLaneMaxStates][kMaxLanes], gh[kLaneMaxStates][kMaxLanes];
  double A[kMaxLanes], B[kMaxLanes], C[kMaxLanes];
};

// A reference tabulated once for every group that shares it (ReferenceTable): per sample
// k, r(t_k) value, rate, acceleration, the feedback reference's value and rate, and the
// fundamental-fit basis sin(omega t_k), cos(omega t_k) (0 before the window).
inline constexpr int kReferenceRow = 7;

struct LaneGroup {
  int width = 1;  // lanes of the kernel; lanes >= count repeat lane 0 and are ignored
  int count = 1;
  double ts = 0.0;
  std::int64_t n = 0;
  const Signal* reference = nullptr;
  const double* reference_table = nullptr;  // n rows of kReferenceRow, or null: evaluate
  bool model_based = false, track_model = false, implicit = false, paper_law = true, feedforward = false;
  NominalTerm nominal = NominalTerm::kNone;
  int substeps = 1;
  double dt = 0.0, feedback_shift = 0.0;
  LanePlant plant, model;
  // Observer, controller, sensor, per lane.
  double inv_a[kMaxLanes], obs_b[kMaxLanes], obs_dp[kMaxLanes], beta[kMaxLanes], alpha[kMaxLanes], g[kMaxLanes];
  double ctl_a[kMaxLanes], inv_dp[kMaxLanes], lambda1[kMaxLanes], lambda2[kMaxLanes], gamma_ts[kMaxLanes];
  double theta_max[kMaxLanes], u_limit[kMaxLanes];
  double quantization[kMaxLanes], noise_std[kMaxLanes], noise_first[kMaxLanes];
  int delay[kMaxLanes];
  // Metrics, shared (they depend on the reference, Ts and n only).
  std::int64_t window_start = 0;
  double position_tolerance = 0.0, velocity_tolerance = 0.0, omega = 0.0;
  bool sine = false, step = false;
  double divergence_limit = 1.0, runaway_voltage = 1e12, settling_band = 0.02;
  // Draws the next `count` standard normals of lane `lane`'s sensor into out.
  void (*fill_noise)(void* context, int lane, double* out, int count) = nullptr;
  void* noise_context = nullptr;
};

// Where and how one lane stopped, and its metric sums then (MetricsAccumulator::Sums).
struct LaneStop {
  bool diverged = false;
  std::int64_t samples = 0;
  double max_u_cmd, max_u_applied, saturated, last_violation, max_error, sse, spe, sve;
  double window_count, normal[3][3], rhs[3], t10, t90, peak, last_x, last_unsettled;
};

void RunLanesSse2(const LaneGroup& group, LaneStop* stops);
void RunLanesAvx2(const LaneGroup& group, LaneStop* stops);
void RunLanesAvx512(const LaneGroup& group, LaneStop* stops);

}  // namespace piezotune::internal
