// The lane kernel's vocabulary (include/piezotune/internal/sim/lanes_kernel.hpp, Ops on xsimd
// batches and on twins) against Ops<double> on the values a run's sums start from or can meet:
// signed zeros, infinities and NaN, where min/max instructions and a compare-and-select can differ.
// On SSE2, the baseline every x86-64 test machine runs; the wider sets run the same templates.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "piezotune/internal/sim/lanes_kernel.hpp"

namespace piezotune {
namespace {

using Batch = xsimd::batch<double, xsimd::sse2>;
using TwinBatch = internal::Twin<Batch>;
using S = Ops<double>;

const std::vector<double> kValues = {-std::numeric_limits<double>::infinity(),
                                     -1.5,
                                     -0.0,
                                     0.0,
                                     2.0,
                                     std::numeric_limits<double>::infinity(),
                                     std::numeric_limits<double>::quiet_NaN()};

template <class B>
std::vector<std::uint64_t> LaneBits(const B& x) {
  alignas(64) double a[B::size];
  x.store_aligned(a);
  std::vector<std::uint64_t> out;
  for (double v : a) out.push_back(std::bit_cast<std::uint64_t>(v));
  return out;
}

template <class B>
void ExpectLikeTheScalar(double a, double b, double lo, double hi) {
  using O = Ops<B>;
  const std::vector<std::uint64_t> min(B::size, std::bit_cast<std::uint64_t>(S::Min(a, b)));
  const std::vector<std::uint64_t> max(B::size, std::bit_cast<std::uint64_t>(S::Max(a, b)));
  const std::vector<std::uint64_t> clamp(B::size,
                                         std::bit_cast<std::uint64_t>(S::Clamp(a, lo, hi)));
  EXPECT_EQ(LaneBits(O::Min(B(a), B(b))), min) << "Min(" << a << ", " << b << ")";
  EXPECT_EQ(LaneBits(O::Max(B(a), B(b))), max) << "Max(" << a << ", " << b << ")";
  EXPECT_EQ(LaneBits(O::Clamp(B(a), B(lo), B(hi))), clamp)
      << "Clamp(" << a << ", " << lo << ", " << hi << ")";
}

TEST(LaneOpsTest, MinMaxAndClampAreTheScalarsBitForBit) {
  for (double a : kValues)
    for (double b : kValues) {
      ExpectLikeTheScalar<Batch>(a, b, -1.5, 2.0);
      ExpectLikeTheScalar<TwinBatch>(a, b, -1.5, 2.0);
      if (!(b > 0.0)) continue;  // a clamp's range, lo <= hi: [-b, b]
      ExpectLikeTheScalar<Batch>(a, b, -b, b);
      ExpectLikeTheScalar<TwinBatch>(a, b, -b, b);
    }
}

}  // namespace
}  // namespace piezotune
