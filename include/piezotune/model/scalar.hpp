#pragma once
// Scalar helpers shared by every templated model equation, so the same code runs on
// double in the simulator and on ceres::Jet in the identification without the core
// depending on Ceres.

#include <type_traits>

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

}  // namespace piezotune
