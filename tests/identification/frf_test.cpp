// The Welch H1 estimate (frf.hpp): exact on a closed-form system, within 1 dB and 5 deg of
// the exact ZOH response on a noisy multisine record of the paper's plant, the model's
// linear response against the continuous one, and the misfit flag on a second mode.
#include "piezotune/identification/frf.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <tuple>

#include "generated_records.hpp"
#include "piezotune/error.hpp"
#include "piezotune/identification/record_model.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/sim/random.hpp"

namespace piezotune::identification {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

constexpr double kPi = std::numbers::pi;

PlantParameters PaperPlant(double hysteresis_a) {
  PlantParameters p =
      ReadModelFile(std::string(PIEZOTUNE_SOURCE_DIR) + "/data/paper_model.json").parameters;
  p.A = hysteresis_a;
  return p;
}

Record UniformRecord(std::size_t n, double sample_time) {
  Record r;
  r.file = "memory.csv";
  r.sample_time = sample_time;
  for (std::size_t k = 0; k < n; ++k) r.t.push_back(static_cast<double>(k) * sample_time);
  r.u.assign(n, 0.0);
  r.y.assign(n, 0.0);
  return r;
}

// y_k = 0.5 u_k + 0.3 u_k-2 on an input of tones on every 8th bin of the segment: each
// segment holds whole periods, the Hann window spreads a tone over its bin and the two
// next to it only, so at the tones H1 is the FIR's response, exactly.
TEST(FrfTest, AnFirSystemIsEstimatedExactlyAtItsTones) {
  const std::size_t length = 256, n = 4 * length;
  const double ts = 1e-3;
  Record r = UniformRecord(n, ts);
  auto input = [&](double k) {
    double u = 0.0;
    for (int tone = 8; tone < 128; tone += 8)
      u += std::cos(2.0 * kPi * tone * k / static_cast<double>(length) + 0.1 * tone);
    return u;
  };
  for (std::size_t k = 0; k < n; ++k) {
    const double kk = static_cast<double>(k);
    r.u[k] = input(kk);
    r.y[k] = 0.5 * input(kk) + 0.3 * input(kk - 2.0);
  }
  FrfOptions options;
  options.resolution = 1.0 / (static_cast<double>(length) * ts);
  const FrfPlan plan = PlanFrf(r, options);
  ASSERT_EQ(plan.segment_length, length);
  EXPECT_EQ(plan.averages, 7);
  const FrfEstimate e = EstimateFrf(r.u, r.y, plan);
  int tones = 0;
  for (std::size_t b = 0; b < e.frequency.size(); ++b) {
    const std::size_t bin = plan.first_bin + b;
    if (bin % 8 != 0 || bin >= 128) continue;
    ++tones;
    const std::complex<double> exact =
        0.5 + 0.3 * std::polar(1.0, -2.0 * 2.0 * kPi * e.frequency[b] * ts);
    EXPECT_NEAR(std::abs(e.response[b] - exact), 0.0, 1e-9) << e.frequency[b] << " Hz";
    EXPECT_NEAR(e.coherence[b], 1.0, 1e-9) << e.frequency[b] << " Hz";
  }
  EXPECT_EQ(tones, 15);
}

// The exact ZOH response of a(d^2x/dt^2) + b dx/dt + x = dp v, far below the sample rate,
// is the continuous one times the hold's (1 - e^-sTs)/(sTs), within the aliased terms.
TEST(FrfTest, TheLinearResponseIsTheHeldContinuousOne) {
  const PlantParameters p = PaperPlant(1e-15);
  const double ts = 2e-5;
  const std::vector<double> frequency = {10.0, 100.0, 1000.0};
  const auto h = LinearResponse(p, ts, Intersample::kZoh, 0, frequency);
  const auto delayed = LinearResponse(p, ts, Intersample::kZoh, 3, frequency);
  for (std::size_t k = 0; k < frequency.size(); ++k) {
    const std::complex<double> s(0.0, 2.0 * kPi * frequency[k]);
    const std::complex<double> held = (1.0 - std::exp(-s * ts)) / (s * ts);
    const std::complex<double> continuous = p.dp / (p.a * s * s + p.b * s + 1.0) * held;
    constexpr double kAliasing = 1e-3;  // relative: |H(j 2 pi (f + 1/Ts))| / |H(j 2 pi f)|
    EXPECT_NEAR(std::abs(h[k] / continuous - 1.0), 0.0, kAliasing) << frequency[k] << " Hz";
    EXPECT_NEAR(std::abs(delayed[k] / (h[k] * std::exp(-3.0 * s * ts)) - 1.0), 0.0, 1e-12);
  }
}

// The Done-when record: data/paper_model.json with negligible hysteresis, a 5 V multisine
// from 10 Hz to 1 kHz at 50 kHz for 2 s, 20 nm sensor noise.
Record CleanMultisine(const PlantParameters& plant) {
  return testing::GenerateRecord(plant, "multisine:amplitude=5,from=10,to=1000,points=60", 2e-5,
                                 2.0, 7, MeasurementModel{0.0, testing::kPaperNoise, 0});
}

FrfOptions Band(double from, double to) {
  FrfOptions o;
  o.from = from;
  o.to = to;
  return o;
}

TEST(FrfTest, AMultisineRecordMatchesTheExactZohResponseWhereCoherent) {
  const PlantParameters plant = PaperPlant(1e-15);
  const Record r = CleanMultisine(plant);
  const FrfPlan plan = PlanFrf(r, Band(10.0, 1000.0));
  EXPECT_DOUBLE_EQ(plan.resolution, 5.0);  // half the band's lower edge
  EXPECT_EQ(plan.averages, 19);
  const FrfEstimate e = EstimateFrf(r.u, r.y, plan);
  const auto exact = LinearResponse(plant, plan.sample_time, Intersample::kZoh, 0, e.frequency);
  constexpr double kMagnitudeToleranceDb = 1.0, kPhaseToleranceDeg = 5.0;  // the issue's
  int coherent = 0;
  double worst_db = 0.0, worst_deg = 0.0;
  for (std::size_t k = 0; k < e.frequency.size(); ++k) {
    if (!(e.coherence[k] > kCoherentThreshold)) continue;
    ++coherent;
    const std::complex<double> ratio = e.response[k] / exact[k];
    worst_db = std::max(worst_db, std::abs(20.0 * std::log10(std::abs(ratio))));
    worst_deg = std::max(worst_deg, std::abs(std::arg(ratio)) * 180.0 / kPi);
  }
  EXPECT_GE(coherent, 10);
  EXPECT_LE(worst_db, kMagnitudeToleranceDb);
  EXPECT_LE(worst_deg, kPhaseToleranceDeg);
  std::cout << coherent << " coherent points of " << e.frequency.size() << ", max " << worst_db
            << " dB, " << worst_deg << " deg\n";
  const FrfModelCheck check = CheckFrfAgainstModel(plant, 0, r, plan, e);
  EXPECT_FALSE(check.misfit) << check.warning;
  EXPECT_EQ(check.warning, "");
  EXPECT_TRUE(IsBroadband(e));
}

// The worst |dB| and |deg| of an estimate against the exact ZOH response where coherent.
struct Agreement {
  int coherent = 0;
  double worst_db = 0.0, worst_deg = 0.0;
};
Agreement AgainstExact(const FrfEstimate& e, const std::vector<std::complex<double>>& exact) {
  Agreement a;
  for (std::size_t k = 0; k < e.frequency.size(); ++k) {
    if (!(e.coherence[k] > kCoherentThreshold)) continue;
    ++a.coherent;
    const std::complex<double> ratio = e.response[k] / exact[k];
    a.worst_db = std::max(a.worst_db, std::abs(20.0 * std::log10(std::abs(ratio))));
    a.worst_deg = std::max(a.worst_deg, std::abs(std::arg(ratio)) * 180.0 / kPi);
  }
  return a;
}

// A white-noise record (a 2 V Gaussian input held per sample, 50 kHz, 1 s) and a chirp
// record (5 V, 10 Hz-1 kHz, 2 s) of the same plant, 20 nm sensor noise: the other two
// kinds of broadband record, within the same 1 dB and 5 deg where coherent.
TEST(FrfTest, NoiseAndChirpRecordsMatchTheExactZohResponseWhereCoherent) {
  const PlantParameters plant = PaperPlant(1e-15);
  const double ts = 2e-5;
  Record noise = UniformRecord(50000, ts);
  Random random(11);
  std::vector<double> sensor(noise.t.size());
  for (std::size_t k = 0; k < noise.t.size(); ++k) {
    noise.u[k] = 2.0 * random.Normal();
    sensor[k] = testing::kPaperNoise * random.Normal();
  }
  noise.y = SimulateRecord(plant, RecordState{}, noise);
  for (std::size_t k = 0; k < noise.y.size(); ++k) noise.y[k] += sensor[k];
  const Record chirp =
      testing::GenerateRecord(plant, "chirp:amplitude=5,from=10,to=1000,duration=2", ts, 2.0, 7,
                              MeasurementModel{0.0, testing::kPaperNoise, 0});
  using Case = std::tuple<const char*, const Record*, FrfOptions>;
  for (const auto& [what, record, band] :
       {Case{"noise", &noise, Band(100.0, 5000.0)}, Case{"chirp", &chirp, Band(20.0, 1000.0)}}) {
    const FrfPlan plan = PlanFrf(*record, band);
    const FrfEstimate e = EstimateFrf(record->u, record->y, plan);
    const Agreement a =
        AgainstExact(e, LinearResponse(plant, ts, Intersample::kZoh, 0, e.frequency));
    EXPECT_GE(a.coherent, 10) << what;
    EXPECT_LE(a.worst_db, 1.0) << what;
    EXPECT_LE(a.worst_deg, 5.0) << what;
    std::cout << what << ": " << a.coherent << " coherent points of " << e.frequency.size()
              << ", max " << a.worst_db << " dB, " << a.worst_deg << " deg\n";
  }
}

// The same record with a second mode at 1.7 kHz added to the output: the single-mode
// model's FRF misses it, and the flag says where.
TEST(FrfTest, ASecondResonanceIsFlagged) {
  const PlantParameters plant = PaperPlant(1e-15);
  Record r = testing::GenerateRecord(plant, "multisine:amplitude=5,from=10,to=3000,points=120",
                                     2e-5, 2.0, 7, MeasurementModel{0.0, testing::kPaperNoise, 0});
  const FrfReport clean = MeasureFrf(r, Band(10.0, 3000.0), plant, 0);
  ASSERT_TRUE(clean.model);
  EXPECT_FALSE(clean.model->misfit) << clean.model->warning;
  PlantParameters second = plant;
  const double w2 = 2.0 * kPi * 1700.0, zeta2 = 0.02;
  second.a = 1.0 / (w2 * w2);
  second.b = 2.0 * zeta2 / w2;
  second.dp = 0.1 * plant.dp;
  const std::vector<double> extra = SimulateRecord(second, RecordState{}, r);
  for (std::size_t k = 0; k < r.size(); ++k) r.y[k] += extra[k];
  const FrfReport report = MeasureFrf(r, Band(10.0, 3000.0), plant, 0);
  ASSERT_TRUE(report.model);
  EXPECT_TRUE(report.model->misfit);
  EXPECT_GT(report.model->against_simulated.max_magnitude_error_db, kMisfitMagnitudeDb);
  EXPECT_NEAR(report.model->against_simulated.max_magnitude_error_frequency, 1700.0, 100.0);
  EXPECT_THAT(report.model->warning, HasSubstr("a second mode or a delay the model lacks?"));
  std::cout << report.model->warning << "\n";
}

// Without a band, a long record's segments stop at kMaxDefaultSegment samples (a validate
// of ten million rows would otherwise take spectra of four million).
TEST(FrfTest, TheDefaultSegmentOfALongRecordIsCapped) {
  Record r = UniformRecord(400000, 1e-3);
  for (std::size_t k = 0; k < r.size(); ++k) r.u[k] = std::sin(0.3 * static_cast<double>(k));
  const FrfPlan plan = PlanFrf(r, FrfOptions{});
  EXPECT_EQ(plan.segment_length, kMaxDefaultSegment);
  EXPECT_EQ(plan.averages, 11);
  EXPECT_EQ(plan.first_bin, 1u);
  EXPECT_EQ(plan.last_bin, kMaxDefaultSegment / 2 - 1);
}

TEST(FrfTest, BadRecordsAndBandsAreRefusedNamingTheField) {
  Record r = UniformRecord(1000, 1e-3);
  for (std::size_t k = 0; k < r.size(); ++k) r.u[k] = std::sin(0.3 * static_cast<double>(k));
  EXPECT_THAT([&] { PlanFrf(r, Band(1.0, 500.0)); },
              ThrowsMessage<InputError>(HasSubstr(
                  "FrfOptions::to = 500. Violated constraint: to < 500 Hz, the Nyquist frequency "
                  "of memory.csv (Ts = 0.001 s): the record is too slow for the band")));
  FrfOptions fine;
  fine.resolution = 0.5;
  EXPECT_THAT([&] { PlanFrf(r, fine); },
              ThrowsMessage<InputError>(HasSubstr(
                  "FrfOptions::resolution = 0.5. Violated constraint: resolution >= 2.5 Hz for "
                  "at least 4 averages of 50 % overlapping segments in memory.csv (1 s): the "
                  "record is too short")));
  EXPECT_THAT([&] { PlanFrf(r, Band(1.0, 100.0)); },
              ThrowsMessage<InputError>(HasSubstr("FrfOptions::from = 1. Violated constraint: "
                                                  "from >= 2.5 Hz, the finest resolution")));
  Record constant = UniformRecord(1000, 1e-3);
  EXPECT_THAT([&] { PlanFrf(constant, FrfOptions{}); },
              ThrowsMessage<InputError>(
                  HasSubstr("memory.csv: the input is constant: the FRF needs an input")));
  r.t[500] += 0.5e-3;
  EXPECT_THAT([&] { PlanFrf(r, FrfOptions{}); },
              ThrowsMessage<InputError>(HasSubstr("memory.csv: t[500]: sampling not uniform")));
  EXPECT_THAT(
      [&] { PlanFrf(UniformRecord(1, 1e-3), FrfOptions{}); },
      ThrowsMessage<InputError>(HasSubstr("memory.csv: 1 samples: the FRF needs at least 2")));
}

}  // namespace
}  // namespace piezotune::identification
