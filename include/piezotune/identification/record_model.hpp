#pragma once
// One recorded experiment as the model sees it (docs/design.md, "Plant" and
// "Identification"). The same conventions serve every fit, the held-out scores and
// `piezotune validate`:
//
// - Rest before the record: the plant was at rest with the record's first input held,
//     v_-1 = sat(u_0),  h_-1 = h0,  c_i = k_i*v_-1,  x = dp*v_-1 - h0 + sum c_i,  x' = 0.
//   A record of `piezotune generate` starts from rest at 0 V with h = 0, which is
//   u_0 = 0 and h0 = 0 here, exactly.
// - Input delay of d samples: the plant receives v_k = sat(u_{k-d}), u_{k<0} = u_0.
// - Output: y_hat_k = x_k + offset, x_k the deflection at t_k (PlantResponse): with the
//   input held over each sample (Record::intersample zoh) y_hat_k depends on v_0 .. v_k-1,
//   with the input linear between samples (foh) on v_0 .. v_k.
//
// The deflection is computed by the core's DiscretePlant<T> and PlantResponse<T>, in
// double here and in ceres::Jet inside the identification's cost functions.

#include <cstddef>
#include <vector>

#include "piezotune/io/csv.hpp"
#include "piezotune/model/discrete_plant.hpp"
#include "piezotune/model/plant_parameters.hpp"
#include "piezotune/sim/measurement.hpp"

namespace piezotune::identification {

inline constexpr int kMaxInputDelay = kMaxMeasurementDelay;  // [samples], the sensor model's limit

// The per-record quantities that are not plant parameters.
struct RecordState {
  double offset = 0.0;  // output offset [m]: y = x + offset
  double h0 = 0.0;      // Bouc-Wen state before the record [m]
  int delay = 0;        // input delay [samples], 0..kMaxInputDelay
};

// The voltage the plant receives at each sample: v_k = clamp(u_{k-delay}, U.min, U.max).
std::vector<double> PlantInput(const Record& record, const VoltageRange& saturation, int delay);

// The rest state described above, for the held input v_rest [V] and Bouc-Wen state h0.
template <typename T>
PlantState<T> RestState(const PlantCoefficients<T>& c, double v_rest, const T& h0) {
  PlantState<T> s;
  const T v = T(v_rest);
  T x = c.dp * v - h0;
  for (int i = 0; i < c.num_creep; ++i) {
    s.q[2 + i] = c.k[i] * v;
    x += s.q[2 + i];
  }
  s.q[0] = x;
  s.q[1] = T(0.0);
  s.h = h0;
  s.v_prev = v;
  return s;
}

// Model deflections x_0 .. x_{N-1} for the plant input v (PlantInput) with the given
// inter-sample behaviour, written to out.
template <typename T, typename OutputIterator>
void ModelDeflection(const PlantCoefficients<T>& c, double sample_time, Intersample intersample,
                     const std::vector<double>& v, const T& h0, OutputIterator out) {
  if (v.empty()) return;
  const DiscretePlant<T> plant(c, sample_time, intersample);
  PlantResponse(plant, RestState(c, v.front(), h0), v, out);
}

// Free-run simulation: y_hat_k = x_k + offset from the record's input alone.
std::vector<double> SimulateRecord(const PlantParameters& parameters, const RecordState& state,
                                   const Record& record);

// The linear part of the exact discretisation as a difference equation in the deflection
// (see PredictRecordOneStep): alpha_1..alpha_n, beta_v,0..n-1, beta_h,0..n-1 and, for
// the first-order hold, ramp_v,0..n-1, ramp_h,0..n-1 (zero for zoh). Phi, Gamma and
// Gamma_ramp are the core's DiscretePlant<double>'s.
struct DiscreteTransfer {
  std::vector<double> alpha;           // alpha_1 .. alpha_n
  std::vector<double> beta_v, beta_h;  // beta_.,0 .. beta_.,n-1
  std::vector<double> ramp_v, ramp_h;  // ramp_.,0 .. ramp_.,n-1
};
DiscreteTransfer DiscreteTransferOf(const PlantParameters& parameters, double sample_time,
                                    Intersample intersample = Intersample::kZoh);

// One-step-ahead prediction y_hat_k|k-1 from the measured outputs y_k-1 .. y_k-n and the
// model's inputs, n = 2 + number of creep elements. With the exact discretisation
// q_k+1 = Phi*q_k + Gamma_v*v_k + Gamma_h*h_k + Gamma_ramp,v*(v_k+1 - v_k) + Gamma_ramp,h*
// (h_k+1 - h_k) (h_k: Bouc-Wen state once the input has reached v_k, a function of the
// input alone; Gamma_ramp = 0 for zoh), the deflection obeys
//   x_k + alpha_1 x_k-1 + ... + alpha_n x_k-n = sum_j beta_v,j v_k-1-j + beta_h,j h_k-1-j
//                        + ramp_v,j (v_k-j - v_k-1-j) + ramp_h,j (h_k-j - h_k-1-j),
// det(zI - Phi) = z^n + alpha_1 z^n-1 + ..., beta_.,j = e1' M_j Gamma_., ramp_.,j =
// e1' M_j Gamma_ramp,. with the Faddeev-LeVerrier matrices M_0 = I, M_j = Phi*M_j-1 +
// alpha_j*I. The predictor puts the
// measured y - offset in place of the past x (before the record: the rest state). This
// is the model's equation-error predictor; at sample rates far above the resonance it
// scores near 100% for any reasonable model, which is why the free-run simulation is the
// test of a model and both are reported apart.
std::vector<double> PredictRecordOneStep(const PlantParameters& parameters,
                                         const RecordState& state, const Record& record);

}  // namespace piezotune::identification
