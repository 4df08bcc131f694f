#pragma once
// Scalar helpers shared by every templated model equation, so the same code runs on
// double in the simulator, on ceres::Jet in the identification and on SIMD batches in
// the lane path (include/piezotune/internal/sim/lanes_kernel.hpp) without the core depending on
// Ceres or xsimd.

#include <bit>
#include <cmath>
#include <cstdint>
#include <type_traits>

#include "piezotune/model/portable_math.hpp"

namespace piezotune {

// The value part of a scalar: the number itself for arithmetic types, the `.a` member
// for dual numbers such as ceres::Jet. Used only for branch decisions (signs, norms),
// never in place of the scalar in a computation.
template <typename T>
double ScalarValue(const T& x) {
  if constexpr (std::is_arithmetic_v<T>) {
    return static_cast<double>(x);
  } else {
    return ScalarValue(x.a);
  }
}

// The branch-free vocabulary of the equations that both the scalar loop and the lane
// path run (Bouc-Wen, plant, observer, controller, sensor, metrics). A condition is
// whatever `a < b` returns: a bool for double and ceres::Jet, a per-lane mask for a SIMD
// batch, for which include/piezotune/internal/sim/lanes_kernel.hpp specialises Ops. Select picks a
// value per lane; Any says whether some lane needs a costly side at all (for scalars: the branch).
// Clamp and Max are std::clamp and std::max, written so that NaN propagates the same way
// on every width. Ops<T>::Value is the type decisions are taken on: double for double and
// Jet (so a sign multiplies a Jet as a plain number), the batch itself for a batch.
template <typename T, typename Enable = void>
struct Ops {
  // What branch decisions are taken on: the value part (double) of a double or a Jet.
  using Value = double;
  static double ValueOf(const T& x) { return ScalarValue(x); }
  template <typename M>
  static T Select(const M& condition, const T& a, const T& b) {
    return condition ? a : b;
  }
  template <typename M>
  static bool Any(const M& condition) {
    return static_cast<bool>(condition);
  }
  template <typename M>
  static bool All(const M& condition) {
    return static_cast<bool>(condition);
  }
  static T Abs(const T& x) {
    using std::abs;
    return abs(x);
  }
  static T Sqrt(const T& x) {
    using std::sqrt;
    return sqrt(x);
  }
  // exp, log1p and tanh: on double the portable ones (piezotune/model/portable_math.hpp)
  // that the lane path runs too, so both agree bit for bit; on a Jet the standard ones.
  static T Exp(const T& x) {
    if constexpr (std::is_same_v<T, double>)
      return math::Exp<T, Ops>(x);
    else {
      using std::exp;
      return exp(x);
    }
  }
  static T Log1p(const T& x) {
    if constexpr (std::is_same_v<T, double>)
      return math::Log1p<T, Ops>(x);
    else {
      using std::log1p;
      return log1p(x);
    }
  }
  // log1p where `where` holds (a batch leaves the other lanes 0; a scalar is only asked
  // where it holds).
  template <typename M>
  static T Log1p(const T& x, const M&) {
    return Log1p(x);
  }
  static T Tanh(const T& x) {
    if constexpr (std::is_same_v<T, double>)
      return math::Tanh<T, Ops>(x);
    else {
      using std::tanh;
      return tanh(x);
    }
  }
  // The portable functions' bit operations, on double only (portable_math.hpp): 2^k for an
  // integer-valued k in [-1022, 1023] (k + 2^52 + 1023 holds k + 1023 in its low bits), and
  // x = m * 2^e with m in [0.5, 1) for a positive normal x.
  static double Pow2(double k) {
    return std::bit_cast<double>(std::bit_cast<std::uint64_t>(k + (0x1p52 + 1023.0)) << 52);
  }
  static double SplitExponent(double x, double& e) {
    const std::uint64_t bits = std::bit_cast<std::uint64_t>(x);
    e = std::bit_cast<double>((bits >> 52) | 0x4330000000000000ULL) - (0x1p52 + 1022.0);
    return std::bit_cast<double>((bits & 0x000FFFFFFFFFFFFFULL) | 0x3FE0000000000000ULL);
  }
  static T Round(const T& x) {
    using std::round;
    return round(x);
  }
  // std::min(a, b) = b < a ? b : a; std::max(a, b) = a < b ? b : a; std::clamp(v, lo, hi) = v < lo
  // ? lo : hi < v ? hi : v.
  static T Min(const T& a, const T& b) { return b < a ? b : a; }
  static T Max(const T& a, const T& b) { return a < b ? b : a; }
  static T Clamp(const T& v, const T& lo, const T& hi) { return v < lo ? lo : hi < v ? hi : v; }
};

}  // namespace piezotune
