// The output-error problem (internal): Jets through the core's DiscretePlant against
// central differences of the double simulation, and the Bartlett score covariance
// against its direct definition.
#include "piezotune/internal/identification/output_error_fit.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "generated_records.hpp"
#include "piezotune/sim/random.hpp"

namespace piezotune::identification {
namespace {

using testing::GenerateRecord;

TEST(OutputErrorFitTest, AutodiffJacobianMatchesCentralDifferences) {
  PlantParameters p;
  p.creep = {{0.005, 0.3e-6}};
  const Record r =
      GenerateRecord(p, "chirp:amplitude=8,from=10,to=3000,duration=0.01", 1e-5, 0.01, 1);
  const std::vector<RecordState> states = {{1e-7, 2e-6, 0}};
  OutputErrorFit fit(p, states, false, std::span<const Record>(&r, 1), 0);
  std::vector<int> all(fit.num_unknowns());
  std::iota(all.begin(), all.end(), 0);
  const Eigen::MatrixXd jacobian = fit.Jacobian(all);

  const PlantParameterization map(p, false);
  const std::vector<double> theta0 = map.ToInternal(p);
  auto residuals = [&](int unknown, double step) {
    std::vector<double> theta = theta0;
    RecordState s = states[0];
    if (unknown < map.size())
      theta[unknown] += step;
    else if (unknown == map.size())
      s.offset += step * fit.length_unit();
    else
      s.h0 += step * fit.length_unit();
    const std::vector<double> y_hat = SimulateRecord(map.ToParameters(theta), s, r);
    Eigen::VectorXd out(r.size());
    for (std::size_t k = 0; k < r.size(); ++k) out(k) = (y_hat[k] - r.y[k]) / fit.length_unit();
    return out;
  };
  constexpr double kStep = 1e-6;  // in theta: O(1) coordinates
  // Central differences are O(step^2) accurate where the residual is smooth; Bouc-Wen
  // branch switches (h crossing 0 inside a jump) are kinks at isolated samples, hence a
  // norm-wise comparison.
  constexpr double kRelativeTolerance = 1e-5;
  for (int u : all) {
    const Eigen::VectorXd numeric = (residuals(u, kStep) - residuals(u, -kStep)) / (2 * kStep);
    ASSERT_GT(numeric.norm(), 0.0) << fit.name(u);
    EXPECT_LT((jacobian.col(u) - numeric).norm(), kRelativeTolerance * numeric.norm())
        << fit.name(u);
  }
}

TEST(OutputErrorFitTest, ScoreCovarianceIsTheBartlettSum) {
  const PlantParameters p;
  const std::vector<Record> records = {
      GenerateRecord(p, "sine:amplitude=1,frequency=5", 1e-3, 0.4, 1),
      GenerateRecord(p, "sine:amplitude=1,frequency=5", 1e-3, 0.17, 2)};
  OutputErrorFit fit(p, std::vector<RecordState>(2), false, records, 0);
  const auto n = static_cast<Eigen::Index>(records[0].size() + records[1].size());
  constexpr int kColumns = 3;
  Random random(5);
  Eigen::MatrixXd j(n, kColumns);
  Eigen::VectorXd r(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    for (int c = 0; c < kColumns; ++c) j(k, c) = random.Normal();
    r(k) = random.Normal() + (k > 0 ? 0.5 * r(k - 1) : 0.0);  // correlated
  }
  Eigen::MatrixXd direct = Eigen::MatrixXd::Zero(kColumns, kColumns);
  Eigen::Index start = 0;
  for (const Record& rec : records) {
    const auto size = static_cast<Eigen::Index>(rec.size());
    const auto bandwidth =
        static_cast<Eigen::Index>(std::ceil(std::sqrt(static_cast<double>(size))));
    for (Eigen::Index a = 0; a < size; ++a)
      for (Eigen::Index b = 0; b < size; ++b) {
        const Eigen::Index lag = std::abs(a - b);
        if (lag > bandwidth) continue;
        const double w = 1.0 - static_cast<double>(lag) / static_cast<double>(bandwidth + 1);
        direct +=
            w * (j.row(start + a).transpose() * r(start + a)) * (j.row(start + b) * r(start + b));
      }
    start += size;
  }
  const Eigen::MatrixXd windowed = fit.ScoreCovariance(j, r);
  EXPECT_LT((windowed - direct).norm(), 1e-9 * direct.norm());
}

}  // namespace
}  // namespace piezotune::identification
