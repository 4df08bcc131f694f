#pragma once
// The elementary functions of the closed loop (exp and log1p in the Bouc-Wen jump, tanh
// in the controller, log, sin and cos in the sensor's Box-Muller noise), written once over
// the equations' vocabulary Ops<T> (piezotune/model/scalar.hpp): +, -, *, /, Select and
// two exact bit operations (Pow2, SplitExponent). So the scalar loop on double
// and the lane path on SIMD batches (include/piezotune/internal/sim/lanes_kernel.hpp) run the same
// operations in the same order and agree bit for bit, and the lanes need no call out per lane.
//
// Why not a library: SLEEF and xsimd's own exp/log/tanh are accurate to about 1 ulp but
// use FMA where the instruction set has it, so their results differ between an AVX2, an
// AVX-512 and a scalar build; the simulator's outputs must not depend on the lane width
// or the machine (docs/reliability.md, "Determinism"). These are plain series with correctly
// rounded Taylor coefficients after an exact range reduction, every operation an IEEE one; with
// -ffp-contract=off (src/CMakeLists.txt) nothing is fused. Accuracy against glibc's long
// double functions over 10^6 arguments each (tests/model/portable_math_test.cpp): exp
// 1.47, log 0.95, log1p 2.32, tanh 3.09 ulp, sin and cos 0.77 ulp of 1; specified there as
// 2, 1, 3, 3.5 and 1.
//
// Ops<T> must give, beside the arithmetic:
//   Select(mask, a, b), All(mask) (every lane; for a scalar the condition), Abs, Sqrt,
//   Max, Clamp;
//   Pow2(k): 2^k for an integer-valued k in [-1022, 1023];
//   SplitExponent(x, e): m in [0.5, 1) with x = m * 2^e, for a positive normal x.

#include <limits>

namespace piezotune::math {

namespace detail {

inline constexpr double kLog2e = 1.4426950408889634074;  // 1/ln 2
// ln 2 split as in fdlibm: kLn2Hi has 32 significant bits, so k*kLn2Hi is exact for
// |k| < 2^21, and kLn2Hi + kLn2Lo is ln 2 to 2^-85.
inline constexpr double kLn2Hi = 6.93147180369123816490e-01;
inline constexpr double kLn2Lo = 1.90821492927058770002e-10;
inline constexpr double kSqrtHalf = 0.70710678118654752440;
inline constexpr double kTwoPi = 6.28318530717958647692;
inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// 1/n!, correctly rounded (n! is exact in double for n <= 22).
constexpr double InverseFactorial(int n) {
  double f = 1.0;
  for (int i = 2; i <= n; ++i) f *= i;
  return 1.0 / f;
}

// Coefficient tables, built at compile time: 1/n! and 1/(2j+1) of the atanh series. Plain
// arrays, indexed by the built-in subscript: a std::array's operator[] is an inline
// function that an unoptimised lane kernel would emit as weak code of its own
// (tests/sim/lane_symbols_test.sh).
template <int N>
struct Coefficients {
  double c[N];
};
inline constexpr Coefficients<19> kInverseFactorial = [] {
  Coefficients<19> t{};
  for (int n = 0; n < 19; ++n) t.c[n] = InverseFactorial(n);
  return t;
}();
inline constexpr Coefficients<19> kSinCos = [] {  // (-1)^floor(n/2) / n!: sin (n odd), cos (n even)
  Coefficients<19> t{};
  for (int n = 0; n < 19; ++n) t.c[n] = ((n / 2) % 2 ? -1.0 : 1.0) * InverseFactorial(n);
  return t;
}();
inline constexpr Coefficients<2> kTanhSeries = {{-1.0 / 3.0, 2.0 / 15.0}};  // of x^3, x^5
inline constexpr Coefficients<11> kAtanh = [] {
  Coefficients<11> t{};
  for (int j = 0; j < 11; ++j) t.c[j] = 1.0 / (2 * j + 1);
  return t;
}();

// expm1(r) = r (1/1! + r/2! + ... + r^12/13!) for |r| <= ln2/2 (truncation below 2^-56 of
// r), by Estrin's scheme: pairs in r, then in r^2, r^4, r^8, a dependency chain of 6
// steps instead of Horner's 13 (the loop's state waits on exp's latency), at 0.4 ulp
// more rounding. The C export writes the same
// expression (src/io/export_c.cpp).
template <typename T>
T Expm1Series(const T& r) {
  const double* c = kInverseFactorial.c;
  const T r2 = r * r, r4 = r2 * r2, r8 = r4 * r4;
  const T p0 = T(c[1]) + T(c[2]) * r, p1 = T(c[3]) + T(c[4]) * r, p2 = T(c[5]) + T(c[6]) * r;
  const T p3 = T(c[7]) + T(c[8]) * r, p4 = T(c[9]) + T(c[10]) * r, p5 = T(c[11]) + T(c[12]) * r;
  const T q0 = p0 + p1 * r2, q1 = p2 + p3 * r2, q2 = p4 + p5 * r2;
  const T s0 = q0 + q1 * r4, s1 = q2 + T(c[13]) * r4;
  return r * (s0 + s1 * r8);
}

// q = t/3 + t^2/5 + ... + t^10/21 (t = s^2 of ln's atanh series, t <= 0.0295), by
// Estrin's scheme as Expm1Series: a chain of 5 steps instead of Horner's 11. q enters ln
// as a correction of relative size t/3, so its rounding hardly shows in ln's.
template <typename T>
T AtanhSeries(const T& t) {
  const double* c = kAtanh.c;
  const T t2 = t * t, t4 = t2 * t2, t8 = t4 * t4;
  const T p0 = T(c[1]) + T(c[2]) * t, p1 = T(c[3]) + T(c[4]) * t, p2 = T(c[5]) + T(c[6]) * t;
  const T p3 = T(c[7]) + T(c[8]) * t, p4 = T(c[9]) + T(c[10]) * t;
  const T q0 = p0 + p1 * t2, q1 = p2 + p3 * t2;
  return t * ((q0 + q1 * t4) + p4 * t8);
}

// x rounded to the nearest integer (ties to even) for |x| < 2^51, NaN kept: adding
// 1.5*2^52 leaves no fraction bits (no libm call, and the same on every width).
template <typename T>
T Nearest(const T& x) {
  return (x + T(0x1.8p52)) - T(0x1.8p52);
}

// The exact reduction x = k ln 2 + r, |r| <= ln2/2 (plus rounding of x*log2e).
template <typename T, typename O>
T ReduceLn2(const T& x, T& k) {
  k = Nearest(x * T(kLog2e));
  return (x - k * T(kLn2Hi)) - k * T(kLn2Lo);
}

// expm1(y) for y in [-40, 40].
template <typename T, typename O>
T Expm1Bounded(const T& y) {
  T k;
  const T r = ReduceLn2<T, O>(y, k);
  const T p = Expm1Series(r);
  const T s = O::Pow2(k);
  return s * p + (s - T(1.0));
}

}  // namespace detail

namespace detail {

// e^x for every x, the general path of Exp.
template <typename T, typename O>
T ExpReduced(const T& x) {
  const T clamped = O::Clamp(x, T(-746.0), T(710.0));  // NaN stays NaN
  T k;
  const T r = ReduceLn2<T, O>(clamped, k);
  const T p = Expm1Series(r);
  // 2^k as two factors, each in the normal range, so that k of -1076..1024 (results
  // that underflow to subnormals or overflow to inf) round as a product does.
  const T k1 = Nearest(k * T(0.5));
  return ((T(1.0) + p) * O::Pow2(k1)) * O::Pow2(k - k1);
}

}  // namespace detail

// e^x for every x: 0 below -745.2, inf above 709.8, NaN for NaN.
template <typename T, typename O>
T Exp(const T& x) {
  // |x| < 0.34 < ln2/2 reduces to k = 0 and r = x exactly, and 2^0 = 1: ExpReduced returns
  // 1 + Expm1Series(x) there, so this shortcut (the Bouc-Wen jump's usual case) gives the
  // same bits with a shorter dependency chain (tested). For a batch it is taken only when
  // every lane is in range; the other lanes' results are the same either way.
  if (O::All(O::Abs(x) < T(0.34))) return T(1.0) + detail::Expm1Series(x);
  return detail::ExpReduced<T, O>(x);
}

// ln x: -inf at 0, NaN below 0 and for NaN, inf at inf; subnormals included.
template <typename T, typename O>
T Log(const T& x) {
  const auto subnormal = x < T(0x1p-1022);
  T e;
  T m = O::SplitExponent(O::Select(subnormal, x * T(0x1p54), x), e);
  e = O::Select(subnormal, e - T(54.0), e);
  const auto low = m < T(detail::kSqrtHalf);  // m in [sqrt(1/2), sqrt(2))
  m = O::Select(low, m + m, m);
  e = O::Select(low, e - T(1.0), e);
  // ln m = 2 atanh(s) = 2s + 2s q, q = s^2/3 + s^4/5 + ... + s^20/21, s = f/(2+f) with
  // f = m - 1 (exact), |s| <= 0.1716: the next term is below 2^-58 of the sum. As 2s = f - s f,
  // ln m = f - s (f - 2q) (fdlibm's form): f exact and the correction of order f^2/2.
  const T f = m - T(1.0);
  const T s = f / (m + T(1.0));
  const T t = s * s;
  const T q = detail::AtanhSeries(t);
  T y = e * T(detail::kLn2Hi) + (f - (s * (f - (q + q)) - e * T(detail::kLn2Lo)));
  y = O::Select(x == T(0.0), T(-detail::kInf), y);
  y = O::Select(x == T(detail::kInf), x, y);
  return O::Select(x < T(0.0) || x != x, T(detail::kNaN), y);
}

// ln(1 + x), accurate for small x (Goldberg: ln(u) * x / (u - 1) with u = 1 + x).
template <typename T, typename O>
T Log1p(const T& x) {
  const T u = T(1.0) + x;
  const T d = u - T(1.0);
  const T y = O::Select(d == T(0.0), x, Log<T, O>(u) * (x / d));
  return O::Select(u == T(detail::kInf), u, y);
}

// tanh x = -expm1(-2|x|) / (2 + expm1(-2|x|)), with the sign of x; +-0 and NaN as given.
// Below |x| = 2^-10 (the controller's tanh of a tracking error in metres, always) the
// series x - x^3/3 + 2x^5/15, whose next term is under 2^-64 of x: no exp, no division.
// For a batch the series alone is taken when every lane is small, else each lane's side.
template <typename T, typename O>
T Tanh(const T& x) {
  const T x2 = x * x;
  const T series =
      O::Select(x == T(0.0), x,  // -0 + 0 would give +0
                x + x * x2 * (T(detail::kTanhSeries.c[0]) + x2 * T(detail::kTanhSeries.c[1])));
  const auto small = O::Abs(x) < T(0x1p-10);
  if (O::All(small)) return series;
  const T e = detail::Expm1Bounded<T, O>(O::Max(T(-2.0) * O::Abs(x), T(-40.0)));  // tanh 20 = 1
  const T t = -e / (T(2.0) + e);
  return O::Select(small, series, O::Select(x < T(0.0), -t, O::Select(T(0.0) < x, t, x)));
}

// std::round(x) (halfway cases away from zero) from a truncation, O::Trunc, and
// O::CopySign: x + (1/2 - 2^-54) with x's sign rounds up to the next integer exactly when
// |x|'s fraction is 1/2 or more, for every x (tested against std::round); NaN, inf and
// |x| >= 2^52 pass through as they are. For the lanes, whose truncation is one instruction
// where std::round is a sequence.
template <typename T, typename O>
T Round(const T& x) {
  return O::Trunc(x + O::CopySign(T(0x1.fffffffffffffp-2), x));
}

// sin(2 pi u) and cos(2 pi u) for u in [0, 1] (Box-Muller's angle in turns): the quadrant
// comes off u exactly (u - j/4 is exact for u on a 2^-53 grid), then the series on |x| <= pi/4.
template <typename T, typename O>
void SinCosTurns(const T& u, T& sine, T& cosine) {
  const T j = detail::Nearest(u * T(4.0));
  const T x = (u - j * T(0.25)) * T(detail::kTwoPi);
  const T x2 = x * x;
  // sin x = x + x^3 (c3 + x^2 (c5 + ... + x^2 c17)), cos x = 1 + x^2 (c2 + ... + x^2 c18).
  T ps(detail::kSinCos.c[17]);
  for (int n = 15; n >= 3; n -= 2) ps = ps * x2 + T(detail::kSinCos.c[n]);
  const T s = x + x * x2 * ps;
  T pc(detail::kSinCos.c[18]);
  for (int n = 16; n >= 2; n -= 2) pc = pc * x2 + T(detail::kSinCos.c[n]);
  const T c = T(1.0) + x2 * pc;
  const auto q1 = j == T(1.0), q2 = j == T(2.0), q3 = j == T(3.0);
  sine = O::Select(q1, c, O::Select(q2, -s, O::Select(q3, -c, s)));
  cosine = O::Select(q1, -s, O::Select(q2, -c, O::Select(q3, s, c)));
}

}  // namespace piezotune::math
