#pragma once
// Exact sampled-data propagation of the plant over one zero-order-hold sample Ts.
//
// State: linear part q = [x, x', c_1..c_N] and the Bouc-Wen state h. With the applied
// voltage v held over [t_k, t_k+1), h jumps once at t_k (BoucWenJump, exact) and then
// stays constant, so the linear part is an LTI system with inputs w = [v, h]:
//   q' = Ac*q + Bc*w,   Ac, Bc from a*x'' + b*x' + x = dp*v - h + sum c_i,
//                                   tau_i*c_i' + c_i = k_i*v,
// propagated exactly by q_k+1 = Phi*q_k + Gamma*w with
//   [Phi Gamma; 0 I] = expm([Ac Bc; 0 0]*Ts).
// The exponential is taken of the balanced system (x' scaled by 1/sqrt(a), so the
// matrix norm is about Ts/sqrt(a) instead of Ts/a) by scaling and squaring with a
// degree-18 Taylor series, in the scalar type T so Ceres can differentiate it.
//
// Inter-sample behaviour of the input (Intersample). The simulator's DAC holds its output
// (kZoh, above). A recorded input that varies continuously between samples (a function
// generator, an analog amplifier chain, a scope recording) is described by a first-order
// hold (kFoh): v ramps linearly from v_k to v_k+1 over [t_k, t_k+1). Bouc-Wen is rate
// independent and a ramp is monotone, so h_k+1 = BoucWenJump(h_k, v_k+1 - v_k) is exact;
// the linear part sees h along the ramp, which the hold takes as linear from h_k to
// h_k+1 (its curvature is second order in k*|dv| per sample: 5e-5 relative for the
// paper's 9 V, 0.5 Hz sine at 1 kHz). With w = [v, h]
//   q_k+1 = Phi*q_k + Gamma*w_k + Gamma_ramp*(w_k+1 - w_k),
//   [Phi Gamma Gamma_ramp; 0 I I; 0 0 I] = expm([Ac Bc 0; 0 0 I/Ts; 0 0 0]*Ts),
// Gamma the hold's (the same matrix as above) and Gamma_ramp the response to a unit ramp.
// So x_k+1 depends on v_k+1: PlantResponse steps with the next sample's input.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "piezotune/error.hpp"
#include "piezotune/model/bouc_wen.hpp"
#include "piezotune/model/plant_parameters.hpp"
#include "piezotune/model/scalar.hpp"

namespace piezotune {

inline constexpr int kMaxLinearStates = 2 + kMaxCreepElements;

// The plant's coefficients in scalar type T (double or ceres::Jet).
template <typename T>
struct PlantCoefficients {
  T a, b, dp, A, B, C;
  int num_creep = 0;
  std::array<T, kMaxCreepElements> tau{}, k{};

  static PlantCoefficients FromParameters(const PlantParameters& p) {
    PlantCoefficients c;
    c.a = T(p.a);
    c.b = T(p.b);
    c.dp = T(p.dp);
    c.A = T(p.A);
    c.B = T(p.B);
    c.C = T(p.C);
    c.num_creep = p.num_creep();
    if (c.num_creep > kMaxCreepElements) {
      throw InputError("PlantParameters::creep has more than " + std::to_string(kMaxCreepElements) +
                       " elements");
    }
    for (int i = 0; i < c.num_creep; ++i) {
      c.tau[i] = T(p.creep[i].tau);
      c.k[i] = T(p.creep[i].k);
    }
    return c;
  }
};

template <typename T>
struct PlantState {
  std::array<T, kMaxLinearStates> q{};  // [x (m), x' (m/s), c_1..c_N (m)]
  T h = T(0.0);                         // Bouc-Wen state [m]
  T v_prev = T(0.0);                    // voltage applied over the previous sample [V]
};

// One sample's propagation: h jumps (BoucWenJump), then q_k+1 = Phi*q_k + gamma_v*v +
// gamma_h*h. DiscretePlant computes it; the lane path
// (include/piezotune/internal/sim/lanes_kernel.hpp) gathers W plants' into one PlantUpdate of SIMD
// batches and runs this same Step.
template <typename T>
struct PlantUpdate {
  // Plain arrays: the lane kernels read the double coefficients of W plants without
  // calling any inline function (include/piezotune/internal/sim/lanes_group.hpp says why).
  int n = 2;  // linear states: x, x', creep
  T phi[kMaxLinearStates * kMaxLinearStates] = {};
  T gamma_v[kMaxLinearStates] = {}, gamma_h[kMaxLinearStates] = {};
  BoucWenBranches<T> hysteresis{};  // of A, B, C

  // Advances the state by one sample with the applied (already saturated) voltage v.
  // kStates > 0 says n == kStates at compile time (the lane kernels' instance for plants
  // without creep, whose state then stays in registers); 0: n as it is.
  template <int kStates = 0>
  void Step(PlantState<T>& s, const T& v) const {
    const int states = kStates > 0 ? kStates : n;
    s.h = BoucWenJump(s.h, v - s.v_prev, hysteresis);
    // The n states only (those past n stay 0): no zeroing or copying of the other slots,
    // which on a batch of lanes cost 8 % of the loop.
    T next[kMaxLinearStates];
    for (int i = 0; i < states; ++i) {
      T sum = gamma_v[i] * v + gamma_h[i] * s.h;
      for (int j = 0; j < states; ++j) sum += phi[i * kMaxLinearStates + j] * s.q[j];
      next[i] = sum;
    }
    for (int i = 0; i < states; ++i) s.q[i] = next[i];
    s.v_prev = v;
  }
};

namespace internal {

// Dense square matrix of runtime size n <= N, value semantics, no heap.
template <typename T, int N>
struct SmallMatrix {
  int n = 0;
  std::array<T, N * N> m{};
  T& operator()(int i, int j) { return m[i * N + j]; }
  const T& operator()(int i, int j) const { return m[i * N + j]; }
};

template <typename T, int N>
SmallMatrix<T, N> Multiply(const SmallMatrix<T, N>& x, const SmallMatrix<T, N>& y) {
  SmallMatrix<T, N> r;
  r.n = x.n;
  for (int i = 0; i < x.n; ++i)
    for (int j = 0; j < x.n; ++j) {
      T sum = T(0.0);
      for (int l = 0; l < x.n; ++l) sum += x(i, l) * y(l, j);
      r(i, j) = sum;
    }
  return r;
}

// expm(M) by scaling and squaring with a Taylor series of degree 18 on ||M/2^s|| <= 1/2.
template <typename T, int N>
SmallMatrix<T, N> Expm(SmallMatrix<T, N> x) {
  double norm = 0.0;  // infinity norm of the value part
  for (int i = 0; i < x.n; ++i) {
    double row = 0.0;
    for (int j = 0; j < x.n; ++j) row += std::abs(ScalarValue(x(i, j)));
    norm = std::max(norm, row);
  }
  if (!std::isfinite(norm)) {
    // A non-finite generator (an optimiser's trial point far outside the model's range):
    // the propagation is undefined, so every entry is NaN, which callers treat as
    // diverged (simulator) or a failed residual evaluation (Ceres rejects the step).
    for (auto& e : x.m) e = T(std::numeric_limits<double>::quiet_NaN());
    return x;
  }
  int squarings = 0;
  if (norm > 0.5) squarings = static_cast<int>(std::ceil(std::log2(norm / 0.5)));
  // The n x n block only: the entries past it are 0 and stay 0.
  const double scale = std::ldexp(1.0, -squarings);
  for (int i = 0; i < x.n; ++i)
    for (int j = 0; j < x.n; ++j) x(i, j) *= T(scale);
  constexpr int kTaylorDegree = 18;
  SmallMatrix<T, N> result, term;
  result.n = term.n = x.n;
  for (int i = 0; i < x.n; ++i) result(i, i) = term(i, i) = T(1.0);
  for (int degree = 1; degree <= kTaylorDegree; ++degree) {
    term = Multiply(term, x);
    for (int i = 0; i < x.n; ++i)
      for (int j = 0; j < x.n; ++j) {
        term(i, j) *= T(1.0 / degree);
        result(i, j) += term(i, j);
      }
  }
  for (int s = 0; s < squarings; ++s) result = Multiply(result, result);
  return result;
}

}  // namespace internal

// The plant discretised exactly for one sample time. Const after construction: the
// state lives in PlantState, so one DiscretePlant serves any number of runs.
template <typename T>
class DiscretePlant {
 public:
  DiscretePlant(const PlantCoefficients<T>& c, double sample_time,
                Intersample intersample = Intersample::kZoh)
      : coefficients_(c), intersample_(intersample) {
    using std::sqrt;
    const int n_ = 2 + c.num_creep;
    update_.n = n_;
    update_.hysteresis = MakeBoucWenBranches(c.A, c.B, c.C);
    const bool ramp = intersample == Intersample::kFoh;
    // Augmented with the inputs v and h, and for the first-order hold their rates.
    const int m = n_ + (ramp ? 4 : 2);
    // Balanced coordinates: qb = D^-1 q with D = diag(1, w, 1, ...), w = 1/sqrt(a).
    const T w = T(1.0) / sqrt(c.a);
    internal::SmallMatrix<T, kMaxLinearStates + 4> aug;
    aug.n = m;
    aug(0, 1) = w;             // x' = w*x'_b
    aug(1, 0) = -w;            // x'_b' = (1/(a w)) (-x - b w x'_b + dp v - h + sum c)
    aug(1, 1) = -c.b * w * w;  //       with 1/(a w) = w
    aug(1, n_) = c.dp * w;     // v
    aug(1, n_ + 1) = -w;       // h
    for (int i = 0; i < c.num_creep; ++i) {
      aug(1, 2 + i) = w;
      aug(2 + i, 2 + i) = T(-1.0) / c.tau[i];
      aug(2 + i, n_) = c.k[i] / c.tau[i];
    }
    for (auto& e : aug.m) e *= T(sample_time);
    if (ramp) aug(n_, n_ + 2) = aug(n_ + 1, n_ + 3) = T(1.0);  // (I/Ts)*Ts
    const auto e = internal::Expm(aug);
    // Undo the balancing: Phi = D*Phib*D^-1, Gamma = D*Gammab.
    auto scale = [&](int i) { return i == 1 ? w : T(1.0); };
    for (int i = 0; i < n_; ++i) {
      for (int j = 0; j < n_; ++j)
        update_.phi[i * kMaxLinearStates + j] = scale(i) * e(i, j) / scale(j);
      update_.gamma_v[i] = scale(i) * e(i, n_);
      update_.gamma_h[i] = scale(i) * e(i, n_ + 1);
      if (ramp) {
        ramp_v_[i] = scale(i) * e(i, n_ + 2);
        ramp_h_[i] = scale(i) * e(i, n_ + 3);
      }
    }
  }

  int num_linear_states() const { return update_.n; }
  const PlantCoefficients<T>& coefficients() const { return coefficients_; }
  // The propagation q_k+1 = Phi*q_k + gamma_v*v + gamma_h*h with the Bouc-Wen jump.
  // The hold's propagation (kZoh); with kFoh also gamma_v, gamma_h of w_k.
  const PlantUpdate<T>& update() const { return update_; }
  Intersample intersample() const { return intersample_; }
  // Gamma_ramp (kFoh; zero for kZoh): the response at t_k+1 to a unit ramp of v or h.
  const std::array<T, kMaxLinearStates>& ramp_v() const { return ramp_v_; }
  const std::array<T, kMaxLinearStates>& ramp_h() const { return ramp_h_; }

  // Advances the state by one sample. kZoh: v is the (already saturated) voltage held
  // over the sample. kFoh: v is the voltage at the end of the sample, reached by a ramp
  // from s.v_prev.
  void Step(PlantState<T>& s, const T& v) const {
    if (intersample_ == Intersample::kZoh) {
      update_.Step(s, v);
      return;
    }
    const T h_start = s.h;
    s.h = BoucWenJump(s.h, v - s.v_prev, update_.hysteresis);
    const T dv = v - s.v_prev, dh = s.h - h_start;
    std::array<T, kMaxLinearStates> next{};
    for (int i = 0; i < update_.n; ++i) {
      T sum = update_.gamma_v[i] * s.v_prev + update_.gamma_h[i] * h_start + ramp_v_[i] * dv +
              ramp_h_[i] * dh;
      for (int j = 0; j < update_.n; ++j) sum += update_.phi[i * kMaxLinearStates + j] * s.q[j];
      next[i] = sum;
    }
    s.q = next;
    s.v_prev = v;
  }

 private:
  PlantCoefficients<T> coefficients_;
  Intersample intersample_ = Intersample::kZoh;
  PlantUpdate<T> update_;
  std::array<T, kMaxLinearStates> ramp_v_{}, ramp_h_{};
};

// Open-loop plant response to an input sequence: y[k] = x at t_k for the voltages v[0..k-1]
// held before it (kZoh), or for the ramps through v[0..k] (kFoh); v is saturated by the
// caller. The plant-only driver used where no controller is in the loop (identification
// residuals on Jets); the closed loop and everything with sensors runs in SimulateScenario.
template <typename T, typename InputRange, typename OutputIterator>
void PlantResponse(const DiscretePlant<T>& plant, PlantState<T> state, const InputRange& v,
                   OutputIterator deflection) {
  const std::size_t count = std::size(v);
  const std::size_t lead = plant.intersample() == Intersample::kFoh ? 1 : 0;
  for (std::size_t k = 0; k < count; ++k) {
    *deflection++ = state.q[0];
    plant.Step(state, T(v[std::min(k + lead, count - 1)]));
  }
}

}  // namespace piezotune
