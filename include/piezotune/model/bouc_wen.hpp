#pragma once
// Exact Bouc-Wen (n = 1) update over a zero-order-hold input jump.
//
// Bouc-Wen is rate independent: over a monotone input change dv (s = sign dv)
//   dh/dv = A - B*s*h - C*|h|,
// which is linear in h on each side of h = 0. With w = |dv| the progress along the
// jump, on the branch sign(h) = r:
//   dh/dw = s*A - k*h,   k = B + s*r*C > 0 (B > |C|),   h_inf = s*A/k,
//   h(w) = h_inf + (h0 - h_inf)*exp(-k*w).
// When s and h0 have opposite signs h first reaches 0 at w0 = log(1 - h0/h_inf)/k and
// continues on the other branch. The result is exact: no step size is involved.
// Templated on the scalar so Ceres differentiates the same code the simulator runs.

#include <cmath>

#include "piezotune/model/scalar.hpp"

namespace piezotune {

// The zero crossing uses log1p(-h0/h_inf), exact for small h0/h_inf. The branch update
// keeps exp (glibc's expm1 costs 20 % of the closed-loop throughput); its absolute
// error is about eps*|h_inf|, 2e-15 m even at B - |C| = 1e-6 B (tested).
template <typename T>
T BoucWenJump(const T& h0, const T& dv, const T& A, const T& B, const T& C) {
  using std::exp;
  using std::log1p;
  const double dv_value = ScalarValue(dv);
  if (dv_value == 0.0) return h0;
  const double s = dv_value > 0.0 ? 1.0 : -1.0;
  const T w = s * dv;  // |dv|
  const double h0_value = ScalarValue(h0);
  // Branch of h that the jump starts on; h = 0 counts as the branch the input drives into.
  const bool opposite = h0_value * s < 0.0;
  if (!opposite) {
    const T k = B + C;  // s*r = +1
    const T h_inf = s * A / k;
    return h_inf + (h0 - h_inf) * exp(-k * w);
  }
  // h0 is on the branch opposite to the input direction: s*r = -1.
  const T k_back = B - C;
  const T h_inf_back = s * A / k_back;
  const T w0 = log1p(-h0 / h_inf_back) / k_back;  // progress at which h reaches 0
  if (ScalarValue(w) <= ScalarValue(w0)) {
    return h_inf_back + (h0 - h_inf_back) * exp(-k_back * w);
  }
  const T k = B + C;
  const T h_inf = s * A / k;
  return h_inf * (T(1.0) - exp(-k * (w - w0)));
}

}  // namespace piezotune
