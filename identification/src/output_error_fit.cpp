#include "piezotune/internal/identification/output_error_fit.hpp"

#include <algorithm>
#include <cmath>

#include "piezotune/internal/identification/covariance.hpp"

namespace piezotune::identification {

namespace {

// Stops when the cost changes by less than this fraction in one step; the fits reach
// the noise floor long before, so tighter values only spend iterations.
constexpr double kFunctionTolerance = 1e-10;
constexpr double kParameterTolerance = 1e-10;
constexpr double kGradientTolerance = 1e-12;
// Pseudo-inverse cut of the covariance (Ceres' default for ceres::Covariance); the rank was
// tested on the same column-scaled matrix before (FindUnidentifiable), so nothing is cut
// in practice.
constexpr double kCovarianceReciprocalCondition = 1e-14;

}  // namespace

OutputErrorFit::OutputErrorFit(const PlantParameters& start, const std::vector<RecordState>& states,
                               bool c_within_fixed_b, std::span<const Record> records, int delay)
    : map_(start, c_within_fixed_b), delay_(delay), length_unit_(LengthUnit(records)) {
  const int p = map_.size();
  theta_ = map_.ToInternal(start);
  names_ = PlantUnknownNames(start.num_creep());
  for (std::size_t r = 0; r < records.size(); ++r) {
    theta_.push_back(states[r].offset / length_unit_);
    theta_.push_back(states[r].h0 / length_unit_);
    names_.push_back("offset[" + std::to_string(r) + "]");
    names_.push_back("h0[" + std::to_string(r) + "]");
  }
  free_.assign(theta_.size(), true);
  inputs_.reserve(records.size());
  for (const Record& r : records) inputs_.push_back(PlantInput(r, start.U, delay));
  problem_ = std::make_unique<ceres::Problem>();
  for (std::size_t r = 0; r < records.size(); ++r) {
    auto* cost = new ceres::DynamicAutoDiffCostFunction<OutputErrorResidual, kOutputErrorStride>(
        new OutputErrorResidual{&map_, &inputs_[r], &records[r].y, records[r].scored_from,
                                records[r].sample_time, records[r].intersample, length_unit_});
    std::vector<double*> blocks;
    for (int i = 0; i < p; ++i) blocks.push_back(&theta_[i]);
    blocks.push_back(&theta_[p + 2 * r]);
    blocks.push_back(&theta_[p + 2 * r + 1]);
    for (std::size_t i = 0; i < blocks.size(); ++i) cost->AddParameterBlock(1);
    cost->SetNumResiduals(static_cast<int>(records[r].scored_size()));
    problem_->AddResidualBlock(cost, nullptr, blocks);
    num_residuals_ += records[r].scored_size();
    record_sizes_.push_back(records[r].scored_size());
  }
}

void OutputErrorFit::SetFree(const std::vector<bool>& free) {
  free_ = free;
  for (std::size_t u = 0; u < theta_.size(); ++u) {
    if (free[u])
      problem_->SetParameterBlockVariable(&theta_[u]);
    else
      problem_->SetParameterBlockConstant(&theta_[u]);
  }
}

ceres::Solver::Summary OutputErrorFit::Solve(int max_iterations) {
  ceres::Solver::Options o;
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = max_iterations;
  o.function_tolerance = kFunctionTolerance;
  o.parameter_tolerance = kParameterTolerance;
  o.gradient_tolerance = kGradientTolerance;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.num_threads = 1;  // the cost sum in a fixed order: the same result on any machine
  ceres::Solver::Summary summary;
  ceres::Solve(o, problem_.get(), &summary);
  return summary;
}

PlantParameters OutputErrorFit::parameters() const {
  return map_.ToParameters(std::vector<double>(theta_.begin(), theta_.begin() + map_.size()));
}

std::vector<RecordState> OutputErrorFit::states() const {
  std::vector<RecordState> out;
  for (std::size_t i = map_.size(); i + 1 < theta_.size(); i += 2)
    out.push_back({theta_[i] * length_unit_, theta_[i + 1] * length_unit_, delay_});
  return out;
}

std::vector<double> OutputErrorFit::SiValuesOf(const PlantParameters& p,
                                               const std::vector<RecordState>& states) {
  std::vector<double> v = {p.a, p.b, p.dp, p.A, p.B, p.C};
  for (const auto& c : p.creep) {
    v.push_back(c.tau);
    v.push_back(c.k);
  }
  for (const auto& s : states) {
    v.push_back(s.offset);
    v.push_back(s.h0);
  }
  return v;
}

std::vector<double> OutputErrorFit::SiValues() const { return SiValuesOf(parameters(), states()); }

Eigen::MatrixXd OutputErrorFit::Jacobian(const std::vector<int>& unknowns,
                                         Eigen::VectorXd* residuals) {
  ceres::Problem::EvaluateOptions eo;
  for (int u : unknowns) eo.parameter_blocks.push_back(&theta_[u]);
  eo.apply_loss_function = false;
  eo.num_threads = 1;
  ceres::CRSMatrix crs;
  double cost = 0.0;
  std::vector<double> values;
  problem_->Evaluate(eo, &cost, residuals ? &values : nullptr, nullptr, &crs);
  if (residuals)
    *residuals =
        Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int i = crs.rows[r]; i < crs.rows[r + 1]; ++i) j(r, crs.cols[i]) = crs.values[i];
  return j;
}

Eigen::MatrixXd OutputErrorFit::ScoreCovariance(const Eigen::MatrixXd& jacobian,
                                                const Eigen::VectorXd& residuals) const {
  const Eigen::Index m = jacobian.cols();
  Eigen::MatrixXd s = Eigen::MatrixXd::Zero(m, m);
  Eigen::Index start = 0;
  for (std::size_t size : record_sizes_) {
    const auto n = static_cast<Eigen::Index>(size);
    const auto bandwidth = static_cast<Eigen::Index>(std::ceil(std::sqrt(static_cast<double>(n))));
    // Bartlett weights as overlapping window sums: every pair k, k+l (l <= L) lies in
    // L + 1 - l of the windows [j, j + L], j = -L .. n-1, so
    //   S_r = 1/(L+1) sum_j B_j B_j',  B_j = sum_{k in [j, j+L]} g_k   (O(n m^2)).
    Eigen::VectorXd window = Eigen::VectorXd::Zero(m);
    auto score = [&](Eigen::Index k) -> Eigen::VectorXd {
      return jacobian.row(start + k).transpose() * residuals(start + k);
    };
    window = score(0);  // B_-L: the window [-L, 0] holds g_0 only
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(m, m);
    for (Eigen::Index j = -bandwidth; j < n; ++j) {
      // window = B_j = sum of g_k over [max(j, 0), min(j + L, n - 1)]
      sum.selfadjointView<Eigen::Lower>().rankUpdate(window);
      if (j >= 0) window -= score(j);
      if (j + bandwidth + 1 < n) window += score(j + bandwidth + 1);
    }
    const Eigen::MatrixXd full = sum.selfadjointView<Eigen::Lower>();
    s += full / static_cast<double>(bandwidth + 1);
    start += n;
  }
  return s;
}

Eigen::MatrixXd OutputErrorFit::SiJacobian() const {
  const int n = num_unknowns(), p = map_.size();
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(n, n);
  g.topLeftCorner(p, p) = map_.Jacobian(std::vector<double>(theta_.begin(), theta_.begin() + p));
  for (int u = p; u < n; ++u) g(u, u) = length_unit_;
  return g;
}

bool OutputErrorFit::Covariance(const std::vector<int>& unknowns, Eigen::MatrixXd& out) {
  if (unknowns.empty()) return false;
  const std::vector<bool> saved = free_;
  std::vector<bool> only(theta_.size(), false);
  for (int u : unknowns) only[u] = true;
  SetFree(only);
  const bool ok = EquilibratedInverse(Jacobian(unknowns), kCovarianceReciprocalCondition, out);
  SetFree(saved);
  return ok;
}

}  // namespace piezotune::identification
