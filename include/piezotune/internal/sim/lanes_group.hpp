#pragma once
// Internal: the plain data one lockstep group of the lane path hands to the kernel
// (include/piezotune/internal/sim/lanes_kernel.hpp), and what the kernel hands back.
//
// The kernel translation units are compiled with wider instruction sets (-mavx2,
// -mavx512f). An inline function they share with the rest of the library would be
// emitted there with those instructions, and the linker could pick that copy for every
// caller, on a CPU without them. So the kernels instantiate the loop's templates
// (include/piezotune/internal/sim/closed_loop.hpp, AddMetrics, SensorReading) on SIMD batch types
// only, and read and write the double data below with built-in operations alone (plain arrays, no
// std::array, no member functions). tests/sim/lane_symbols_test.sh checks the object files: every
// weak symbol there must name the kernel's instruction set.

#include <cstdint>

#include "piezotune/internal/sim/closed_loop.hpp"
#include "piezotune/internal/sim/metrics_accumulator.hpp"
#include "piezotune/sim/measurement.hpp"
#include "piezotune/sim/signal.hpp"

namespace piezotune::internal {

inline constexpr int kMaxLanes = 8;

// A reference tabulated once for every group that shares it (ReferenceTable): per sample
// k, r(t_k) value, rate, acceleration, the feedback reference's value and rate, and the
// fundamental-fit basis sin(omega t_k), cos(omega t_k) (0 before the window).
inline constexpr int kReferenceRow = 7;

struct LaneGroup {
  int count = 1;  // scenarios; lanes >= count repeat lane 0 and are ignored
  double ts = 0.0;
  std::int64_t n = 0;
  const Signal* reference = nullptr;
  const Signal* disturbance = nullptr;       // Scenario::output_disturbance, or null
  const double* reference_table = nullptr;   // n rows of kReferenceRow, or null: evaluate
  double feedback_shift = 0.0;               // [s], Variant::feedback_shift() * Ts
  LoopCoefficients<double> loop[kMaxLanes];  // ScenarioLoop of each lane's scenario
  MeasurementModel sensor[kMaxLanes];
  MetricWindow window;  // shared: it depends on the reference, Ts and n only
  double divergence_limit = 1.0, runaway_voltage = 1e12;
  // Each lane's sensor noise stream at the start (Random::CopyState of Random(seed)); the
  // kernel advances all lanes' at once (XoshiroNext on a batch of words).
  std::uint64_t noise_state[kMaxLanes][4] = {};
};

// Where and how one lane stopped, and its metric sums then.
struct LaneStop {
  bool diverged = false;
  std::int64_t samples = 0;
  MetricSums<double> sums;
};

void RunLanesSse2(const LaneGroup& group, LaneStop* stops);
void RunLanesAvx2(const LaneGroup& group, LaneStop* stops);      // 8 lanes: two batches of 4
void RunLanesAvx2Half(const LaneGroup& group, LaneStop* stops);  // 4 lanes: one batch
void RunLanesAvx512(const LaneGroup& group, LaneStop* stops);

}  // namespace piezotune::internal
