#pragma once
// Internal: two SIMD batches run as one lane group
// (include/piezotune/internal/sim/lanes_kernel.hpp). Every operation is issued on both halves back
// to back, so the group carries two independent dependency chains through each sample and the core
// overlaps them. The loop's sample is one long chain (y, u, v, the jump of h, x, and the observer
// behind the model's jump), and with one batch of 4 lanes on AVX2 its latency, not the core's
// throughput, set the pace (docs/design.md "The lane path of the batch runner"). Each half computes
// exactly what one batch of its lanes computes, so each lane's bits are unchanged.

#include <cstddef>
#include <type_traits>

#include "piezotune/model/portable_math.hpp"
#include "piezotune/model/scalar.hpp"

namespace piezotune {
namespace internal {

// V: an xsimd batch of double or of 64-bit words, or a batch_bool (the masks).
template <class V>
struct Twin {
  V lo, hi;  // lanes 0..V::size-1 and V::size..2*V::size-1
  static constexpr std::size_t size = 2 * V::size;

  Twin() = default;
  Twin(const V& low, const V& high) : lo(low), hi(high) {}
  template <class S, class = std::enable_if_t<std::is_arithmetic_v<S>>>
  Twin(S value)
      : lo(value), hi(value) {}  // broadcast, as a batch's constructor (implicit, as there)

  template <class P>
  static Twin load_aligned(const P* p) {
    return {V::load_aligned(p), V::load_aligned(p + V::size)};
  }
  template <class P>
  void store_aligned(P* p) const {
    lo.store_aligned(p);
    hi.store_aligned(p + V::size);
  }

  // Hidden friends, as xsimd's own: a double or a word on either side broadcasts.
  template <class F>
  friend auto Both(const Twin& a, const Twin& b, F f) {
    return Twin<decltype(f(a.lo, b.lo))>{f(a.lo, b.lo), f(a.hi, b.hi)};
  }
  friend auto operator+(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x + y; });
  }
  friend auto operator-(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x - y; });
  }
  friend auto operator*(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x * y; });
  }
  friend auto operator/(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x / y; });
  }
  friend auto operator&(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x & y; });
  }
  friend auto operator|(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x | y; });
  }
  friend auto operator^(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x ^ y; });
  }
  friend auto operator||(const Twin& a, const Twin& b) { return a | b; }
  friend auto operator==(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x == y; });
  }
  friend auto operator!=(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x != y; });
  }
  friend auto operator<(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x < y; });
  }
  friend auto operator>(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x > y; });
  }
  friend auto operator<=(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x <= y; });
  }
  friend auto operator>=(const Twin& a, const Twin& b) {
    return Both(a, b, [](const V& x, const V& y) { return x >= y; });
  }
  friend Twin operator<<(const Twin& a, int k) { return {a.lo << k, a.hi << k}; }
  friend Twin operator>>(const Twin& a, int k) { return {a.lo >> k, a.hi >> k}; }
  friend Twin operator-(const Twin& a) { return {-a.lo, -a.hi}; }
  friend auto operator!(const Twin& a) { return Twin<decltype(!a.lo)>{!a.lo, !a.hi}; }
  Twin& operator+=(const Twin& b) { return *this = *this + b; }
  Twin& operator^=(const Twin& b) { return *this = *this ^ b; }
};

// exp, log1p and tanh on a batch or a twin, O its Ops: the portable ones the scalar loop
// runs on double (piezotune/model/portable_math.hpp), so each lane's result is the
// scalar's bit for bit. Ops<xsimd batch> (lanes_kernel.hpp) and Ops<Twin> below take them.
template <class B, class O>
struct PortableFunctions {
  static B Exp(const B& x) { return math::Exp<B, O>(x); }
  static B Log1p(const B& x) { return math::Log1p<B, O>(x); }
  template <class M>
  static B Log1p(const B& x, const M& where) {
    return O::Select(where, Log1p(x), B(0.0));
  }
  static B Tanh(const B& x) { return math::Tanh<B, O>(x); }
};

}  // namespace internal

// The equations' vocabulary on a twin: each half by Ops of its batch (lanes_kernel.hpp),
// and exp, log1p and tanh as the batch runs them, on both halves interleaved.
template <class V>
struct Ops<internal::Twin<V>>
    : internal::PortableFunctions<internal::Twin<V>, Ops<internal::Twin<V>>> {
  using B = internal::Twin<V>;
  using OV = Ops<V>;
  using M = internal::Twin<typename OV::M>;
  using U = internal::Twin<typename OV::U>;
  using Value = B;
  static B ValueOf(const B& x) { return x; }
  static B Select(const M& m, const B& a, const B& b) {
    return {OV::Select(m.lo, a.lo, b.lo), OV::Select(m.hi, a.hi, b.hi)};
  }
  static bool Any(const M& m) { return OV::Any(m.lo | m.hi); }
  static bool All(const M& m) { return OV::All(m.lo & m.hi); }
  static B Abs(const B& x) { return {OV::Abs(x.lo), OV::Abs(x.hi)}; }
  static B Sqrt(const B& x) { return {OV::Sqrt(x.lo), OV::Sqrt(x.hi)}; }
  static B Min(const B& a, const B& b) { return {OV::Min(a.lo, b.lo), OV::Min(a.hi, b.hi)}; }
  static B Max(const B& a, const B& b) { return {OV::Max(a.lo, b.lo), OV::Max(a.hi, b.hi)}; }
  static B Clamp(const B& v, const B& lo, const B& hi) {
    return {OV::Clamp(v.lo, lo.lo, hi.lo), OV::Clamp(v.hi, lo.hi, hi.hi)};
  }
  static B Pow2(const B& k) { return {OV::Pow2(k.lo), OV::Pow2(k.hi)}; }
  static B SplitExponent(const B& x, B& e) {
    return {OV::SplitExponent(x.lo, e.lo), OV::SplitExponent(x.hi, e.hi)};
  }
  static B Trunc(const B& x) { return {OV::Trunc(x.lo), OV::Trunc(x.hi)}; }
  static B CopySign(const B& magnitude, const B& sign) {
    return {OV::CopySign(magnitude.lo, sign.lo), OV::CopySign(magnitude.hi, sign.hi)};
  }
  static B Round(const B& x) { return {OV::Round(x.lo), OV::Round(x.hi)}; }
  static B FromBits(const U& bits) { return {OV::FromBits(bits.lo), OV::FromBits(bits.hi)}; }
  static unsigned Bits(const M& m) { return OV::Bits(m.lo) | (OV::Bits(m.hi) << V::size); }
};

}  // namespace piezotune
