#pragma once
// Internal: the lockstep kernel of the lane path (include/piezotune/sim/lanes.hpp),
// templated on the batch type (an xsimd batch, or a Twin of two, lanes_twin.hpp) and
// compiled once per instruction set (lanes_sse2.cpp, lanes_avx2.cpp -mavx2,
// lanes_avx512.cpp -mavx512f). It runs the loop's own templates
// (include/piezotune/internal/sim/closed_loop.hpp: Command, Saturate, Advance; SensorReading;
// AddMetrics) on the batches, one scenario per lane; what is its own is the lockstep bookkeeping:
// the sensors' delay lines and noise streams, and stopping lanes that diverge. Ops below makes the
// equations' branches masks (both sides computed where the lanes disagree, the scalar's side
// selected) and runs the scalar loop's own portable exp, log1p and tanh
// (piezotune/model/portable_math.hpp) and its Box-Muller (Random) on the batches, so each lane's
// result is bit-identical to SimulateScenario of its scenario. Built with -ffp-contract=off: no FMA
// contraction. tests/sim/lanes_test.cpp checks every variant.

#include <cmath>
#include <cstdint>
#include <xsimd/xsimd.hpp>

#include "piezotune/internal/sim/lanes_group.hpp"
#include "piezotune/internal/sim/lanes_twin.hpp"
#include "piezotune/sim/random.hpp"

namespace piezotune {
namespace internal {
template <class B>
struct LaneKernel;
}  // namespace internal

// The equations' vocabulary (piezotune/model/scalar.hpp) on a batch of lanes.
template <class Arch>
struct Ops<xsimd::batch<double, Arch>>
    : internal::PortableFunctions<xsimd::batch<double, Arch>, Ops<xsimd::batch<double, Arch>>> {
  using B = xsimd::batch<double, Arch>;
  using M = xsimd::batch_bool<double, Arch>;
  static constexpr int W = static_cast<int>(B::size);
  using Value = B;
  static B ValueOf(const B& x) { return x; }
  static B Select(const M& m, const B& a, const B& b) { return xsimd::select(m, a, b); }
  static bool Any(const M& m) { return xsimd::any(m); }
  static bool All(const M& m) { return xsimd::all(m); }
  static B Abs(const B& x) { return xsimd::abs(x); }
  static B Sqrt(const B& x) { return xsimd::sqrt(x); }  // correctly rounded, as std::sqrt
  // Ops<double>'s b < a ? b : a and a < b ? b : a, NaN and signed zeros included: the
  // instructions return their first operand where it compares less (more), else the second.
  static B Min(const B& a, const B& b) { return xsimd::min(b, a); }
  static B Max(const B& a, const B& b) { return xsimd::max(b, a); }
  static B Clamp(const B& v, const B& lo, const B& hi) { return Select(v < lo, lo, Min(v, hi)); }
  // exp, log1p and tanh from internal::PortableFunctions (lanes_twin.hpp); their bit
  // operations, as Ops<double>'s (piezotune/model/scalar.hpp).
  using U = xsimd::batch<std::uint64_t, Arch>;
  static B Pow2(const B& k) {
    return xsimd::bitwise_cast<B>(xsimd::bitwise_cast<U>(k + B(0x1p52 + 1023.0)) << 52);
  }
  static B SplitExponent(const B& x, B& e) {
    const U bits = xsimd::bitwise_cast<U>(x);
    e = xsimd::bitwise_cast<B>((bits >> 52) | U(0x4330000000000000ULL)) - B(0x1p52 + 1022.0);
    return xsimd::bitwise_cast<B>((bits & U(0x000FFFFFFFFFFFFFULL)) | U(0x3FE0000000000000ULL));
  }
  static B FromBits(const U& bits) { return xsimd::bitwise_cast<B>(bits); }
  static unsigned Bits(const M& m) {  // lane l's mask in bit l
    if constexpr (W == 8)
      return static_cast<unsigned>(m.data);  // AVX-512: a k-mask
    else if constexpr (W == 4)
      return static_cast<unsigned>(_mm256_movemask_pd(m.data));
    else
      return static_cast<unsigned>(_mm_movemask_pd(m.data));
  }
  static B Trunc(const B& x) { return xsimd::trunc(x); }
  static B CopySign(const B& magnitude, const B& sign) { return xsimd::copysign(magnitude, sign); }
  // std::round, bit for bit (math::Round). SSE2 has no truncation instruction: xsimd's
  // converts every lane to an integer, which is undefined for NaN, inf and |v| >= 2^63
  // (UBSan), so there only the lanes where it is defined are rounded and the others kept
  // as they are, which is what std::round returns for them (|v| >= 2^52 is an integer).
  static B Round(const B& v) {
    if constexpr (W > 2) {
      return math::Round<B, Ops>(v);
    } else {
      const M exact = xsimd::abs(v) < B(4503599627370496.0);  // 2^52; false for NaN
      return Select(exact, math::Round<B, Ops>(Select(exact, v, B(0.0))), v);
    }
  }
};

namespace internal {

// B: an xsimd batch of double, or a Twin of two (lanes_twin.hpp).
template <class B>
struct LaneKernel {
  using O = Ops<B>;
  using M = typename O::M;
  using U = typename O::U;  // 64-bit words, a lane each
  static constexpr int W = static_cast<int>(B::size);
  static constexpr int kNoiseBlock = 256;  // samples of noise drawn ahead per lane
  static constexpr int kRing = 128;        // rows of the delay lines' ring
  static_assert(kRing > kMaxMeasurementDelay);

  template <class F>
  static B Make(F f) {
    alignas(64) double a[W];
    for (int l = 0; l < W; ++l) a[l] = f(l);
    return B::load_aligned(a);
  }
  static void Gather(PlantUpdate<B>& out, const LoopCoefficients<double>* in,
                     PlantUpdate<double> LoopCoefficients<double>::*member) {
    const PlantUpdate<double>& p0 = in[0].*member;
    out.n = p0.n;
    auto lanes = [&](auto field) { return Make([&](int l) { return field(in[l].*member); }); };
    for (int i = 0; i < out.n; ++i) {
      for (int j = 0; j < out.n; ++j) {
        const int e = i * kMaxLinearStates + j;
        out.phi[e] = lanes([e](const PlantUpdate<double>& p) { return p.phi[e]; });
      }
      out.gamma_v[i] = lanes([i](const PlantUpdate<double>& p) { return p.gamma_v[i]; });
      out.gamma_h[i] = lanes([i](const PlantUpdate<double>& p) { return p.gamma_h[i]; });
    }
    out.hysteresis.k = lanes([](const PlantUpdate<double>& p) { return p.hysteresis.k; });
    out.hysteresis.k_back = lanes([](const PlantUpdate<double>& p) { return p.hysteresis.k_back; });
    out.hysteresis.h_inf = lanes([](const PlantUpdate<double>& p) { return p.hysteresis.h_inf; });
    out.hysteresis.h_inf_back =
        lanes([](const PlantUpdate<double>& p) { return p.hysteresis.h_inf_back; });
  }

  // W scenarios' loop constants as batches (lanes share the group's variant).
  static void Gather(LoopCoefficients<B>& c, const LoopCoefficients<double>* in) {
    Gather(c.plant, in, &LoopCoefficients<double>::plant);
    Gather(c.model, in, &LoopCoefficients<double>::model);
    auto lanes = [&](auto field) { return Make([&](int l) { return field(in[l]); }); };
    using L = LoopCoefficients<double>;
    ObserverCoefficients<B>& o = c.observer;
    o.inv_a = lanes([](const L& x) { return x.observer.inv_a; });
    o.b = lanes([](const L& x) { return x.observer.b; });
    o.dp = lanes([](const L& x) { return x.observer.dp; });
    o.beta = lanes([](const L& x) { return x.observer.beta; });
    o.alpha = lanes([](const L& x) { return x.observer.alpha; });
    o.g = lanes([](const L& x) { return x.observer.g; });
    o.q = lanes([](const L& x) { return x.observer.q; });
    o.dt = in[0].observer.dt;
    o.substeps = in[0].observer.substeps;
    o.implicit = in[0].observer.implicit;
    ControllerCoefficients<B>& k = c.controller;
    k.a = lanes([](const L& x) { return x.controller.a; });
    k.b = lanes([](const L& x) { return x.controller.b; });
    k.inv_dp = lanes([](const L& x) { return x.controller.inv_dp; });
    k.lambda1 = lanes([](const L& x) { return x.controller.lambda1; });
    k.lambda2 = lanes([](const L& x) { return x.controller.lambda2; });
    k.gamma_ts = lanes([](const L& x) { return x.controller.gamma_ts; });
    k.theta_max = lanes([](const L& x) { return x.controller.theta_max; });
    k.form = in[0].controller.form;
    k.nominal = in[0].controller.nominal;
    k.feedforward = in[0].controller.feedforward;
    k.harmonics = in[0].controller.harmonics;
    k.harmonic_gain_ts = lanes([](const L& x) { return x.controller.harmonic_gain_ts; });
    k.harmonic_max = lanes([](const L& x) { return x.controller.harmonic_max; });
    for (int i = 0; i < k.harmonics; ++i) {
      k.cos_phase[i] = lanes([i](const L& x) { return x.controller.cos_phase[i]; });
      k.sin_phase[i] = lanes([i](const L& x) { return x.controller.sin_phase[i]; });
      k.cos_step[i] = in[0].controller.cos_step[i];  // the group's reference and Ts
      k.sin_step[i] = in[0].controller.sin_step[i];
    }
    c.u_min = lanes([](const L& x) { return x.u_min; });
    c.u_max = lanes([](const L& x) { return x.u_max; });
    c.model_based = in[0].model_based;
    c.track_model = in[0].track_model;
  }

  // Random::Uniform of each lane's word: static_cast<double>(bits >> 11) * 2^-53, with
  // the 53-bit integer converted exactly in two halves (2^52 + x as a double's bits is
  // exact below 2^52; AVX2 has no 64-bit integer conversion).
  static B Uniform(const U& bits) {
    const U m = bits >> 11;
    auto exact = [](const U& x) { return O::FromBits(x | U(0x4330000000000000ULL)) - B(0x1p52); };
    return (exact(m >> 1) * B(2.0) + exact(m & U(1))) * B(0x1.0p-53);
  }

  // The next kNoiseBlock normals of every lane, noise[i][lane]: each lane's stream
  // (Sensor::Measure's Random) advanced on all lanes at once, Random::UniformPair's
  // uniforms, then Box-Muller; lanes without noise draw 0, as Sensor::Measure does.
  static void FillNoise(U* stream, const M& draws, double (*noise)[W]) {
    for (int i = 0; i < kNoiseBlock / 2; ++i) {
      const B u1 = B(1.0) - Uniform(XoshiroNext(stream));
      const B u2 = Uniform(XoshiroNext(stream));
      B first, second;
      BoxMuller(u1, u2, first, second);
      O::Select(draws, first, B(0.0)).store_aligned(noise[2 * i]);
      O::Select(draws, second, B(0.0)).store_aligned(noise[2 * i + 1]);
    }
  }

  // The group's sensors: delay lines and noise streams per lane (Sensor::Measure's state).
  struct Sensors {
    explicit Sensors(const LaneGroup& grp)
        : quantization(Make([&](int l) { return grp.sensor[l].quantization; })),
          noise_std(Make([&](int l) { return grp.sensor[l].noise_std; })),
          noise_first(Make([&](int l) {
                        return grp.sensor[l].noise_before_quantization ? 1.0 : 0.0;
                      }) != B(0.0)) {
      // The delay lines: each distinct delay d > 0 of the group, and its lanes.
      unsigned noisy = 0;
      for (int l = 0; l < W; ++l) {
        const int d = grp.sensor[l].delay;
        bool seen = d == 0;
        for (int i = 0; i < delays; ++i) seen |= delay_of[i] == d;
        if (!seen) {
          delayed_by[delays] =
              Make([&](int j) { return grp.sensor[j].delay == d ? 1.0 : 0.0; }) != B(0.0);
          delay_of[delays++] = d;
        }
        if (l < grp.count && grp.sensor[l].noise_std > 0.0) noisy |= 1U << l;
      }
      any_noise = noisy != 0;
      draws = Make([noisy](int l) { return static_cast<double>((noisy >> l) & 1U); }) != B(0.0);
      for (int i = 0; i < 4; ++i) {
        alignas(64) std::uint64_t words[W];
        for (int l = 0; l < W; ++l) words[l] = grp.noise_state[l][i];
        stream[i] = U::load_aligned(words);
      }
    }

    // Sensor::Measure of every lane at sample k.
    B Measure(std::int64_t k, const B& x) {
      B delayed = x;
      if (delays > 0) {
        const int slot = static_cast<int>(k % kRing);
        x.store_aligned(ring[slot]);
        x.store_aligned(ring[slot + kRing]);
        for (int i = 0; i < delays; ++i)
          delayed =
              O::Select(delayed_by[i], B::load_aligned(ring[slot + kRing - delay_of[i]]), delayed);
      }
      B draw(0.0);
      if (any_noise) {
        const int slot = static_cast<int>(k % kNoiseBlock);
        if (slot == 0) FillNoise(stream, draws, noise);
        draw = B::load_aligned(noise[slot]);
      }
      return SensorReading(delayed, draw, noise_std, quantization, noise_first);
    }

    const B quantization, noise_std;
    const M noise_first;
    int delays = 0, delay_of[W];
    M delayed_by[W];
    bool any_noise = false;
    M draws;
    U stream[4];
    // Sensor::Measure's history, all lanes in one ring: x_k goes to row k mod kRing and to
    // its mirror kRing rows on, so x_k-d is row (k mod kRing) + kRing - d for every k. Rows
    // not yet written are 0, as Measure's reading before k = d.
    alignas(64) double ring[2 * kRing][W] = {};
    alignas(64) double noise[kNoiseBlock][W] = {};
  };

  // The plant's and the model's state count is fixed at compile time where neither has
  // creep (PlantUpdate::Step: their states then stay in registers; simulator_benchmark
  // measures it), else taken as the plants give it.
  static void Run(const LaneGroup& grp, LaneStop* stops) {
    if (grp.loop[0].plant.n == 2 && grp.loop[0].model.n == 2)
      RunWith<2>(grp, stops);
    else
      RunWith<0>(grp, stops);
  }

  template <int kStates>
  static void RunWith(const LaneGroup& grp, LaneStop* stops) {
    const double ts = grp.ts;
    const std::int64_t n = grp.n;
    const Signal& reference = *grp.reference;
    LoopCoefficients<B> c;
    Gather(c, grp.loop);
    LoopState<B> s;
    MetricSums<B> sums;

    Sensors sensors(grp);

    unsigned active = (1U << grp.count) - 1U;
    auto stop = [&](unsigned bits, std::int64_t samples, bool diverged) {
      for (int l = 0; l < W; ++l) {
        if (!((bits >> l) & 1U)) continue;
        stops[l].diverged = diverged;
        stops[l].samples = samples;
        sums.Zip(stops[l].sums, [l](const B& from, double& to) {
          alignas(64) double a[W];
          from.store_aligned(a);
          to = a[l];
        });
      }
      active &= ~bits;
    };

    std::int64_t k = 0;
    for (; k < n && active; ++k) {
      const double t = static_cast<double>(k) * ts;
      const B x = s.plant.q[0];
      const double* row = grp.reference_table ? grp.reference_table + kReferenceRow * k : nullptr;
      const SignalSample r = row ? SignalSample{row[0], row[1], row[2]} : reference.Evaluate(t);
      const B y =
          sensors.Measure(k, grp.disturbance ? x + B(grp.disturbance->Evaluate(t).value) : x);
      const SignalSample feedback = row ? SignalSample{row[3], row[4], 0.0}
                                    : grp.feedback_shift > 0.0
                                        ? reference.Evaluate(t - grp.feedback_shift)
                                        : r;
      const B u_cmd = Command(c, s, y, feedback, r);
      const unsigned runaway = O::Bits(!(O::Abs(u_cmd) < B(grp.runaway_voltage))) & active;
      if (runaway) stop(runaway, k, true);
      if (!active) break;
      const B v = Saturate(c, u_cmd);
      const ObserverEstimate<B> observer_k = s.observer;
      Advance<B, kStates>(c, s, y, v);
      const B x_dot_mean = (s.plant.q[0] - x) / B(ts);
      AddMetrics(sums, grp.window, k, x, x_dot_mean, r.value, observer_k.x1_hat, observer_k.x2_hat,
                 u_cmd, v, c.u_min, c.u_max, row ? row + 5 : nullptr);
      const B x2 = s.observer.x2_hat;
      const unsigned diverged =
          O::Bits((!(O::Abs(s.plant.q[0]) < B(grp.divergence_limit))) | (!((x2 - x2) == B(0.0)))) &
          active;
      if (diverged) stop(diverged, k + 1, true);
    }
    if (active) stop(active, k, false);
  }
};

}  // namespace internal
}  // namespace piezotune
