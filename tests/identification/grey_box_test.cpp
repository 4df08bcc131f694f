#include "piezotune/identification/grey_box.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "generated_records.hpp"
#include "piezotune/error.hpp"
#include "unit_equivariance.hpp"

namespace piezotune::identification {
namespace {

using testing::GenerateAdcRecord;
using testing::GenerateRecord;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// The joint fit recovers a, b, dp, A, B, C within 1% and within 3 standard
// errors; held-out generated records score a free-run fit of at least 99%.
constexpr double kParameterTolerance = 0.01;
constexpr double kStandardErrors = 3.0;
constexpr double kHeldOutFitPercent = 99.0;

const ParameterEstimate& Estimate(const IdentificationResult& r, const std::string& name) {
  for (const auto& e : r.estimates)
    if (e.name == name) return e;
  throw std::runtime_error("no estimate " + name);
}

void ExpectRecovered(const IdentificationResult& r, const PlantParameters& truth) {
  const std::vector<std::pair<std::string, double>> expected = {{"a", truth.a},   {"b", truth.b},
                                                                {"dp", truth.dp}, {"A", truth.A},
                                                                {"B", truth.B},   {"C", truth.C}};
  for (const auto& [name, value] : expected) {
    const ParameterEstimate& e = Estimate(r, name);
    ASSERT_TRUE(e.free && e.identifiable) << name << ": " << e.note;
    ASSERT_TRUE(std::isfinite(e.std_error)) << name;
    EXPECT_NEAR(e.value, value, kParameterTolerance * std::abs(value)) << name;
    EXPECT_NEAR(e.value, value, kStandardErrors * e.std_error)
        << name << ": " << (e.value - value) / e.std_error << " standard errors off";
  }
  EXPECT_TRUE(r.not_identifiable.empty()) << r.identifiability;
}

void ExpectHeldOutFits(const IdentificationResult& r) {
  int held_out = 0;
  for (const RecordFit& f : r.records) {
    if (!f.held_out) continue;
    ++held_out;
    EXPECT_GE(f.simulation.fit_percent, kHeldOutFitPercent) << f.file;
    EXPECT_GE(f.one_step.fit_percent, kHeldOutFitPercent) << f.file;
  }
  EXPECT_GE(held_out, 1);
}

// Records like the bundled ones (data/README.md), with the paper's sensor figures but the
// noise ahead of the quantiser (GenerateAdcRecord): the core's sensor quantises first, so
// its quantisation error is a fixed function of the deflection, the same for every seed,
// and a fixed offset of up to about 2 standard errors for a given plant and experiment
// (measured for the 1.2 kHz plant below: mean z of dp -1.75 over 20 seeds, against
// -0.15 over 60 seeds with the noise ahead of the quantiser).
struct GeneratedSet {
  std::vector<Record> fit, held_out;
};

GeneratedSet Generate(const PlantParameters& p, std::uint64_t seed) {
  GeneratedSet s;
  s.fit = {GenerateAdcRecord(p, "step:height=5,time=0.002", 1e-5, 0.02, seed),
           GenerateAdcRecord(p, "sine:amplitude=10,frequency=0.1", 2e-3, 10, seed + 1),
           GenerateAdcRecord(p, "sine:amplitude=10,frequency=1", 1e-3, 2, seed + 2)};
  s.held_out = {
      GenerateAdcRecord(p, "sine:amplitude=6,frequency=0.3", 2e-3, 3.4, seed + 3),
      GenerateAdcRecord(p, "chirp:amplitude=5,from=10,to=800,duration=0.1", 5e-5, 0.1, seed + 4)};
  return s;
}

TEST(GreyBoxTest, JointFitRecoversThePaperModelFromTheBundledRecords) {
  const std::string dir = PIEZOTUNE_SOURCE_DIR "/data/";
  const std::vector<Record> fit = {ReadRecord(dir + "step_5V_100kHz.csv"),
                                   ReadRecord(dir + "sine_10V_0.1Hz.csv"),
                                   ReadRecord(dir + "sine_10V_1Hz.csv")};
  const std::vector<Record> held_out = {ReadRecord(dir + "heldout_sine_7V_0.5Hz.csv"),
                                        ReadRecord(dir + "heldout_chirp_5V_10Hz-1kHz.csv")};
  const IdentificationResult r = Identify(fit, held_out, IdentificationOptions{});
  ExpectRecovered(r, PlantParameters{});
  ExpectHeldOutFits(r);
  EXPECT_THAT(r.start, HasSubstr("ARMAX"));  // the automatic start found the resonance
  EXPECT_NEAR(r.residual_std, 25e-9, 5e-9);  // the sensor: 20 nm noise + 50 nm/sqrt(12)
}

TEST(GreyBoxTest, JointFitRecoversALowResonanceNarrowLoopPlant) {
  PlantParameters p;
  p.a = 1.0 / std::pow(2 * std::numbers::pi * 1200.0, 2);  // 1.2 kHz
  p.b = 2 * 0.05 * std::sqrt(p.a);                         // zeta = 0.05
  p.dp = 5e-6;
  p.A = 1.2e-6;  // A/(B+C) = 3.4 um
  p.B = 0.5;
  p.C = -0.15;
  const GeneratedSet s = Generate(p, 100);
  const IdentificationResult r = Identify(s.fit, s.held_out, IdentificationOptions{});
  ExpectRecovered(r, p);
  ExpectHeldOutFits(r);
}

TEST(GreyBoxTest, JointFitRecoversAHighResonanceWideLoopPlantWithCreep) {
  PlantParameters p;
  p.a = 1.0 / std::pow(2 * std::numbers::pi * 3500.0, 2);  // 3.5 kHz
  p.b = 2 * 0.02 * std::sqrt(p.a);                         // zeta = 0.02
  p.dp = 9e-6;
  p.A = 5e-6;  // A/(B+C) = 21.7 um
  p.B = 0.15;
  p.C = 0.08;
  p.creep = {{0.8, 0.6e-6}};
  const GeneratedSet s = Generate(p, 200);
  IdentificationOptions o;
  o.num_creep = 1;
  const IdentificationResult r = Identify(s.fit, s.held_out, o);
  ExpectRecovered(r, p);
  ExpectHeldOutFits(r);
  // Creep from records of 10 s and less: a looser check (5%).
  EXPECT_NEAR(r.parameters.creep[0].tau, 0.8, 0.05 * 0.8);
  EXPECT_NEAR(r.parameters.creep[0].k, 0.6e-6, 0.05 * 0.6e-6);
}

}  // namespace
}  // namespace piezotune::identification

namespace piezotune::identification {
namespace {

using testing::GenerateAdcRecord;
using testing::GenerateRecord;
using ::testing::HasSubstr;
using ::testing::StrEq;
using ::testing::ThrowsMessage;

TEST(GreyBoxTest, DynamicsAreNotIdentifiableFromQuasiStaticRecords) {
  // 1 kHz sampling: Nyquist 500 Hz, the resonance at 2.39 kHz is not in the data.
  const PlantParameters p;
  const std::vector<Record> fit = {
      GenerateAdcRecord(p, "sine:amplitude=10,frequency=0.5", 1e-3, 2, 31)};
  const IdentificationResult r = Identify(fit, {}, IdentificationOptions{});
  EXPECT_THAT(r.identifiability, HasSubstr("dynamics not identifiable from these records"));
  EXPECT_THAT(r.not_identifiable, ::testing::IsSupersetOf({"a", "b"}));
  EXPECT_THAT(Estimate(r, "a").note, HasSubstr("Nyquist"));
  EXPECT_TRUE(std::isnan(Estimate(r, "a").std_error));
  EXPECT_EQ(r.parameters.a, PlantParameters{}.a);  // held at the (seed paper) start
  // The hysteresis is still recovered.
  EXPECT_NEAR(r.parameters.dp, p.dp, 0.01 * p.dp);
  EXPECT_NEAR(r.parameters.B, p.B, 0.01 * p.B);
}

TEST(GreyBoxTest, OneStepRecordCannotSeparateGainAndHysteresis) {
  // A single 0 -> 5 V step shows one static level: dp*5 - h(5) with h(5) set by A, B and
  // C together. The dynamics are in the record; the hysteresis shape is not.
  const PlantParameters p;
  const std::vector<Record> fit = {
      GenerateAdcRecord(p, "step:height=5,time=0.002", 1e-5, 0.02, 41)};
  const IdentificationResult r = Identify(fit, {}, IdentificationOptions{});
  EXPECT_FALSE(r.not_identifiable.empty());
  for (const auto& name : r.not_identifiable) EXPECT_NE(name, "a");
  EXPECT_NEAR(r.parameters.a, p.a, 0.01 * p.a);
  EXPECT_NEAR(r.parameters.b, p.b, 0.01 * p.b);
  EXPECT_THAT(r.identifiability, HasSubstr("not identifiable from these records"));
  EXPECT_THAT(r.identifiability, ::testing::Not(HasSubstr("dynamics")));
  EXPECT_GT(r.records.front().simulation.fit_percent, 99.0);
}

TEST(GreyBoxTest, FixedParametersKeepTheirInitialValues) {
  const PlantParameters p;
  const std::vector<Record> fit = {
      GenerateAdcRecord(p, "sine:amplitude=10,frequency=0.5", 1e-3, 2, 51)};
  PlantParameters start = p;
  start.B = 0.3;  // held at a wrong value: C must stay inside |C| < B
  start.C = 0.05;
  IdentificationOptions o;
  o.structure = Structure::kHysteresis;
  o.initial = start;
  o.fixed = {"B", "h0"};
  const IdentificationResult r = Identify(fit, {}, o);
  EXPECT_EQ(r.parameters.B, 0.3);
  EXPECT_LT(std::abs(r.parameters.C), 0.3);
  EXPECT_EQ(r.records.front().state.h0, 0.0);
  EXPECT_FALSE(Estimate(r, "B").free);
  EXPECT_TRUE(Estimate(r, "C").free);
  EXPECT_FALSE(Estimate(r, "a").free);  // structure hysteresis holds the dynamics
  EXPECT_EQ(r.parameters.a, p.a);
}

TEST(GreyBoxTest, InputDelaySearchFindsTheDelay) {
  // The sensor delays by 2 samples; from rest at 0 V that is an input delay of 2.
  const PlantParameters p;
  const std::vector<Record> fit = {GenerateRecord(p, "sine:amplitude=10,frequency=20", 1e-4, 0.1,
                                                  61, MeasurementModel{50e-9, 20e-9, 2})};
  IdentificationOptions o;
  o.structure = Structure::kHysteresis;
  o.max_delay = 4;
  const IdentificationResult r = Identify(fit, {}, o);
  EXPECT_EQ(r.delay, 2);
  ASSERT_EQ(r.delay_costs.size(), 5u);
  for (int d = 0; d < 5; ++d) {
    if (d != 2) {
      EXPECT_GT(r.delay_costs[d], 2.0 * r.delay_costs[2]) << d;
    }
  }
}

TEST(GreyBoxTest, SameInputsGiveTheSameResult) {
  const PlantParameters p;
  const std::vector<Record> fit = {
      GenerateAdcRecord(p, "step:height=5,time=0.002", 1e-5, 0.01, 71),
      GenerateAdcRecord(p, "sine:amplitude=10,frequency=1", 1e-3, 1, 72)};
  const IdentificationResult first = Identify(fit, {}, IdentificationOptions{});
  const IdentificationResult second = Identify(fit, {}, IdentificationOptions{});
  ASSERT_EQ(first.estimates.size(), second.estimates.size());
  for (std::size_t i = 0; i < first.estimates.size(); ++i) {
    EXPECT_EQ(first.estimates[i].value, second.estimates[i].value) << first.estimates[i].name;
    EXPECT_EQ(first.estimates[i].std_error, second.estimates[i].std_error)
        << first.estimates[i].name;
  }
}

TEST(GreyBoxTest, BadOptionsAreInputErrors) {
  const std::vector<Record> fit = {
      GenerateRecord(PlantParameters{}, "sine:amplitude=1,frequency=1", 1e-3, 0.1, 1)};
  IdentificationOptions o;
  o.fixed = {"alpha"};
  EXPECT_THAT(
      [&] { Identify(fit, {}, o); },
      ThrowsMessage<InputError>(HasSubstr(
          "IdentificationOptions::fixed: unknown parameter 'alpha' (expected some of a, b, dp")));
  o.fixed = {"tau1"};  // no creep element
  EXPECT_THAT([&] { Identify(fit, {}, o); }, ThrowsMessage<InputError>(HasSubstr("'tau1'")));
  o.fixed = {};
  o.max_delay = 100;
  EXPECT_THAT(
      [&] { Identify(fit, {}, o); },
      ThrowsMessage<InputError>(StrEq(
          "IdentificationOptions::max_delay = 100. Violated constraint: 0 <= max_delay <= 64")));
  o.max_delay = 0;
  o.initial = PlantParameters{};  // no creep element
  o.num_creep = 2;
  EXPECT_THAT(
      [&] { Identify(fit, {}, o); },
      ThrowsMessage<InputError>(StrEq("IdentificationOptions::num_creep = 2. Violated constraint: "
                                      "num_creep = 0, the initial model's creep elements")));
  o.initial.reset();
  o.num_creep = 0;
  EXPECT_THAT([&] { Identify({}, {}, o); },
              ThrowsMessage<InputError>(HasSubstr("no fitting records")));
  EXPECT_THAT([] { ParseStructure("full", "--structure"); },
              ThrowsMessage<InputError>(
                  HasSubstr("--structure 'full': expected armax, dynamics, hysteresis or joint")));
}

TEST(GreyBoxTest, ArmaxStructureWritesContinuousDynamics) {
  const std::string dir = PIEZOTUNE_SOURCE_DIR "/data/";
  const std::vector<Record> fit = {ReadRecord(dir + "step_5V_100kHz.csv")};
  IdentificationOptions o;
  o.structure = Structure::kArmax;
  const IdentificationResult r = Identify(fit, {}, o);
  ASSERT_TRUE(r.armax && r.armax->continuous.valid);
  EXPECT_NEAR(r.parameters.a, PlantParameters{}.a, 0.01 * PlantParameters{}.a);
  EXPECT_NEAR(r.parameters.b, PlantParameters{}.b, 0.01 * PlantParameters{}.b);
  EXPECT_EQ(r.covariance.names, (std::vector<std::string>{"a", "b", "dp"}));
  EXPECT_GT(r.records.front().simulation.fit_percent, 99.0);
}

// Records with y times this factor: the bundled records' numbers in m read as um.
constexpr double kMicroFactor = 1e-6;

std::vector<Record> Scaled(std::vector<Record> records, double factor) {
  for (Record& r : records)
    for (double& y : r.y) y *= factor;
  return records;
}

// The same fit on y and on 1e-6 y (the bundled numbers read as um).
TEST(GreyBoxTest, RelativeStandardErrorsDoNotDependOnTheLengthUnit) {
  const std::string dir = PIEZOTUNE_SOURCE_DIR "/data/";
  const std::vector<Record> fit = {ReadRecord(dir + "step_5V_100kHz.csv"),
                                   ReadRecord(dir + "sine_10V_0.1Hz.csv"),
                                   ReadRecord(dir + "sine_10V_1Hz.csv")};
  const IdentificationResult r = Identify(fit, {}, IdentificationOptions{});
  const IdentificationResult small =
      Identify(Scaled(fit, kMicroFactor), {}, IdentificationOptions{});
  testing::ExpectEstimatesEquivariant(r, small, kMicroFactor);
}

TEST(GreyBoxTest, ArmaxRelativeStandardErrorsDoNotDependOnTheLengthUnit) {
  const std::string dir = PIEZOTUNE_SOURCE_DIR "/data/";
  const std::vector<Record> fit = {ReadRecord(dir + "step_5V_100kHz.csv"),
                                   ReadRecord(dir + "sine_10V_1Hz.csv")};
  IdentificationOptions o;
  o.structure = Structure::kArmax;
  for (const std::vector<Record>& records :
       {std::vector<Record>{fit[0]}, std::vector<Record>{fit[1]}}) {
    const IdentificationResult r = Identify(records, {}, o);
    const IdentificationResult small = Identify(Scaled(records, kMicroFactor), {}, o);
    ASSERT_TRUE(r.armax && small.armax);
    testing::ExpectEstimatesEquivariant(r, small, kMicroFactor);
    // The polynomial coefficients: b in m/V, a and c dimensionless.
    const ArmaxResult &a = *r.armax, &b = *small.armax;
    ASSERT_EQ(a.std_errors.size(), b.std_errors.size());
    for (std::size_t i = 0; i < a.names.size(); ++i) {
      const bool length = a.names[i].starts_with("b");
      const double value =
          i < a.polynomials.a.size() ? a.polynomials.a[i]
          : length                   ? a.polynomials.b[i - a.polynomials.a.size()]
                   : a.polynomials.c[i - a.polynomials.a.size() - a.polynomials.b.size()];
      const double relative = a.std_errors[i] / std::abs(value);
      const double relative_small =
          b.std_errors[i] / (std::abs(value) * (length ? kMicroFactor : 1.0));
      EXPECT_NEAR(relative_small / relative, 1.0, testing::kEquivariantErrorTolerance)
          << records.front().file << " " << a.names[i] << ": " << 100.0 * relative << "% against "
          << 100.0 * relative_small << "%";
    }
  }
}

}  // namespace
}  // namespace piezotune::identification
