#include "piezotune/sim/lanes.hpp"

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>
#include <xsimd/xsimd.hpp>

#include "piezotune/internal/sim/lanes_group.hpp"
#include "piezotune/internal/sim/lanes_internal.hpp"
#include "piezotune/internal/sim/metrics_accumulator.hpp"
#include "piezotune/sim/random.hpp"

namespace piezotune {

namespace {

// The fields a lane group shares (every field not in kPerLaneScenarioFields) are equal.
bool SameSharedFields(const Scenario& a, const Scenario& b) {
  bool same = true;
  VisitFields(
      [&](const char* name, const auto& x, const auto& y) {
        const bool per_lane =
            std::any_of(std::begin(kPerLaneScenarioFields), std::end(kPerLaneScenarioFields),
                        [&](const char* lane) { return std::string_view(lane) == name; });
        same = same && (per_lane || FieldsEqual(x, y));
      },
      a, b);
  return same;
}

LaneIsa Best() {
#if !defined(PIEZOTUNE_X86_LANES)
  return LaneIsa::kScalar;
#endif
  const auto arch = xsimd::available_architectures();
  if (arch.avx512f && arch.avx512cd && arch.avx512dq) return LaneIsa::kAvx512;
  if (arch.avx2) return LaneIsa::kAvx2;
  return LaneIsa::kSse2;
}

// One group through the kernel of `isa`; results[i] as SimulateScenario(*scenarios[i]).
void RunGroup(const Scenario* const* scenarios, int count, ScenarioResult* results, LaneIsa isa,
              int width, const std::vector<double>& table) {
  using internal::MetricsAccumulator;
  // A group of up to 4 on AVX2 (a batch's remainder) runs in one batch of 4 rather than a
  // twin of 8 half empty: 0.6 of the twin's time per sample (simulator_benchmark).
  const bool half = isa == LaneIsa::kAvx2 && count <= width / 2;
  if (half) width /= 2;
  auto group = std::make_unique<internal::LaneGroup>();
  internal::LaneGroup& g = *group;
  const Scenario& s0 = *scenarios[0];
  g.count = count;
  g.ts = s0.sample_time;
  g.n = s0.num_samples();
  g.reference = &s0.reference;
  g.disturbance = s0.output_disturbance ? &*s0.output_disturbance : nullptr;
  g.reference_table = table.empty() ? nullptr : table.data();
  g.feedback_shift = s0.variant.feedback_shift() * g.ts;
  std::vector<MetricsAccumulator> metrics;
  for (int l = 0; l < width; ++l) {
    const Scenario& s = *scenarios[l < count ? l : 0];
    g.loop[l] = internal::ScenarioLoop(s);
    g.sensor[l] = s.measurement;
    Random(s.seed).CopyState(g.noise_state[l]);
    if (l < count) metrics.emplace_back(s, g.n);
  }
  g.window = metrics[0].window();
  g.divergence_limit = kDivergenceLimit;
  g.runaway_voltage = internal::kRunawayVoltage;

  internal::LaneStop stops[internal::kMaxLanes];
#if defined(PIEZOTUNE_X86_LANES)
  switch (isa) {
    case LaneIsa::kAvx512:
      internal::RunLanesAvx512(g, stops);
      break;
    case LaneIsa::kAvx2:
      half ? internal::RunLanesAvx2Half(g, stops) : internal::RunLanesAvx2(g, stops);
      break;
    default:
      internal::RunLanesSse2(g, stops);
      break;
  }
#else
  (void)isa;
  throw std::logic_error("lane kernels are built for x86-64 only");
#endif
  for (int l = 0; l < count; ++l) {
    const internal::LaneStop& st = stops[l];
    metrics[l].sums() = st.sums;
    ScenarioResult& out = results[l];
    out = ScenarioResult{};
    out.seed = scenarios[l]->seed;
    out.diverged = st.diverged;
    out.samples = st.samples;
    out.metrics = metrics[l].Finish(st.samples);
    if (out.diverged) {
      out.metrics.max_error = out.metrics.max_error_percent = internal::kInf;
      out.metrics.rms_error = out.metrics.rms_error_percent = internal::kInf;
    }
  }
}

// kAuto: the best set, or PIEZOTUNE_LANES (scalar, sse2, avx2, avx512) if set, capped
// at the best (for A/B runs of whole commands, e.g. tune with and without lanes).
LaneIsa AutoIsa(LaneIsa best) {
  const char* env = std::getenv("PIEZOTUNE_LANES");
  if (!env) return best;
  const std::string name(env);
  for (LaneIsa isa : {LaneIsa::kScalar, LaneIsa::kSse2, LaneIsa::kAvx2, LaneIsa::kAvx512})
    if (name == ToString(isa)) return static_cast<int>(isa) > static_cast<int>(best) ? best : isa;
  return best;
}

}  // namespace

LaneIsa ResolveLaneIsa(LaneIsa isa) {
  static const LaneIsa best = Best();
  static const LaneIsa automatic = AutoIsa(best);
  if (isa == LaneIsa::kAuto) return automatic;
  // A wider set than the CPU has is not run; it falls back to the best available.
  if (static_cast<int>(isa) > static_cast<int>(best)) return best;
  return isa;
}

std::string ToString(LaneIsa isa) {
  switch (isa) {
    case LaneIsa::kAuto:
      return "auto";
    case LaneIsa::kScalar:
      return "scalar";
    case LaneIsa::kSse2:
      return "sse2";
    case LaneIsa::kAvx2:
      return "avx2";
    case LaneIsa::kAvx512:
      return "avx512";
  }
  return "?";
}

int LaneWidth(LaneIsa isa) {
  switch (ResolveLaneIsa(isa)) {
    case LaneIsa::kAvx512:
      return 8;
    case LaneIsa::kAvx2:
      return 8;
    case LaneIsa::kSse2:
      return 2;
    default:
      return 1;
  }
}

bool Laneable(const Scenario& s) {
  return s.mode == LoopMode::kClosedLoop && s.reference.kind != SignalKind::kSweep;
}

bool SameLaneGroup(const Scenario& a, const Scenario& b) {
  // Each lane's plant and model may differ in value, not in their state count (the kernel's).
  return Laneable(a) && Laneable(b) && SameSharedFields(a, b) &&
         a.plant.num_creep() == b.plant.num_creep() && a.model.num_creep() == b.model.num_creep();
}

void SimulateLanes(const Scenario* const* scenarios, int count, ScenarioResult* results,
                   LaneIsa isa) {
  internal::SimulateLanes(scenarios, count, results, isa, {});
}

namespace internal {

std::vector<double> ReferenceTable(const Scenario& s) {
  constexpr std::int64_t kMaxTabulated = 1 << 18;  // 14 MB at most
  const std::int64_t n = s.num_samples();
  std::vector<double> table;
  if (n > kMaxTabulated) return table;
  const double ts = s.sample_time;
  const double feedback_shift = s.variant.feedback_shift() * ts;
  const MetricsAccumulator metrics(s, n);
  const double omega = metrics.window().omega;
  const bool sine = metrics.window().sine;
  table.resize(static_cast<std::size_t>(n) * kReferenceRow);
  for (std::int64_t k = 0; k < n; ++k) {
    // As the kernel (and SimulateScenario) compute them at sample k.
    const double t = static_cast<double>(k) * ts;
    const SignalSample r = s.reference.Evaluate(t);
    const SignalSample feedback =
        feedback_shift > 0.0 ? s.reference.Evaluate(t - feedback_shift) : r;
    double* row = table.data() + static_cast<std::size_t>(k) * kReferenceRow;
    row[0] = r.value;
    row[1] = r.rate;
    row[2] = r.acceleration;
    row[3] = feedback.value;
    row[4] = feedback.rate;
    const bool basis = sine && k >= metrics.window().window_start;
    row[5] = basis ? std::sin(omega * t) : 0.0;
    row[6] = basis ? std::cos(omega * t) : 0.0;
  }
  return table;
}

void SimulateLanes(const Scenario* const* scenarios, int count, ScenarioResult* results,
                   LaneIsa isa, const std::vector<double>& table) {
  const LaneIsa resolved = ResolveLaneIsa(isa);
  const int width = LaneWidth(resolved);
  if (count < 1 || count > width)
    throw std::logic_error("SimulateLanes: count = " + std::to_string(count) + ", expected 1.." +
                           std::to_string(width));
  for (int i = 0; i < count; ++i) {
    scenarios[i]->Validate();
    if (!SameLaneGroup(*scenarios[0], *scenarios[i]))
      throw std::logic_error("SimulateLanes: scenario " + std::to_string(i) +
                             " cannot share a lane group with scenario 0");
  }
  if (resolved == LaneIsa::kScalar) {
    for (int i = 0; i < count; ++i) results[i] = SimulateScenario(*scenarios[i]);
    return;
  }
  RunGroup(scenarios, count, results, resolved, width, table);
}

}  // namespace internal

}  // namespace piezotune
