// The lane kernel for avx2: 8 lanes, two batches of 4 run as one (lanes_twin.hpp),
// compiled with the matching -m flags and called only where the CPU has them;
// include/piezotune/internal/sim/lanes_group.hpp says what they may share with the rest.
#include "piezotune/internal/sim/lanes_kernel.hpp"

namespace piezotune::internal {
void RunLanesAvx2(const LaneGroup& group, LaneStop* stops) {
  LaneKernel<Twin<xsimd::batch<double, xsimd::avx2>>>::Run(group, stops);
}
void RunLanesAvx2Half(const LaneGroup& group, LaneStop* stops) {
  LaneKernel<xsimd::batch<double, xsimd::avx2>>::Run(group, stops);
}
}  // namespace piezotune::internal
