// The lane kernel for avx512f: 8 lanes (compiled with the matching -m flags, called only
// where the CPU has them; include/piezotune/internal/sim/lanes_group.hpp says what they may share
// with the rest).
#include "piezotune/internal/sim/lanes_kernel.hpp"

namespace piezotune::internal {
void RunLanesAvx512(const LaneGroup& group, LaneStop* stops) {
  LaneKernel<xsimd::batch<double, xsimd::avx512f>>::Run(group, stops);
}
}  // namespace piezotune::internal
