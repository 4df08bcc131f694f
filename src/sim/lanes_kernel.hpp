#pragma once
// Internal: the lockstep kernel of the lane path (include/piezotune/sim/lanes.hpp),
// templated on the xsimd architecture and compiled once per instruction set
// (lanes_sse2.cpp, lanes_avx2.cpp -mavx2, lanes_avx512.cpp -mavx512f). Each line mirrors
// the scalar SimulateScenario (src/sim/simulator.cpp), DiscretePlant::Step, BoucWenJump,
// SuperTwistingObserver::Step, BoundedBackstepping, Sensor::Measure and
// MetricsAccumulator::Add operation for operation: branches are masks (both sides
// computed, the scalar's side selected), transcendental functions are the same glibc
// calls per lane, so each lane's result is bit-identical to the scalar run. Built with
// -ffp-contract=off: no FMA contraction. tests/sim/lanes_test.cpp checks every variant.

#include <xsimd/xsimd.hpp>

#include <cmath>
#include <cstdint>

#include "sim/lanes_group.hpp"

namespace piezotune::internal {

template <class Arch>
struct LaneKernel {
  using B = xsimd::batch<double, Arch>;
  using M = xsimd::batch_bool<double, Arch>;
  static constexpr int W = static_cast<int>(B::size);
  static constexpr int kNoiseBlock = 256;  // samples of noise drawn ahead per lane

  struct alignas(64) Lanes {
    double v[W];
  };

  template <class F>
  static B Make(F f) {
    Lanes a;
    for (int l = 0; l < W; ++l) a.v[l] = f(l);
    return B::load_aligned(a.v);
  }
  template <class F>
  static B PerLane(const B& x, F f) {
    Lanes a;
    x.store_aligned(a.v);
    for (int l = 0; l < W; ++l) a.v[l] = f(a.v[l]);
    return B::load_aligned(a.v);
  }
  static double Lane(const B& x, int l) {
    Lanes a;
    x.store_aligned(a.v);
    return a.v[l];
  }
  static unsigned Bits(const M& m) {
    if constexpr (W == 8) return static_cast<unsigned>(m.data);  // AVX-512: a k-mask
    else if constexpr (W == 4) return static_cast<unsigned>(_mm256_movemask_pd(m.data));
    else return static_cast<unsigned>(_mm_movemask_pd(m.data));
  }
  static B Sel(const M& m, const B& a, const B& b) { return xsimd::select(m, a, b); }
  // std::max(a, b) = a < b ? b : a; std::clamp(v, lo, hi) = v < lo ? lo : hi < v ? hi : v.
  static B Max(const B& a, const B& b) { return Sel(a < b, b, a); }
  static B Clamp(const B& v, const B& lo, const B& hi) { return Sel(v < lo, lo, Sel(hi < v, hi, v)); }
  static B Abs(const B& x) { return xsimd::abs(x); }

  // Per-lane plant (or model) in structure-of-arrays form.
  struct Plant {
    int n = 2;
    B phi[kLaneMaxStates][kLaneMaxStates], gv[kLaneMaxStates], gh[kLaneMaxStates];
    B A, Bc, C, k_same, k_back;  // Bouc-Wen; k_same = B + C, k_back = B - C
  };
  struct PlantLanes {
    B q[kLaneMaxStates], h, v_prev;
  };

  static void Load(Plant& p, const LanePlant& in) {
    p.n = in.n;
    for (int i = 0; i < p.n; ++i) {
      for (int j = 0; j < p.n; ++j) p.phi[i][j] = B::load_unaligned(in.phi[i][j]);
      p.gv[i] = B::load_unaligned(in.gv[i]);
      p.gh[i] = B::load_unaligned(in.gh[i]);
    }
    p.A = B::load_unaligned(in.A);
    p.Bc = B::load_unaligned(in.B);
    p.C = B::load_unaligned(in.C);
    p.k_same = p.Bc + p.C;
    p.k_back = p.Bc - p.C;
  }

  // BoucWenJump (include/piezotune/model/bouc_wen.hpp) on every lane.
  static B BoucWen(const B& h0, const B& dv, const Plant& p) {
    const M zero = dv == B(0.0);
    const B s = Sel(dv > B(0.0), B(1.0), B(-1.0));
    const B w = s * dv;
    const M opposite = (h0 * s) < B(0.0);
    const B h_inf = s * p.A / p.k_same;
    const B h_inf_back = s * p.A / p.k_back;
    B w0(0.0);
    const unsigned opposite_bits = Bits(opposite & !zero);
    if (opposite_bits) {
      Lanes arg;
      ((-h0) / h_inf_back).store_aligned(arg.v);
      for (int l = 0; l < W; ++l) arg.v[l] = (opposite_bits >> l) & 1U ? std::log1p(arg.v[l]) : 0.0;
      w0 = B::load_aligned(arg.v) / p.k_back;
    }
    const M before = w <= w0;
    const B exponent = Sel(opposite, Sel(before, (-p.k_back) * w, (-p.k_same) * (w - w0)), (-p.k_same) * w);
    const B e = PerLane(exponent, [](double x) { return std::exp(x); });
    const B same = h_inf + (h0 - h_inf) * e;
    const B back = h_inf_back + (h0 - h_inf_back) * e;
    const B cross = h_inf * (B(1.0) - e);
    return Sel(zero, h0, Sel(opposite, Sel(before, back, cross), same));
  }

  // DiscretePlant::Step.
  static void Step(const Plant& p, PlantLanes& s, const B& v) {
    s.h = BoucWen(s.h, v - s.v_prev, p);
    B next[kLaneMaxStates];
    for (int i = 0; i < p.n; ++i) {
      B sum = p.gv[i] * v + p.gh[i] * s.h;
      for (int j = 0; j < p.n; ++j) sum += p.phi[i][j] * s.q[j];
      next[i] = sum;
    }
    for (int i = 0; i < p.n; ++i) s.q[i] = next[i];
    s.v_prev = v;
  }

  static B Load(const double* lanes) { return B::load_unaligned(lanes); }

  static void Run(const LaneGroup& grp, LaneStop* stops) {
    const double ts = grp.ts;
    const std::int64_t n = grp.n;
    const Signal& reference = *grp.reference;
    const bool model_based = grp.model_based, track_model = grp.track_model, implicit = grp.implicit;
    const int substeps = grp.substeps;
    const double feedback_shift = grp.feedback_shift;
    const bool paper_law = grp.paper_law;
    const NominalTerm nominal = grp.nominal;
    const bool feedforward = grp.feedforward;

    Plant plant, model;
    Load(plant, grp.plant);
    Load(model, grp.model);
    PlantLanes state, model_state;
    for (int i = 0; i < kLaneMaxStates; ++i) state.q[i] = model_state.q[i] = B(0.0);
    state.h = state.v_prev = model_state.h = model_state.v_prev = B(0.0);

    // Observer (SuperTwistingObserver's constructor) and controller (BoundedBackstepping's).
    const double dt = grp.dt;
    const B inv_a = Load(grp.inv_a), obs_b = Load(grp.obs_b), obs_dp = Load(grp.obs_dp);
    const B beta = Load(grp.beta), alpha = Load(grp.alpha), g = Load(grp.g);
    const B q_implicit = g * B(dt) * alpha;  // q = g*dt*alpha, constant over the run
    const B ctl_a = Load(grp.ctl_a), inv_dp = Load(grp.inv_dp), lambda1 = Load(grp.lambda1);
    const B lambda2 = Load(grp.lambda2), gamma_ts = Load(grp.gamma_ts), theta_max = Load(grp.theta_max);
    const B theta_min = -theta_max;
    const B u_limit = Load(grp.u_limit);
    const B u_limit_neg = -u_limit;

    // Sensor.
    const B quantization = Load(grp.quantization), noise_std = Load(grp.noise_std);
    const M has_quantization = quantization > B(0.0);
    const M has_noise = noise_std > B(0.0);
    const M noise_first = Load(grp.noise_first) != B(0.0);
    const M noise_before = noise_first & has_noise, noise_after = (!noise_first) & has_noise;
    const bool any_quantization = xsimd::any(has_quantization), any_noise = xsimd::any(has_noise);
    bool any_delay = false;
    for (int l = 0; l < W; ++l) any_delay |= grp.delay[l] > 0;
    double history[W][kLaneMaxDelay + 1] = {};
    Lanes noise[kNoiseBlock] = {};

    // Metrics (MetricsAccumulator::Add on every lane).
    const std::int64_t window_start = grp.window_start;
    const B position_tolerance(grp.position_tolerance), velocity_tolerance(grp.velocity_tolerance);
    const double omega = grp.omega;
    const bool sine = grp.sine, step = grp.step;
    B max_u_cmd(0.0), max_u_applied(0.0), saturated(0.0), last_violation(-1.0);
    B max_error(0.0), sse(0.0), spe(0.0), sve(0.0);
    B rhs[3] = {B(0.0), B(0.0), B(0.0)};
    B t10(-1.0), t90(-1.0), peak(-INFINITY), last_x(0.0), last_unsettled(-1.0);
    double normal[3][3] = {};  // shared: the basis is the same on every lane
    std::int64_t window_count = 0;
    const B height(reference.height), one(1.0), band(grp.settling_band);

    unsigned active = (1U << grp.count) - 1U;
    auto snapshot = [&](unsigned bits, std::int64_t samples, bool diverged) {
      Lanes a[16];
      max_u_cmd.store_aligned(a[0].v); max_u_applied.store_aligned(a[1].v); saturated.store_aligned(a[2].v);
      last_violation.store_aligned(a[3].v); max_error.store_aligned(a[4].v); sse.store_aligned(a[5].v);
      spe.store_aligned(a[6].v); sve.store_aligned(a[7].v); rhs[0].store_aligned(a[8].v);
      rhs[1].store_aligned(a[9].v); rhs[2].store_aligned(a[10].v); t10.store_aligned(a[11].v);
      t90.store_aligned(a[12].v); peak.store_aligned(a[13].v); last_x.store_aligned(a[14].v);
      last_unsettled.store_aligned(a[15].v);
      for (int l = 0; l < W; ++l) {
        if (!((bits >> l) & 1U)) continue;
        LaneStop& st = stops[l];
        st.diverged = diverged;
        st.samples = samples;
        st.max_u_cmd = a[0].v[l]; st.max_u_applied = a[1].v[l]; st.saturated = a[2].v[l];
        st.last_violation = a[3].v[l]; st.max_error = a[4].v[l]; st.sse = a[5].v[l];
        st.spe = a[6].v[l]; st.sve = a[7].v[l];
        st.window_count = static_cast<double>(window_count);
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) st.normal[i][j] = normal[i][j];
        st.rhs[0] = a[8].v[l]; st.rhs[1] = a[9].v[l]; st.rhs[2] = a[10].v[l];
        st.t10 = a[11].v[l]; st.t90 = a[12].v[l]; st.peak = a[13].v[l]; st.last_x = a[14].v[l];
        st.last_unsettled = a[15].v[l];
      }
      active &= ~bits;
    };

    ObserverLanes obs{B(0.0), B(0.0)};
    B theta_hat(0.0);
    std::int64_t k = 0;
    for (; k < n && active; ++k) {
      const double t = static_cast<double>(k) * ts;
      const B x = state.q[0];
      const double* row = grp.reference_table ? grp.reference_table + kReferenceRow * k : nullptr;
      const SignalSample r = row ? SignalSample{row[0], row[1], row[2]} : reference.Evaluate(t);
      // Sensor::Measure.
      B y = x;
      if (any_delay) {
        Lanes xs;
        x.store_aligned(xs.v);
        for (int l = 0; l < W; ++l) {
          const int d = grp.delay[l];
          if (d == 0) continue;
          const int c = static_cast<int>(k % (static_cast<std::int64_t>(d) + 1));
          history[l][c] = xs.v[l];
          const int oldest = static_cast<int>((k + 1) % (static_cast<std::int64_t>(d) + 1));
          xs.v[l] = k >= d ? history[l][oldest] : 0.0;
        }
        y = B::load_aligned(xs.v);
      }
      if (any_noise || any_quantization) {
        B draw(0.0);
        if (any_noise) {
          const int slot = static_cast<int>(k % kNoiseBlock);
          if (slot == 0) {
            for (int l = 0; l < grp.count; ++l) {
              if (!(grp.noise_std[l] > 0.0)) continue;
              double block[kNoiseBlock];
              grp.fill_noise(grp.noise_context, l, block, kNoiseBlock);
              for (int i = 0; i < kNoiseBlock; ++i) noise[i].v[l] = block[i];
            }
          }
          draw = B::load_aligned(noise[slot].v);
        }
        y = Sel(noise_before, y + noise_std * draw, y);
        if (any_quantization) {
          // xsimd's generic round (SSE2) converts every lane to an integer first, which is
          // undefined for NaN, inf and |v| >= 2^63 (UBSan): round only the lanes where it is
          // defined and keep the others as they are, which is what std::round returns for
          // them (|v| >= 2^52 is already an integer). A lane without a quantiser divides by 1.
          const B v = y / Sel(has_quantization, quantization, B(1.0));
          const M exact = xsimd::abs(v) < B(4503599627370496.0);  // 2^52; false for NaN
          const B rounded = Sel(exact, xsimd::round(Sel(exact, v, B(0.0))), v);
          y = Sel(has_quantization, quantization * rounded, y);
        }
        y = Sel(noise_after, y + noise_std * draw, y);
      }
      // BoundedBackstepping::Compute and UpdateTheta.
      const SignalSample feedback = row            ? SignalSample{row[3], row[4], 0.0}
                                    : feedback_shift > 0.0 ? reference.Evaluate(t - feedback_shift)
                                                           : r;
      const B xi1 = y - B(feedback.value);
      const B xi2 = obs.x2 - B(feedback.rate);
      const B s1 = PerLane(xi1, [](double e) { return std::tanh(e); });
      const B z = xi2 + lambda1 * s1;
      const B kk = paper_law ? lambda1 * (z + lambda1 * s1) + s1 + lambda2 * z
                             : lambda1 * (one - s1 * s1) * xi2 + s1 + lambda2 * z;
      B nominal_term(0.0);
      if (nominal == NominalTerm::kState) nominal_term = y + obs_b * obs.x2;
      if (nominal == NominalTerm::kReference) nominal_term = B(r.value) + obs_b * B(r.rate);
      const B f = feedforward ? model_state.h : B(0.0);
      const B u_cmd = inv_dp * ((-theta_hat) + nominal_term + f + ctl_a * (B(r.acceleration) - kk));
      theta_hat = Clamp(theta_hat + gamma_ts * z, theta_min, theta_max);
      const unsigned runaway = Bits(!(Abs(u_cmd) < B(grp.runaway_voltage))) & active;
      if (runaway) snapshot(runaway, k, true);
      if (!active) break;
      const B v = Clamp(u_cmd, u_limit_neg, u_limit);
      const ObserverLanes obs_k = obs;
      B m(0.0);
      if (track_model) {
        B creep_hat(0.0);
        for (int i = 2; i < model.n; ++i) creep_hat += model_state.q[i];
        Step(model, model_state, v);
        m = (-model_state.h) + creep_hat;
      }
      // SuperTwistingObserver::Step with y, v and m held.
      const B rr = (-y) + obs_dp * v + (model_based ? m : B(0.0));
      if (implicit) {
        for (int i = 0; i < substeps; ++i) {
          const B p = g * (obs.x2 + B(dt) * rr * inv_a);
          const B q = q_implicit;
          const B e0 = y - obs.x1 - B(dt) * p;
          const B dtq = B(dt) * q;
          const M on_surface = Abs(e0) <= dtq;
          const B sigma_on = Sel(q > B(0.0), e0 / dtq, B(0.0));
          const B sigma_off = Sel(e0 > B(0.0), B(1.0), B(-1.0));
          const B rhs_off = Abs(e0) - dtq;
          const B hb = B(dt) * beta;
          const B root = B(0.5) * ((-hb) + xsimd::sqrt(hb * hb + B(4.0) * rhs_off));
          const B e_next = Sel(on_surface, B(0.0), sigma_off * root * root);
          const B sigma = Sel(on_surface, sigma_on, sigma_off);
          obs.x1 = y - e_next;
          obs.x2 = p + q * sigma;
        }
      } else {
        for (int i = 0; i < substeps; ++i) {
          const B e = y - obs.x1;
          const B sign_e = Sel(e > B(0.0), B(1.0), B(0.0)) - Sel(e < B(0.0), B(1.0), B(0.0));
          const B x1_rate = obs.x2 + beta * xsimd::sqrt(Abs(e)) * sign_e;
          const B x2_rate = inv_a * (rr - obs_b * obs.x2) + alpha * sign_e;
          obs.x1 += B(dt) * x1_rate;
          obs.x2 += B(dt) * x2_rate;
        }
      }
      Step(plant, state, v);
      const B x_dot_mean = (state.q[0] - x) / B(ts);
      // MetricsAccumulator::Add.
      {
        const B abs_u = Abs(u_cmd);
        max_u_cmd = Max(max_u_cmd, abs_u);
        max_u_applied = Max(max_u_applied, Abs(v));
        saturated = Sel(abs_u > u_limit, saturated + one, saturated);
        const B position_error = obs_k.x1 - x, velocity_error = obs_k.x2 - x_dot_mean;
        last_violation = Sel((Abs(position_error) > position_tolerance) | (Abs(velocity_error) > velocity_tolerance),
                             B(static_cast<double>(k)), last_violation);
        if (k >= window_start) {
          const B e = x - B(r.value);
          max_error = Max(max_error, Abs(e));
          sse += e * e;
          spe += position_error * position_error;
          sve += velocity_error * velocity_error;
          ++window_count;
          if (sine) {
            const double sn = row ? row[5] : std::sin(omega * t), cs = row ? row[6] : std::cos(omega * t);
            const double basis[3] = {sn, cs, 1.0};
            for (int i = 0; i < 3; ++i) {
              for (int j = 0; j < 3; ++j) normal[i][j] += basis[i] * basis[j];
              rhs[i] += B(basis[i]) * x;
            }
          }
        }
        if (step && t >= reference.step_time && reference.height != 0.0) {
          const B fraction = x / height;
          t10 = Sel((t10 < B(0.0)) & (fraction >= B(0.1)), B(t), t10);
          t90 = Sel((t90 < B(0.0)) & (fraction >= B(0.9)), B(t), t90);
          peak = Max(peak, fraction);
          last_unsettled = Sel(Abs(fraction - one) > band, B(static_cast<double>(k)), last_unsettled);
          last_x = x;
        }
      }
      const B x2 = obs.x2;
      const unsigned diverged = Bits((!(Abs(state.q[0]) < B(grp.divergence_limit))) | (!((x2 - x2) == B(0.0)))) & active;
      if (diverged) snapshot(diverged, k + 1, true);
    }
    if (active) snapshot(active, k, false);
  }

  struct ObserverLanes {
    B x1, x2;
  };
};

}  // namespace piezotune::internal
