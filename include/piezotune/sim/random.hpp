#pragma once
// A small, portable, seeded random source (xoshiro256** seeded through splitmix64,
// normals by Box-Muller on the portable log, sin and cos), so runs are bit-identical
// across standard libraries, thread counts and lane widths: every scenario owns one,
// seeded from the scenario's seed.

#include <cstdint>

#include "piezotune/model/scalar.hpp"

namespace piezotune {

// One step of xoshiro256** (Blackman and Vigna) on the state s[0..3]: the next 64 bits.
// Written with shifts and adds only (x*5 = (x << 2) + x, x*9 = (x << 3) + x, the same bits
// mod 2^64), so that the lane path runs it on a SIMD batch of words, one stream per lane
// (include/piezotune/internal/sim/lanes_kernel.hpp), and draws what each lane's own Random would.
template <typename U>
U XoshiroNext(U* s) {
  auto rotl = [](const U& x, int k) { return (x << k) | (x >> (64 - k)); };
  const U five = (s[1] << 2) + s[1];
  const U r = rotl(five, 7);
  const U result = (r << 3) + r;
  const U t = s[1] << 17;
  s[2] ^= s[0];
  s[3] ^= s[1];
  s[1] ^= s[2];
  s[0] ^= s[3];
  s[2] ^= t;
  s[3] = rotl(s[3], 45);
  return result;
}

// The Box-Muller pair of the uniforms u1 in (0, 1] and u2 in [0, 1):
// sqrt(-2 ln u1) * (cos 2 pi u2, sin 2 pi u2). One definition for the scalar Random and the
// lane path's noise (include/piezotune/internal/sim/lanes_kernel.hpp), on double or a SIMD batch.
template <typename T, typename O = Ops<T>>
void BoxMuller(const T& u1, const T& u2, T& first, T& second) {
  const T radius = O::Sqrt(T(-2.0) * math::Log<T, O>(u1));
  T sine, cosine;
  math::SinCosTurns<T, O>(u2, sine, cosine);
  first = radius * cosine;
  second = radius * sine;
}

class Random {
 public:
  explicit Random(std::uint64_t seed) {
    for (auto& word : state_) word = SplitMix64(seed);
  }

  std::uint64_t NextBits() { return XoshiroNext(state_); }

  // Uniform on [0, 1): the top 53 bits as a multiple of 2^-53.
  double Uniform() { return static_cast<double>(NextBits() >> 11) * 0x1.0p-53; }

  // The uniforms of one Box-Muller pair: u1 in (0, 1], u2 in [0, 1).
  void UniformPair(double& u1, double& u2) {
    u1 = 1.0 - Uniform();
    u2 = Uniform();
  }

  // Standard normal: the two of a Box-Muller pair in turn.
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1, u2, first;
    UniformPair(u1, u2);
    BoxMuller(u1, u2, first, spare_);
    has_spare_ = true;
    return first;
  }

  // The generator's state, for the lane path to advance one stream per lane.
  void CopyState(std::uint64_t* out) const {
    for (int i = 0; i < 4; ++i) out[i] = state_[i];
  }

  // Derives an independent seed for stream `index` of a base seed.
  static std::uint64_t Derive(std::uint64_t seed, std::uint64_t index) {
    std::uint64_t s = seed ^ (0x9e3779b97f4a7c15ULL * (index + 1));
    return SplitMix64(s);
  }

 private:
  static std::uint64_t SplitMix64(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }

  std::uint64_t state_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace piezotune
