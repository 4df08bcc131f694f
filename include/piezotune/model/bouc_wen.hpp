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
// Whether h reaches 0 within the jump is read off the end point of the whole jump on the
// starting branch (its sign), so the logarithm is taken only in the one sample of a
// reversal where h crosses 0, not in every sample until then.
// Templated on the scalar so Ceres differentiates the same code the simulator runs, and
// the lane path (include/piezotune/internal/sim/lanes_kernel.hpp) runs it on SIMD batches (Ops,
// scalar.hpp).

#include <cmath>

#include "piezotune/model/scalar.hpp"

namespace piezotune {

// The constants of the two branches: k = B + C and k_back = B - C, and the asymptotes
// A/k and A/k_back (h_inf = s*A/k = s*(A/k) exactly, for s = +-1), computed once for a
// plant rather than divided out in every jump.
template <typename T>
struct BoucWenBranches {
  T k, k_back, h_inf, h_inf_back;  // [1/V], [1/V], [m], [m]
};

template <typename T>
BoucWenBranches<T> MakeBoucWenBranches(const T& A, const T& B, const T& C) {
  return {B + C, B - C, A / (B + C), A / (B - C)};
}

// The zero crossing uses log1p(-h0/h_inf), exact for small h0/h_inf. The branch update
// keeps exp (glibc's expm1 costs 20 % of the closed-loop throughput); its absolute
// error is about eps*|h_inf|, 2e-15 m even at B - |C| = 1e-6 B (tested).
template <typename T>
T BoucWenJump(const T& h0, const T& dv, const BoucWenBranches<T>& branches) {
  using O = Ops<T>;
  using V = typename O::Value;  // double for double and Jet, the batch for a batch
  using OV = Ops<V>;
  const V dv_value = O::ValueOf(dv);
  const auto zero = dv_value == V(0.0);
  if (OV::All(zero)) return h0;
  const V s = OV::Select(dv_value > V(0.0), V(1.0), V(-1.0));
  const T w = s * dv;  // |dv|
  // Branch of h that the jump starts on; h = 0 counts as the branch the input drives into.
  const auto opposite = O::ValueOf(h0) * s < V(0.0);
  const T& k = branches.k;  // s*r = +1
  const T h_inf = s * branches.h_inf;
  if (!OV::Any((!zero) & opposite))
    return O::Select(zero, h0, h_inf + (h0 - h_inf) * O::Exp(-k * w));
  // h0 is on the branch opposite to the input direction: s*r = -1 until h reaches 0 at
  // progress w0, then s*r = +1. First the whole jump on each lane's starting branch.
  const T& k_back = branches.k_back;
  const T h_inf_back = s * branches.h_inf_back;
  const T e = O::Exp(O::Select(opposite, -k_back * w, -k * w));
  const T h = O::Select(opposite, h_inf_back + (h0 - h_inf_back) * e, h_inf + (h0 - h_inf) * e);
  // Where that end point has passed 0 (to the input's sign), h reached 0 at w0 and went on
  // from there on the other branch.
  const auto crossed = opposite & (O::ValueOf(h) * s > V(0.0)) & (!zero);
  if (!OV::Any(crossed)) return O::Select(zero, h0, h);
  const T w0 = O::Log1p(-h0 / h_inf_back, crossed) / k_back;  // evaluated where crossed
  const T e_after = O::Exp(-k * O::Max(w - w0, T(0.0)));      // w0 rounded past w: from 0
  return O::Select(zero, h0, O::Select(crossed, h_inf * (T(1.0) - e_after), h));
}

template <typename T>
T BoucWenJump(const T& h0, const T& dv, const T& A, const T& B, const T& C) {
  return BoucWenJump(h0, dv, MakeBoucWenBranches(A, B, C));
}

}  // namespace piezotune
