#pragma once
// Internal: one output-error least-squares problem in Ceres (grey_box.hpp). Unknowns,
// in this order: the plant's (parameterization.hpp), then offset and h0 of each record,
// each a parameter block of size 1 (held ones are constant blocks). Residuals per record:
// (y_k - x_k - offset) / L, x_k from DiscretePlant<Jet> via ModelDeflection, L the length
// unit of the records (LengthUnit, parameterization.hpp), also that of offset and h0.

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "piezotune/identification/parameterization.hpp"
#include "piezotune/identification/record_model.hpp"

namespace piezotune::identification {

// Output iterator for PlantResponse: writes (x_k + offset - y_k) * inverse_unit for the
// samples from `skip` on (Record::scored_from), drops the ones before.
template <typename T>
class ResidualWriter {
 public:
  ResidualWriter(T* residual, const double* y, const T* offset, double inverse_unit,
                 std::size_t skip)
      : residual_(residual), y_(y), offset_(offset), inverse_unit_(inverse_unit), skip_(skip) {}
  ResidualWriter& operator*() { return *this; }
  ResidualWriter& operator++() {
    ++y_;
    if (skip_ > 0)
      --skip_;
    else
      ++residual_;
    return *this;
  }
  ResidualWriter operator++(int) {
    ResidualWriter old = *this;
    ++*this;
    return old;
  }
  ResidualWriter& operator=(const T& x) {
    if (skip_ == 0) *residual_ = (x + *offset_ - T(*y_)) * inverse_unit_;
    return *this;
  }

 private:
  T* residual_;
  const double* y_;
  const T* offset_;
  double inverse_unit_;
  std::size_t skip_;
};

// Cost functor of one record: blocks [plant 0 .. P-1, offset, h0], each of size 1.
struct OutputErrorResidual {
  const PlantParameterization* map;
  const std::vector<double>* input;  // v_k with the delay, saturated
  const std::vector<double>* output;
  std::size_t scored_from;  // Record::scored_from
  double sample_time;
  Intersample intersample;
  double length_unit;  // [m]

  template <typename T>
  bool operator()(T const* const* blocks, T* residuals) const {
    const int p = map->size();
    const PlantCoefficients<T> c = map->Coefficients(blocks);
    const T offset = blocks[p][0] * length_unit;
    const T h0 = blocks[p + 1][0] * length_unit;
    ModelDeflection(
        c, sample_time, intersample, *input, h0,
        ResidualWriter<T>(residuals, output->data(), &offset, 1.0 / length_unit, scored_from));
    return std::isfinite(ScalarValue(residuals[input->size() - scored_from - 1]));
  }
};

inline constexpr int kOutputErrorStride = 8;  // Jet width: the 6 plant unknowns + offset + h0

class OutputErrorFit {
 public:
  OutputErrorFit(const PlantParameters& start, const std::vector<RecordState>& states,
                 bool c_within_fixed_b, std::span<const Record> records, int delay);
  OutputErrorFit(const OutputErrorFit&) = delete;
  OutputErrorFit& operator=(const OutputErrorFit&) = delete;

  int num_unknowns() const { return static_cast<int>(theta_.size()); }
  int plant_size() const { return map_.size(); }
  std::size_t num_residuals() const { return num_residuals_; }
  const std::string& name(int unknown) const { return names_[unknown]; }
  double length_unit() const { return length_unit_; }  // [m] of residuals, offsets and h0

  void SetFree(const std::vector<bool>& free);
  ceres::Solver::Summary Solve(int max_iterations);

  PlantParameters parameters() const;
  std::vector<RecordState> states() const;
  std::vector<double> SiValues() const;  // every unknown in SI, solver order
  static std::vector<double> SiValuesOf(const PlantParameters& p,
                                        const std::vector<RecordState>& states);

  // d residual / d theta at the current point, dense, columns in the order of `unknowns`;
  // rows record by record. `residuals`, when given, receives the residuals.
  Eigen::MatrixXd Jacobian(const std::vector<int>& unknowns, Eigen::VectorXd* residuals = nullptr);
  // Long-run covariance of the score g_k = J_k' r_k, summed over the records:
  //   S = sum_r sum_{|l| <= L_r} (1 - |l|/(L_r + 1)) sum_k g_k g_k+l'   (Bartlett, Newey-West)
  // with L_r = ceil(sqrt(N_r)). For white residuals S = sigma^2 J'J, and the sandwich
  // (J'J)^-1 S (J'J)^-1 is the usual sigma^2 (J'J)^-1; for correlated residuals (model
  // error, or a quantised output that stays within one step for tens of samples near
  // the turning points of a slow sine) it is the covariance that holds.
  Eigen::MatrixXd ScoreCovariance(const Eigen::MatrixXd& jacobian,
                                  const Eigen::VectorXd& residuals) const;
  // d SI / d theta over all unknowns (square).
  Eigen::MatrixXd SiJacobian() const;
  // (J^T J)^-1 over `unknowns` by EquilibratedInverse (covariance.hpp), the other unknowns
  // held (a conditional covariance). False when it cannot be computed.
  bool Covariance(const std::vector<int>& unknowns, Eigen::MatrixXd& out);

 private:
  PlantParameterization map_;
  std::vector<double> theta_;
  std::vector<std::vector<double>> inputs_;
  std::vector<std::string> names_;
  std::vector<bool> free_;
  int delay_ = 0;
  double length_unit_ = kLengthScale;
  std::size_t num_residuals_ = 0;
  std::vector<std::size_t> record_sizes_;
  std::unique_ptr<ceres::Problem> problem_;
};

}  // namespace piezotune::identification
