#pragma once
// Internal: the closed loop's sample, written once over the scalar type. SimulateScenario
// (src/sim/simulator.cpp) runs it on double, the lane path
// (include/piezotune/internal/sim/lanes_kernel.hpp) on a SIMD batch with one scenario per lane; Ops
// (piezotune/model/scalar.hpp) turns the branches into masks there. Order within sample k
// (docs/design.md "Scenarios and metrics"):
//   y_k measured (the caller: delay, quantisation, noise; SensorReading)
//   Command:  u_k from y_k, the observer at t_k, theta_hat_k and the internal model's
//             theta_h_k; theta_hat_k+1, then the internal model's coefficients and phase
//   (the caller: the runaway test, v_k = sat(u_k))
//   Advance:  the controller's own plant model follows v_k (its h_hat and creep), the
//             observer integrates from t_k to t_k+1 with y_k and v_k held, the plant
//             propagates exactly with v_k.
// Only templates (and one declaration) live here: the lane kernels are compiled with wider
// instruction sets, and they instantiate these on batch types alone
// (include/piezotune/internal/sim/lanes_group.hpp says why).

#include "piezotune/control/bounded_backstepping.hpp"
#include "piezotune/model/discrete_plant.hpp"
#include "piezotune/model/scalar.hpp"
#include "piezotune/observer/super_twisting.hpp"
#include "piezotune/sim/scenario.hpp"
#include "piezotune/sim/signal.hpp"

namespace piezotune::internal {

template <typename T>
struct LoopCoefficients {
  PlantUpdate<T> plant;  // the actuator
  PlantUpdate<T> model;  // the controller's model of it (hysteresis, creep)
  ObserverCoefficients<T> observer;
  ControllerCoefficients<T> controller;
  T u_min, u_max;            // amplifier range: v = clamp(u, u_min, u_max) [V]
  bool model_based = false;  // observer with m = -h_hat + c_hat
  bool track_model = false;  // the model is run (model-based observer or feed-forward)
};

template <typename T>
struct LoopState {
  PlantState<T> plant, model;
  ObserverEstimate<T> observer;
  T theta_hat = T(0.0);
  HarmonicState<T> harmonic;  // the internal model of the period (Variant::harmonics)
};

// The loop's constants for one scenario (its plant, its controller's model, observer,
// controller, limit), as SimulateScenario runs them; the lane path gathers W of them.
LoopCoefficients<double> ScenarioLoop(const Scenario& scenario);

// u_k, and theta_hat_k+1 and the internal model at t_k+1 into the state.
template <typename T>
T Command(const LoopCoefficients<T>& c, LoopState<T>& s, const T& y, const SignalSample& feedback,
          const SignalSample& r) {
  const T theta = AdaptiveTerm(c.controller, s.harmonic, s.theta_hat);
  const ControlOutputOf<T> out =
      ControlLaw(c.controller, y, s.observer.x2_hat, feedback, r, theta, s.model.h);
  s.theta_hat = UpdateTheta(c.controller, s.theta_hat, out.z);
  UpdateHarmonics(c.controller, s.harmonic, out.z);
  return out.u_cmd;
}

template <typename T>
T Saturate(const LoopCoefficients<T>& c, const T& u_cmd) {
  return Ops<T>::Clamp(u_cmd, c.u_min, c.u_max);
}

// From t_k to t_k+1 with y_k and the applied voltage v_k held. kStates > 0: the plant's
// and the model's n are both kStates (PlantUpdate::Step).
template <typename T, int kStates = 0>
void Advance(const LoopCoefficients<T>& c, LoopState<T>& s, const T& y, const T& v) {
  T m(0.0);
  if (c.track_model) {
    T creep_hat(0.0);  // the model's creep at t_k
    for (int i = 2; i < (kStates > 0 ? kStates : c.model.n); ++i) creep_hat += s.model.q[i];
    c.model.template Step<kStates>(s.model, v);  // h_hat now follows v_k
    m = -s.model.h + creep_hat;
  }
  ObserverSample(c.observer, s.observer, y, v, c.model_based ? m : T(0.0));
  c.plant.template Step<kStates>(s.plant, v);
}

}  // namespace piezotune::internal
