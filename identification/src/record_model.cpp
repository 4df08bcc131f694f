#include "piezotune/identification/record_model.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <stdexcept>
#include <string>

#include "piezotune/error.hpp"
#include "piezotune/model/bouc_wen.hpp"

namespace piezotune::identification {

std::vector<double> PlantInput(const Record& record, const VoltageRange& saturation, int delay) {
  if (delay < 0 || delay > kMaxInputDelay)
    throw InputError("RecordState::delay = " + std::to_string(delay) +
                     ". Violated constraint: 0 <= delay <= " + std::to_string(kMaxInputDelay));
  const std::size_t n = record.u.size();
  std::vector<double> v(n);
  const auto d = static_cast<std::size_t>(delay);
  for (std::size_t k = 0; k < n; ++k) {
    const double u = k >= d ? record.u[k - d] : (n > 0 ? record.u[0] : 0.0);
    v[k] = saturation.clamp(u);
  }
  return v;
}

std::vector<double> SimulateRecord(const PlantParameters& parameters, const RecordState& state,
                                   const Record& record) {
  const auto c = PlantCoefficients<double>::FromParameters(parameters);
  const std::vector<double> v = PlantInput(record, parameters.U, state.delay);
  std::vector<double> y_hat;
  y_hat.reserve(v.size());
  ModelDeflection(c, record.sample_time, record.intersample, v, state.h0,
                  std::back_inserter(y_hat));
  for (double& y : y_hat) y += state.offset;
  return y_hat;
}

DiscreteTransfer DiscreteTransferOf(const PlantParameters& parameters, double sample_time,
                                    Intersample intersample) {
  const DiscretePlant<double> plant(PlantCoefficients<double>::FromParameters(parameters),
                                    sample_time, intersample);
  const PlantUpdate<double>& u = plant.update();
  const int n = u.n;
  Eigen::MatrixXd phi(n, n);
  Eigen::VectorXd gamma_v(n), gamma_h(n), ramp_v(n), ramp_h(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) phi(i, j) = u.phi[i * kMaxLinearStates + j];
    gamma_v(i) = u.gamma_v[i];
    gamma_h(i) = u.gamma_h[i];
    ramp_v(i) = plant.ramp_v()[i];
    ramp_h(i) = plant.ramp_h()[i];
  }
  // Faddeev-LeVerrier: det(zI - Phi) = z^n + alpha_1 z^n-1 + ..., adj(zI - Phi) =
  // sum_j M_j z^n-1-j with M_0 = I, M_j = Phi M_j-1 + alpha_j I, alpha_j+1 = -tr(Phi M_j)/(j+1).
  DiscreteTransfer t;
  t.alpha.assign(n, 0.0);
  t.beta_v.assign(n, 0.0);
  t.beta_h.assign(n, 0.0);
  t.ramp_v.assign(n, 0.0);
  t.ramp_h.assign(n, 0.0);
  const Eigen::MatrixXd identity = Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd m = identity;
  for (int j = 0; j < n; ++j) {
    if (j > 0) m = phi * m + t.alpha[j - 1] * identity;
    t.beta_v[j] = (m * gamma_v)(0);
    t.beta_h[j] = (m * gamma_h)(0);
    t.ramp_v[j] = (m * ramp_v)(0);
    t.ramp_h[j] = (m * ramp_h)(0);
    t.alpha[j] = -(phi * m).trace() / static_cast<double>(j + 1);
  }
  return t;
}

std::vector<double> PredictRecordOneStep(const PlantParameters& parameters,
                                         const RecordState& state, const Record& record) {
  const std::vector<double> v = PlantInput(record, parameters.U, state.delay);
  const std::size_t count = v.size();
  std::vector<double> y_hat(count);
  if (count == 0) return y_hat;

  const PlantCoefficients<double> c = PlantCoefficients<double>::FromParameters(parameters);
  const DiscreteTransfer transfer =
      DiscreteTransferOf(parameters, record.sample_time, record.intersample);
  const int n = static_cast<int>(transfer.alpha.size());
  const std::vector<double>& beta_v = transfer.beta_v;
  const std::vector<double>& beta_h = transfer.beta_h;

  // Bouc-Wen state once the input has reached each sample's v, from the input alone.
  std::vector<double> h(count);
  double h_prev = state.h0, v_prev = v.front();
  const BoucWenBranches<double> branches = MakeBoucWenBranches(c.A, c.B, c.C);
  for (std::size_t k = 0; k < count; ++k) {
    h_prev = BoucWenJump(h_prev, v[k] - v_prev, branches);
    v_prev = v[k];
    h[k] = h_prev;
  }
  const PlantState<double> rest = RestState(c, v.front(), state.h0);
  auto past_x = [&](std::ptrdiff_t k) { return k >= 0 ? record.y[k] - state.offset : rest.q[0]; };
  auto past_v = [&](std::ptrdiff_t k) { return k >= 0 ? v[k] : v.front(); };
  auto past_h = [&](std::ptrdiff_t k) { return k >= 0 ? h[k] : state.h0; };
  for (std::size_t k = 0; k < count; ++k) {
    const auto kk = static_cast<std::ptrdiff_t>(k);
    double x = 0.0;
    for (int i = 1; i <= n; ++i) x -= transfer.alpha[i - 1] * past_x(kk - i);
    for (int j = 0; j < n; ++j) {
      x += beta_v[j] * past_v(kk - 1 - j) + beta_h[j] * past_h(kk - 1 - j);
      if (record.intersample == Intersample::kFoh)
        x += transfer.ramp_v[j] * (past_v(kk - j) - past_v(kk - 1 - j)) +
             transfer.ramp_h[j] * (past_h(kk - j) - past_h(kk - 1 - j));
    }
    y_hat[k] = x + state.offset;
  }
  return y_hat;
}

}  // namespace piezotune::identification
