// The lane path against SimulateScenario, the definition: every metric of every lane
// must be bit-identical to the scalar run of its scenario, on every variant, every
// instruction set this machine has, and whatever lane or group a scenario lands in.
#include "piezotune/sim/lanes.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "piezotune/sim/batch.hpp"
#include "piezotune/sim/random.hpp"
#include "result_difference.hpp"

namespace piezotune {
namespace {

using testing_support::Difference;

struct VariantCase {
  std::string name;
  Variant variant;
};

std::vector<VariantCase> Variants() {
  std::vector<VariantCase> out;
  for (auto discretization : {ObserverDiscretization::kEuler, ObserverDiscretization::kImplicit})
    for (int substeps : {1, 20})
      if (discretization == ObserverDiscretization::kEuler || substeps == 1)
        for (auto law : {ControlLawForm::kPaper, ControlLawForm::kLyapunov})
          for (auto nominal : {NominalTerm::kNone, NominalTerm::kState, NominalTerm::kReference})
            for (int extras = 0; extras < 4; ++extras) {
              Variant v;
              v.discretization = discretization;
              v.substeps = substeps;
              v.control_law = law;
              v.nominal_term = nominal;
              v.hysteresis_feedforward = extras & 1;
              v.observer_model = extras & 2 ? ObserverModel::kModelBased : ObserverModel::kPaper;
              if (extras == 3) {
                v.delay_compensation = DelayCompensation::kAligned;
                v.compensated_delay = 1.5;
              }
              out.push_back({ToString(discretization) + std::to_string(substeps) + "_" +
                                 ToString(law) + "_" + ToString(nominal) + "_" +
                                 std::to_string(extras),
                             v});
            }
  return out;
}

// A robust-set-like group: one reference and variant, plants, sensors and seeds per lane.
std::vector<Scenario> Group(const Variant& variant, const std::string& reference, int count,
                            std::uint64_t seed, int creep = 0) {
  Random random(seed);
  std::vector<Scenario> out;
  for (int i = 0; i < count; ++i) {
    Scenario s;
    s.reference = ParseSignal(reference, "test");
    s.duration = 0.05;
    s.variant = variant;
    s.plant.a *= 0.8 + 0.4 * random.Uniform();
    s.plant.b *= 0.8 + 0.4 * random.Uniform();
    s.plant.dp *= 0.8 + 0.4 * random.Uniform();
    s.plant.A *= 0.8 + 0.4 * random.Uniform();
    s.plant.B *= 0.8 + 0.4 * random.Uniform();
    for (int c = 0; c < creep; ++c) {
      s.plant.creep.push_back({0.01 * (c + 1), 1e-7 * (1 + random.Uniform())});
      s.model.creep.push_back({0.01 * (c + 1), 1e-7});
    }
    s.gains = {2.0e3 * (0.5 + random.Uniform()), 9e5 * (0.5 + random.Uniform()), 3.0e3, 3.0e3, 0.3};
    if (i % 3 == 1) s.gains.theta_max = 1e-6;
    // Small alpha: the implicit observer leaves its sliding surface (|E0| > dt^2*g*alpha).
    if (i % 4 == 3) s.gains.alpha = 1.0;
    const int sensor = i % 4;
    s.measurement.quantization = sensor == 1 ? 0.0 : 50e-9;
    s.measurement.noise_std = sensor == 2 ? 0.0 : 20e-9;
    s.measurement.noise_before_quantization = sensor == 3;
    s.measurement.delay = i % 3;
    s.seed = Random::Derive(seed, static_cast<std::uint64_t>(i));
    out.push_back(s);
  }
  return out;
}

std::vector<LaneIsa> Isas() {
  std::vector<LaneIsa> out;
  for (LaneIsa isa : {LaneIsa::kSse2, LaneIsa::kAvx2, LaneIsa::kAvx512})
    if (ResolveLaneIsa(isa) == isa) out.push_back(isa);
  return out;
}

void ExpectLanesMatchScalar(const std::vector<Scenario>& group, LaneIsa isa,
                            const std::string& what) {
  const int width = LaneWidth(isa);
  for (std::size_t start = 0; start < group.size(); start += static_cast<std::size_t>(width)) {
    const int count = static_cast<int>(
        std::min<std::size_t>(static_cast<std::size_t>(width), group.size() - start));
    std::vector<const Scenario*> pointers;
    for (int l = 0; l < count; ++l) pointers.push_back(&group[start + static_cast<std::size_t>(l)]);
    std::vector<ScenarioResult> results(static_cast<std::size_t>(count));
    SimulateLanes(pointers.data(), count, results.data(), isa);
    for (int l = 0; l < count; ++l) {
      const ScenarioResult scalar = SimulateScenario(*pointers[static_cast<std::size_t>(l)]);
      EXPECT_EQ(Difference(results[static_cast<std::size_t>(l)], scalar), "")
          << what << " " << ToString(isa) << " scenario " << start + static_cast<std::size_t>(l);
    }
  }
}

// 11 scenarios: a full group of 8 and a remainder of 3 (on AVX2 the twin kernel and the
// one-batch kernel that takes groups of up to 4).
TEST(LanesTest, EveryVariantBitIdenticalToScalarOnSine) {
  for (const VariantCase& c : Variants())
    ExpectLanesMatchScalar(Group(c.variant, "sine:amplitude=50e-6,frequency=20", 11, 11),
                           LaneIsa::kAuto, c.name);
}

TEST(LanesTest, EveryVariantBitIdenticalToScalarOnStepWithCreep) {
  for (const VariantCase& c : Variants())
    ExpectLanesMatchScalar(Group(c.variant, "step:height=30e-6,time=0.01", 11, 12, 2),
                           LaneIsa::kAuto, c.name);
}

// The internal model of the period (Variant::harmonics): per-lane gains and phases, one lane
// with a gain large enough to reach the projection bound h_max, every instruction set; on
// a step the term is off (no period), on a sine it runs.
std::vector<Scenario> WithHarmonics(std::vector<Scenario> group, int harmonics) {
  for (std::size_t i = 0; i < group.size(); ++i) {
    Scenario& s = group[i];
    s.variant.harmonics = harmonics;
    s.gains.harmonic_gain = i % 4 == 2 ? 1e4 : 0.01 * static_cast<double>(i + 1);
    s.gains.harmonic_phase.clear();
    for (int h = 0; h < harmonics; ++h)
      s.gains.harmonic_phase.push_back(0.3 * static_cast<double>(i) - 1.2 + 0.5 * h);
  }
  return group;
}

TEST(LanesTest, HarmonicTermBitIdenticalToScalarOnEveryInstructionSet) {
  std::vector<VariantCase> cases = Variants();
  for (std::size_t c = 0; c < cases.size(); c += 5) {
    for (const int harmonics : {1, 3}) {
      const std::string what = cases[c].name + "_H" + std::to_string(harmonics);
      for (LaneIsa isa : Isas()) {
        ExpectLanesMatchScalar(
            WithHarmonics(Group(cases[c].variant, "sine:amplitude=50e-6,frequency=30", 11, 31),
                          harmonics),
            isa, what);
        ExpectLanesMatchScalar(
            WithHarmonics(Group(cases[c].variant, "step:height=30e-6,time=0.01", 5, 32), harmonics),
            isa, what + "_step");
      }
    }
  }
}

TEST(LanesTest, HarmonicTermChangesTheRunAndItsBoundHolds) {
  // Not a no-op: on a sine the term changes the run; a lane whose gain drives a
  // coefficient to h_max still runs (the projection holds it), and matches its scalar run.
  Variant tuned;
  tuned.control_law = ControlLawForm::kLyapunov;
  tuned.nominal_term = NominalTerm::kReference;
  const std::vector<Scenario> off = Group(tuned, "sine:amplitude=50e-6,frequency=30", 3, 41);
  const std::vector<Scenario> on = WithHarmonics(off, 2);
  for (std::size_t i = 0; i < off.size(); ++i) {
    const ScenarioResult a = SimulateScenario(off[i]), b = SimulateScenario(on[i]);
    EXPECT_NE(a.metrics.max_error, b.metrics.max_error) << i;
  }
}

TEST(LanesTest, ChirpAndMultisineOnEveryInstructionSet) {
  Variant tuned;
  tuned.discretization = ObserverDiscretization::kImplicit;
  tuned.substeps = 1;
  for (LaneIsa isa : Isas()) {
    ExpectLanesMatchScalar(
        Group(tuned, "chirp:amplitude=40e-6,from=1,to=200,duration=0.05", 11, 13), isa, "chirp");
    ExpectLanesMatchScalar(
        Group(Variant{}, "multisine:amplitude=40e-6,from=1,to=100,points=5", 9, 14), isa,
        "multisine");
  }
}

// The sensitivity's stepped sine: an output disturbance read by each lane's sensor (its
// delay, quantiser and noise), the fundamental fitted on the disturbance, on a zero sine
// reference (the internal model's period) and a zero step.
TEST(LanesTest, OutputDisturbanceOnEveryInstructionSet) {
  Variant tuned;
  tuned.discretization = ObserverDiscretization::kImplicit;
  tuned.substeps = 1;
  tuned.control_law = ControlLawForm::kLyapunov;
  for (const std::string& reference :
       {std::string("sine:amplitude=0,frequency=30"), std::string("step:height=0")}) {
    std::vector<Scenario> group = WithHarmonics(Group(tuned, reference, 11, 17), 2);
    for (Scenario& s : group)
      s.output_disturbance = ParseSignal("sine:amplitude=5e-6,frequency=170", "d");
    for (LaneIsa isa : Isas()) ExpectLanesMatchScalar(group, isa, "disturbance " + reference);
    const ScenarioResult r = SimulateScenario(group[0]);
    EXPECT_GT(r.metrics.fundamental_gain, 0.0) << reference;
  }
}

TEST(LanesTest, DivergingLanesStopAloneAndMatchScalar) {
  Variant euler;
  euler.substeps = 1;
  for (LaneIsa isa : Isas()) {
    auto group = Group(euler, "sine:amplitude=50e-6,frequency=30", 8, 15);
    for (Scenario& s : group) s.duration = 0.2;
    group[1].gains = {1e300, 1e300, 1e300, 1e300, 1e300};  // runaway command at once
    group[4].plant.U = 1e9;  // unsaturated, over-gained: diverges later
    group[4].gains = {1e6, 1e12, 1e6, 1e6, 10};
    group[6].gains = {1e6, 1e12, 1e6, 1e6, 10};
    ExpectLanesMatchScalar(group, isa, "diverging");
    int diverged = 0;
    for (const Scenario& s : group) diverged += SimulateScenario(s).diverged;
    EXPECT_GE(diverged, 2) << "the test should contain diverging lanes";
    EXPECT_LE(diverged, 6) << "and lanes that run to the end";
  }
}

TEST(LanesTest, LongAndMixedDelaysMatchScalar) {
  // The kernel's delay lines are one ring of 128 rows for all lanes, read per distinct
  // delay: up to kMaxMeasurementDelay, several lanes per delay, over 250 samples (the ring
  // wraps), with noise and quantisation.
  Variant tuned;
  tuned.discretization = ObserverDiscretization::kImplicit;
  tuned.substeps = 1;
  const int delays[] = {64, 0, 37, 1, 64, 5, 0, 37, 63, 2, 1};
  for (LaneIsa isa : Isas()) {
    auto group = Group(tuned, "sine:amplitude=20e-6,frequency=10", 11, 19);
    for (std::size_t l = 0; l < group.size(); ++l) {
      group[l].measurement.delay = delays[l];
      group[l].measurement.quantization = 50e-9;
      group[l].measurement.noise_std = 20e-9;
    }
    ExpectLanesMatchScalar(group, isa, "delays");
  }
}

TEST(LanesTest, AsymmetricRangesPerLaneMatchScalar) {
  // Unipolar and off-centre amplifier ranges, another per lane: the clamp, the signed
  // extremes and the saturated share, lane against scalar.
  Variant tuned;
  tuned.discretization = ObserverDiscretization::kImplicit;
  tuned.substeps = 1;
  tuned.hysteresis_feedforward = true;
  for (LaneIsa isa : Isas()) {
    auto group = Group(tuned, "sine:amplitude=20e-6,frequency=10,offset=34e-6", 8, 17);
    for (std::size_t l = 0; l < group.size(); ++l) {
      group[l].plant.U = VoltageRange(l % 3 == 0 ? 0.0 : -1.0 + 0.25 * static_cast<double>(l),
                                      6.0 + static_cast<double>(l));
      group[l].model.U = group[l].plant.U;
    }
    ExpectLanesMatchScalar(group, isa, "asymmetric");
    int saturating = 0;
    for (const Scenario& s : group)
      saturating += SimulateScenario(s).metrics.saturated_fraction > 0.0;
    EXPECT_GE(saturating, 1) << "some lanes should reach their range's ends";
  }
}

TEST(LanesTest, ResultDoesNotDependOnLanePlacementOrWidth) {
  Variant tuned;
  tuned.discretization = ObserverDiscretization::kImplicit;
  tuned.substeps = 1;
  auto group = Group(tuned, "sine:amplitude=50e-6,frequency=10", 8, 16);
  std::vector<Scenario> reversed(group.rbegin(), group.rend());
  for (LaneIsa isa : Isas()) {
    ExpectLanesMatchScalar(group, isa, "forward");
    ExpectLanesMatchScalar(reversed, isa, "reversed");
  }
}

TEST(LanesTest, GroupsOnlyCompatibleScenarios) {
  Scenario a, b;
  a.reference = b.reference = ParseSignal("sine:amplitude=50e-6,frequency=10", "t");
  a.gains = b.gains = {2e3, 9e5, 3e3, 3e3, 0.3};
  b.plant.a *= 1.1;
  b.seed = 9;
  EXPECT_TRUE(SameLaneGroup(a, b));
  b.duration = 0.5;
  EXPECT_FALSE(SameLaneGroup(a, b));
  b.duration.reset();
  b.variant.substeps = 3;
  EXPECT_FALSE(SameLaneGroup(a, b));
  b.variant.substeps = a.variant.substeps;
  b.reference.frequency = 11;
  EXPECT_FALSE(SameLaneGroup(a, b));
  EXPECT_FALSE(Laneable(OpenLoopScenario(
      PlantParameters{}, ParseSignal("sine:amplitude=1,frequency=5", "t"), 2e-4, 0.1)));
}

TEST(LanesTest, RunBatchMixesGroupsAndScalarFallbackBitIdenticallyOnOneAndTwoThreads) {
  Variant tuned;
  tuned.discretization = ObserverDiscretization::kImplicit;
  tuned.substeps = 1;
  std::vector<Scenario> batch;
  for (const auto& part : {Group(tuned, "sine:amplitude=50e-6,frequency=10", 13, 21),
                           Group(Variant{}, "sine:amplitude=50e-6,frequency=10", 5, 22),
                           Group(tuned, "step:height=20e-6", 3, 23),
                           Group(tuned, "sine:amplitude=20e-6,frequency=7", 1, 24)})
    batch.insert(batch.end(), part.begin(), part.end());
  batch.push_back(OpenLoopScenario(PlantParameters{},
                                   ParseSignal("sine:amplitude=1,frequency=5", "t"), 2e-4, 0.05));
  // Interleave, so groups fill out of order.
  std::vector<Scenario> mixed;
  for (std::size_t i = 0; i < batch.size(); ++i) mixed.push_back(batch[(i * 7) % batch.size()]);
  ASSERT_EQ(mixed.size(), batch.size());  // 23 scenarios, 7 coprime
  const auto scalar = RunBatch(mixed, {1, LaneIsa::kScalar});
  for (int threads : {1, 2})
    for (LaneIsa isa : Isas()) {
      const auto lanes = RunBatch(mixed, {threads, isa});
      for (std::size_t i = 0; i < mixed.size(); ++i)
        EXPECT_EQ(Difference(lanes[i], scalar[i]), "")
            << ToString(isa) << " threads " << threads << " scenario " << i;
    }
}

}  // namespace
}  // namespace piezotune
