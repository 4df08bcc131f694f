// The lane kernel for sse2: 2 lanes (compiled with the matching -m flags, called only
// where the CPU has them; include/piezotune/internal/sim/lanes_group.hpp says what they may share
// with the rest).
#include "piezotune/internal/sim/lanes_kernel.hpp"

namespace piezotune::internal {
void RunLanesSse2(const LaneGroup& group, LaneStop* stops) {
  LaneKernel<xsimd::batch<double, xsimd::sse2>>::Run(group, stops);
}
}  // namespace piezotune::internal
