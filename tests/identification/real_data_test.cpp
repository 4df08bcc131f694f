// Identification on measured data: the PICMA P-885 stack of data/yan9a (bundled, MIT
// licence; see its README): 40 cycles of a 1 Hz sine, 0..3.6 V, y in um, 200 Hz.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <iostream>

#include "piezotune/identification/grey_box.hpp"
#include "piezotune/identification/split_check.hpp"
#include "unit_equivariance.hpp"

namespace piezotune::identification {
namespace {

using ::testing::HasSubstr;

const char* const kYan9aFile =
    PIEZOTUNE_SOURCE_DIR "/data/yan9a/piezo_yan9a_P885_identification_1Hz.csv";
constexpr double kSplitTime = 20.0;     // [s]: fit on [0, 20), free-run on [20, 40.13]
constexpr double kTargetRmse = 0.6e-6;  // [m] (README: about 0.6 um for Bouc-Wen)
constexpr double kLinearRmseFloor =
    3e-6;  // [m], README: about 3.4 um for the best linear static fit
// README: the output lags the input by about one sample; the cost is smallest at 3 samples
// (15 ms) on top of the model's own sample of ZOH lag, inside this range.
constexpr int kMaxDelay = 5;

Record Slice(const Record& r, double t0, double t1) {
  Record s = r;
  s.t.clear();
  s.u.clear();
  s.y.clear();
  for (std::size_t k = 0; k < r.size(); ++k)
    if (r.t[k] >= t0 && r.t[k] < t1) {
      s.t.push_back(r.t[k]);
      s.u.push_back(r.u[k]);
      s.y.push_back(r.y[k]);
    }
  return s;
}

class Yan9aTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(std::filesystem::exists(kYan9aFile))
        << kYan9aFile << " is bundled with the project";
    CsvOptions csv;
    csv.time_unit = "s";  // the file's header carries no units: t in s, u in V, y in um
    csv.input_unit = "V";
    csv.output_unit = "um";
    full_ = ReadRecord(kYan9aFile, csv);
    first_ = Slice(full_, 0.0, kSplitTime);
    while (full_.t[split_] < kSplitTime) ++split_;
  }
  Record full_, first_;
  std::size_t split_ = 0;
};

TEST_F(Yan9aTest, HysteresisFitOnTheFirstHalfPredictsTheSecondHalf) {
  IdentificationOptions o;
  o.structure = Structure::kHysteresis;
  o.max_delay = kMaxDelay;
  const IdentificationResult r = Identify(std::span<const Record>(&first_, 1), {}, o);
  // Free run from the start of the file with the fitted offset and h0: the last 20 s are
  // a pure prediction from the input.
  const std::vector<double> y_hat = SimulateRecord(r.parameters, r.records.front().state, full_);
  const FitMetrics unseen = ComputeFit(full_.y, y_hat, split_);
  // The best linear static fit y = g u + c on the same first half, scored the same way.
  double su = 0, sy = 0, suu = 0, suy = 0;
  for (std::size_t k = 0; k < first_.size(); ++k) {
    su += first_.u[k];
    sy += first_.y[k];
    suu += first_.u[k] * first_.u[k];
    suy += first_.u[k] * first_.y[k];
  }
  const double n = static_cast<double>(first_.size());
  const double g = (suy - su * sy / n) / (suu - su * su / n), c = (sy - g * su) / n;
  std::vector<double> y_linear(full_.size());
  for (std::size_t k = 0; k < full_.size(); ++k) y_linear[k] = g * full_.u[k] + c;
  const FitMetrics linear = ComputeFit(full_.y, y_linear, split_);
  RecordProperty("unseen_rmse_um", std::to_string(unseen.rmse * 1e6));
  RecordProperty("linear_rmse_um", std::to_string(linear.rmse * 1e6));
  std::cout << "yan9a: Bouc-Wen free-run RMSE on the last 20 s " << unseen.rmse * 1e6 << " um (fit "
            << unseen.fit_percent << "%, max " << unseen.max_error * 1e6 << " um), fitted part "
            << r.records.front().simulation.rmse * 1e6 << " um, delay " << r.delay
            << "; linear static fit " << linear.rmse * 1e6 << " um\n";
  EXPECT_LE(unseen.rmse, kTargetRmse);
  EXPECT_GE(linear.rmse, kLinearRmseFloor);
  EXPECT_GT(r.parameters.B, std::abs(r.parameters.C));
  EXPECT_LT(r.delay, kMaxDelay);  // an interior minimum, not the end of the search
}

TEST_F(Yan9aTest, DynamicsAreNotIdentifiableFromThisFile) {
  IdentificationOptions o;
  o.structure = Structure::kJoint;
  o.max_delay = kMaxDelay;
  const IdentificationResult r = Identify(std::span<const Record>(&first_, 1), {}, o);
  std::cout << "yan9a joint: " << r.identifiability << "\n";
  EXPECT_THAT(r.identifiability, HasSubstr("dynamics not identifiable from these records"));
  EXPECT_THAT(r.not_identifiable, ::testing::IsSupersetOf({"a", "b"}));
  // The hysteresis part is still estimated, with finite standard errors.
  for (const auto& e : r.estimates)
    if (e.name == "dp" || e.name == "A") {
      EXPECT_TRUE(e.identifiable) << e.name;
      EXPECT_TRUE(std::isfinite(e.std_error)) << e.name;
    }
}

// A user who fitted the first and the last 20 s apart found dp 16.8 and 13.8
// um/V with standard errors of 11 % and 1.6 %, and nothing warned. --split-check does.
TEST_F(Yan9aTest, SplitCheckWarnsThatTheHalvesDisagree) {
  IdentificationOptions o;  // joint, as `piezotune identify` by default
  o.max_delay = kMaxDelay;
  const IdentificationResult full = Identify(std::span<const Record>(&full_, 1), {}, o);
  const SplitCheck check = CheckSplit(std::span<const Record>(&full_, 1), o, full);
  std::cout << FormatSplitCheck(check);
  for (const std::string& w : check.warnings) std::cout << "warning: " << w << "\n";
  ASSERT_FALSE(check.warnings.empty());
  int moving = 0;
  for (const SplitParameter& p : check.parameters) moving += p.exceeds ? 1 : 0;
  EXPECT_GE(moving, 1);
  // What the user saw: the delay differs between the halves, and dp by far more than the
  // first half's own interval (its sandwich standard error) would allow.
  EXPECT_NE(check.first_delay, check.second_delay);
  for (const SplitParameter& p : check.parameters)
    if (p.name == "dp") {
      EXPECT_GT(std::abs(p.first - p.second), 3.0 * p.first_std_error);
    }
}

// The file's numbers read as um and as m (a plant 1e6 times larger) gave
// relative standard errors of 33% against 0.045% for dp and 69% against 0.55% for B.
TEST_F(Yan9aTest, RelativeStandardErrorsDoNotDependOnTheLengthUnit) {
  CsvOptions csv;
  csv.time_unit = "s";
  csv.input_unit = "V";
  csv.output_unit = "m";
  const Record metres = ReadRecord(kYan9aFile, csv);
  const IdentificationOptions o;  // joint, as `piezotune identify` by default
  const IdentificationResult um = Identify(std::span<const Record>(&full_, 1), {}, o);
  const IdentificationResult m = Identify(std::span<const Record>(&metres, 1), {}, o);
  for (std::size_t i = 0; i < um.estimates.size() && i < m.estimates.size(); ++i) {
    const ParameterEstimate &a = um.estimates[i], &b = m.estimates[i];
    std::cout << "yan9a " << a.name << ": relative standard error "
              << 100.0 * a.std_error / std::abs(a.value) << "% read as um, "
              << 100.0 * b.std_error / std::abs(b.value) << "% read as m\n";
  }
  testing::ExpectEstimatesEquivariant(um, m, 1e6);
}

}  // namespace
}  // namespace piezotune::identification
