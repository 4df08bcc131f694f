// The portable elementary functions (piezotune/model/portable_math.hpp): their error in
// ulps against glibc's long double functions (64-bit significands, so the reference is
// 2^-11 ulp of a double from the true value) over 10^6 arguments each, spread over the
// ranges the loop uses, and the special values.
#include "piezotune/model/portable_math.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include "piezotune/model/scalar.hpp"
#include "piezotune/sim/random.hpp"

namespace piezotune {
namespace {

using O = Ops<double>;
constexpr int kArguments = 1000000;
constexpr double kInf = std::numeric_limits<double>::infinity();

// The error of `ours` in units of the last place of the double nearest the reference.
double Ulps(double ours, long double reference) {
  if (static_cast<long double>(ours) == reference) return 0.0;
  const double nearest = static_cast<double>(reference);
  const double ulp = std::nextafter(std::abs(nearest), kInf) - std::abs(nearest);
  return static_cast<double>(std::abs(static_cast<long double>(ours) - reference) / ulp);
}

template <typename Draw, typename Ours, typename Reference>
double MaxUlps(const std::string& name, Draw draw, Ours ours, Reference reference) {
  std::mt19937_64 random(17);
  double worst = 0.0, at = 0.0;
  for (int i = 0; i < kArguments; ++i) {
    const double x = draw(random);
    const double d = Ulps(ours(x), reference(static_cast<long double>(x)));
    if (d > worst) worst = d, at = x;
  }
  std::cout << name << ": max " << worst << " ulp (at " << at << ")\n";
  return worst;
}

// |x| log-uniform in [10^lo, 10^hi], either sign when `signed_`.
auto LogUniform(double lo, double hi, bool signed_) {
  return [=](std::mt19937_64& r) {
    const double x = std::pow(10.0, std::uniform_real_distribution<double>(lo, hi)(r));
    return signed_ && (r() & 1U) ? -x : x;
  };
}

// The bounds are the functions' specification (portable_math.hpp), measured with margin:
// exp 1.47, log 0.95, log1p 2.32, tanh 3.09 ulp; sin/cos 0.77 ulp of 1. (Horner's scheme
// for exp's series gave exp 1.10 and tanh 2.87; Estrin's trades that for latency.)
TEST(PortableMathTest, ExpIsWithinTwoUlps) {
  auto ours = [](double x) { return math::Exp<double, O>(x); };
  auto theirs = [](long double x) { return std::exp(x); };
  EXPECT_LE(
      MaxUlps("exp, |x| in [1e-12, 700]", LogUniform(-12, std::log10(700.0), true), ours, theirs),
      2.0);
  EXPECT_LE(
      MaxUlps(
          "exp, x in [-1, 1]",
          [](auto& r) { return std::uniform_real_distribution<double>(-1, 1)(r); }, ours, theirs),
      2.0);
  EXPECT_EQ(ours(0.0), 1.0);
  EXPECT_EQ(ours(-kInf), 0.0);
  EXPECT_EQ(ours(kInf), kInf);
  EXPECT_EQ(ours(710.0), kInf);
  EXPECT_EQ(ours(-746.0), 0.0);
  EXPECT_TRUE(std::isnan(ours(std::nan(""))));
  // Where the result is subnormal, within a few of its (coarse) steps.
  EXPECT_NEAR(ours(-740.0), std::exp(-740.0), 4 * std::numeric_limits<double>::denorm_min());
  EXPECT_LE(Ulps(ours(709.7), std::exp(static_cast<long double>(709.7))), 2.0);
}

// Exp's shortcut below |x| = 0.34 is its general path's result, bit for bit.
TEST(PortableMathTest, ExpShortcutGivesTheGeneralPathsBits) {
  std::mt19937_64 random(23);
  std::uniform_real_distribution<double> wide(-0.34, 0.34);
  for (int i = 0; i < kArguments; ++i) {
    const double x = i % 2 ? wide(random) : LogUniform(-300, std::log10(0.34), true)(random);
    if (!(std::abs(x) < 0.34)) continue;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(math::Exp<double, O>(x)),
              std::bit_cast<std::uint64_t>(math::detail::ExpReduced<double, O>(x)))
        << "x = " << x;
  }
  for (const double x :
       {0.0, -0.0, std::nextafter(0.34, 0.0), -std::nextafter(0.34, 0.0), 4.9e-324})
    EXPECT_EQ(std::bit_cast<std::uint64_t>(math::Exp<double, O>(x)),
              std::bit_cast<std::uint64_t>(math::detail::ExpReduced<double, O>(x)));
}

// math::Round (the lanes' rounding) is std::round, bit for bit, on a scalar whose
// truncation is std::trunc.
TEST(PortableMathTest, RoundFromATruncationIsStdRound) {
  struct TruncOps : Ops<double> {
    static double Trunc(double x) { return std::trunc(x); }
    static double CopySign(double m, double s) { return std::copysign(m, s); }
  };
  auto same = [](double x) {
    return std::bit_cast<std::uint64_t>(math::Round<double, TruncOps>(x)) ==
           std::bit_cast<std::uint64_t>(std::round(x));
  };
  std::mt19937_64 random(29);
  for (int i = 0; i < kArguments; ++i) {
    const double x = LogUniform(-3, 17, true)(random);  // past 2^53
    const double half = std::floor(x) + 0.5;            // a halfway case and its neighbours
    for (const double v : {x, half, std::nextafter(half, 0.0), std::nextafter(half, kInf), -half})
      ASSERT_TRUE(same(v)) << "x = " << v;
  }
  for (const double v : {0.0, -0.0, 0.5, -0.5, 0x1.fffffffffffffp-2, -0x1.fffffffffffffp-2, 1.5,
                         2.5, -2.5, 0x1p51 + 0.5, 0x1p52 - 0.5, 0x1p52 + 1.0, 0x1p53 + 2.0, kInf,
                         -kInf, std::numeric_limits<double>::max(), 4.9e-324, -0.3})
    EXPECT_TRUE(same(v)) << "x = " << v;
  EXPECT_TRUE(std::isnan(math::Round<double, TruncOps>(std::nan(""))));
}

TEST(PortableMathTest, LogIsWithinOneUlp) {
  auto ours = [](double x) { return math::Log<double, O>(x); };
  auto theirs = [](long double x) { return std::log(x); };
  EXPECT_LE(MaxUlps("log, x in [1e-300, 1e300]", LogUniform(-300, 300, false), ours, theirs), 1.0);
  EXPECT_LE(
      MaxUlps(
          "log, x in [0.5, 2]",
          [](auto& r) { return std::uniform_real_distribution<double>(0.5, 2)(r); }, ours, theirs),
      1.0);
  // Box-Muller's u1 = 1 - k 2^-53.
  EXPECT_LE(
      MaxUlps(
          "log, x = 1 - k 2^-53",
          [](auto& r) { return 1.0 - static_cast<double>(r() >> 11) * 0x1.0p-53; }, ours, theirs),
      1.0);
  EXPECT_EQ(ours(1.0), 0.0);
  EXPECT_FALSE(std::signbit(ours(1.0)));
  EXPECT_EQ(ours(0.0), -kInf);
  EXPECT_EQ(ours(kInf), kInf);
  EXPECT_TRUE(std::isnan(ours(-1.0)));
  EXPECT_TRUE(std::isnan(ours(std::nan(""))));
  EXPECT_LE(Ulps(ours(4.9e-324), std::log(static_cast<long double>(4.9e-324))), 1.0);  // subnormal
  EXPECT_LE(Ulps(ours(3e-310), std::log(static_cast<long double>(3e-310))), 1.0);
}

TEST(PortableMathTest, Log1pIsWithinThreeUlps) {
  auto ours = [](double x) { return math::Log1p<double, O>(x); };
  auto theirs = [](long double x) { return std::log1p(x); };
  EXPECT_LE(
      MaxUlps(
          "log1p, x in [-1, 1]",
          [](auto& r) { return std::uniform_real_distribution<double>(-1, 1)(r); }, ours, theirs),
      3.0);
  EXPECT_LE(MaxUlps("log1p, |x| in [1e-20, 1]", LogUniform(-20, 0, true), ours, theirs), 3.0);
  EXPECT_LE(MaxUlps("log1p, x in [1, 1e300]", LogUniform(0, 300, false), ours, theirs), 3.0);
  EXPECT_EQ(ours(0.0), 0.0);
  EXPECT_EQ(ours(-1.0), -kInf);
  EXPECT_EQ(ours(kInf), kInf);
  EXPECT_TRUE(std::isnan(ours(-2.0)));
  EXPECT_EQ(ours(1e-300), 1e-300);
}

TEST(PortableMathTest, TanhIsWithinThreeAndAHalfUlps) {
  auto ours = [](double x) { return math::Tanh<double, O>(x); };
  auto theirs = [](long double x) { return std::tanh(x); };
  EXPECT_LE(
      MaxUlps(
          "tanh, x in [-3, 3]",
          [](auto& r) { return std::uniform_real_distribution<double>(-3, 3)(r); }, ours, theirs),
      3.5);
  EXPECT_LE(
      MaxUlps("tanh, |x| in [1e-300, 30]", LogUniform(-300, std::log10(30.0), true), ours, theirs),
      3.5);
  // The series below 2^-10 (the controller's argument, a tracking error in metres), and
  // both sides of where it takes over.
  EXPECT_LE(MaxUlps("tanh, |x| in [1e-12, 2^-10]", LogUniform(-12, std::log10(0x1p-10), true), ours,
                    theirs),
            1.0);
  EXPECT_LE(MaxUlps("tanh, |x| in [2^-12, 2^-8]",
                    LogUniform(std::log10(0x1p-12), std::log10(0x1p-8), true), ours, theirs),
            3.5);
  EXPECT_EQ(ours(0.0), 0.0);
  EXPECT_FALSE(std::signbit(ours(0.0)));
  EXPECT_TRUE(std::signbit(ours(-0.0)));
  EXPECT_EQ(ours(kInf), 1.0);
  EXPECT_EQ(ours(-kInf), -1.0);
  EXPECT_EQ(ours(25.0), 1.0);
  EXPECT_TRUE(std::isnan(ours(std::nan(""))));
}

TEST(PortableMathTest, SinCosOfTurnsAreWithinOneUlpOfOne) {
  // sin and cos of 2 pi u are O(1) functions: their error in ulps of 1 (2^-52).
  std::mt19937_64 random(5);
  const long double two_pi = 2.0L * std::numbers::pi_v<long double>;
  double worst_sin = 0.0, worst_cos = 0.0;
  for (int i = 0; i < kArguments; ++i) {
    const double u = static_cast<double>(random() >> 11) * 0x1.0p-53;
    double s, c;
    math::SinCosTurns<double, O>(u, s, c);
    const long double angle = two_pi * static_cast<long double>(u);
    worst_sin =
        std::max(worst_sin, static_cast<double>(std::abs(s - std::sin(angle)) / 0x1.0p-52L));
    worst_cos =
        std::max(worst_cos, static_cast<double>(std::abs(c - std::cos(angle)) / 0x1.0p-52L));
  }
  std::cout << "sin, cos of 2 pi u: max " << worst_sin << ", " << worst_cos << " ulp of 1\n";
  EXPECT_LE(worst_sin, 1.0);
  EXPECT_LE(worst_cos, 1.0);
  for (double u : {0.0, 0.25, 0.5, 0.75}) {
    double s, c;
    math::SinCosTurns<double, O>(u, s, c);
    EXPECT_EQ(std::abs(s) + std::abs(c), 1.0) << u;  // exact at the quadrant points
  }
}

TEST(PortableMathTest, BoxMullerNormalsHaveTheMomentsOfAStandardNormal) {
  Random random(3);
  constexpr int n = 2000000;
  double sum = 0.0, sum2 = 0.0, sum4 = 0.0;
  int beyond3 = 0;
  for (int i = 0; i < n; ++i) {
    const double z = random.Normal();
    sum += z, sum2 += z * z, sum4 += z * z * z * z;
    beyond3 += std::abs(z) > 3.0;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(var, 1.0, 5.0 * std::sqrt(2.0 / n));
  EXPECT_NEAR(sum4 / n, 3.0, 5.0 * std::sqrt(96.0 / n));
  EXPECT_NEAR(beyond3 / static_cast<double>(n), 0.0026998, 5.0 * std::sqrt(0.0027 / n));
}

}  // namespace
}  // namespace piezotune
