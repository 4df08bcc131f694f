#include "piezotune/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "piezotune/internal/sim/closed_loop.hpp"
#include "piezotune/internal/sim/metrics_accumulator.hpp"
#include "piezotune/sim/measurement.hpp"

namespace piezotune {

void Trace::Reserve(std::size_t n) {
  for (auto* v : {&t, &xd, &x, &y, &x1_hat, &x2_hat, &x_dot, &x_dot_mean, &u_cmd, &u_applied, &h,
                  &theta_hat, &harmonic_p, &harmonic_q})
    v->reserve(n);
}

void Trace::Append(const TraceRow& r) {
  t.push_back(r.t);
  xd.push_back(r.xd);
  x.push_back(r.x);
  y.push_back(r.y);
  x1_hat.push_back(r.x1_hat);
  x2_hat.push_back(r.x2_hat);
  x_dot.push_back(r.x_dot);
  x_dot_mean.push_back(r.x_dot_mean);
  u_cmd.push_back(r.u_cmd);
  u_applied.push_back(r.u_applied);
  h.push_back(r.h);
  theta_hat.push_back(r.theta_hat);
  harmonic_p.push_back(r.harmonic_p);
  harmonic_q.push_back(r.harmonic_q);
}

TraceRow Trace::row(std::size_t k) const {
  return {t[k],          xd[k],    x[k],         y[k], x1_hat[k],    x2_hat[k],     x_dot[k],
          x_dot_mean[k], u_cmd[k], u_applied[k], h[k], theta_hat[k], harmonic_p[k], harmonic_q[k]};
}

using internal::kInf;
using internal::kRunawayVoltage;
using internal::MetricsAccumulator;

namespace internal {

namespace {

bool SameDynamics(const PlantParameters& x, const PlantParameters& y) {
  if (!(x.a == y.a && x.b == y.b && x.dp == y.dp && x.A == y.A && x.B == y.B && x.C == y.C &&
        x.creep.size() == y.creep.size()))
    return false;
  for (std::size_t i = 0; i < x.creep.size(); ++i)
    if (!(x.creep[i].tau == y.creep[i].tau && x.creep[i].k == y.creep[i].k)) return false;
  return true;
}

// The sampled plant of p at ts (a matrix exponential). The two last used are kept per thread:
// the scenarios of a robust set share the controller's model, whose exponential was 3 %
// of a lane group's time at 2500 samples. The update is a pure function of (p, ts), so a
// kept one is the same bits as a fresh one.
PlantUpdate<double> SampledPlant(const PlantParameters& p, double ts) {
  struct Kept {
    PlantParameters p;
    double ts = 0.0;
    PlantUpdate<double> update;
  };
  thread_local Kept kept[2];
  thread_local int count = 0, oldest = 0;
  for (int i = 0; i < count; ++i) {
    if (kept[i].ts == ts && SameDynamics(kept[i].p, p)) {
      oldest = 1 - i;  // the least recently used is replaced next
      return kept[i].update;
    }
  }
  const PlantUpdate<double> update =
      DiscretePlant<double>(PlantCoefficients<double>::FromParameters(p), ts).update();
  const int slot = count < 2 ? count++ : oldest;
  oldest = count < 2 ? 0 : 1 - slot;
  kept[slot] = {p, ts, update};
  return update;
}

}  // namespace

LoopCoefficients<double> ScenarioLoop(const Scenario& scenario) {
  const double ts = scenario.sample_time;
  const PlantParameters& model = scenario.model;
  LoopCoefficients<double> c;
  c.plant = SampledPlant(scenario.plant, ts);
  // The controller's own model of hysteresis and creep, driven by the applied voltage.
  c.model = SampledPlant(model, ts);
  c.observer =
      MakeObserverCoefficients(model.a, model.b, model.dp, scenario.gains,
                               scenario.variant.discretization, scenario.variant.substeps, ts);
  c.controller =
      MakeControllerCoefficients(model.a, model.b, model.dp, scenario.gains, scenario.variant, ts,
                                 PeriodFrequency(scenario.reference), model.U.scale());
  c.u_min = scenario.plant.U.min;
  c.u_max = scenario.plant.U.max;
  c.model_based = scenario.variant.observer_model == ObserverModel::kModelBased;
  c.track_model = c.model_based || scenario.variant.hysteresis_feedforward;
  return c;
}

}  // namespace internal

ScenarioResult SimulateScenario(const Scenario& scenario, TraceSink* trace) {
  scenario.Validate();
  const double ts = scenario.sample_time;
  const std::int64_t n = scenario.num_samples();
  const internal::LoopCoefficients<double> loop = internal::ScenarioLoop(scenario);
  const bool closed_loop = scenario.mode == LoopMode::kClosedLoop;
  const double inv_model_dp = 1.0 / scenario.model.dp;

  internal::LoopState<double> s;
  Sensor sensor(scenario.measurement, scenario.seed);
  MetricsAccumulator metrics(scenario, n);
  if (trace) trace->Begin(n);

  ScenarioResult result;
  result.seed = scenario.seed;
  const double feedback_shift = scenario.variant.feedback_shift() * ts;
  std::int64_t k = 0;
  for (; k < n; ++k) {
    const double t = static_cast<double>(k) * ts;
    const double x = s.plant.q[0], x_dot = s.plant.q[1];
    const SignalSample r = scenario.reference.Evaluate(t);
    const double y = sensor.Measure(
        scenario.output_disturbance ? x + scenario.output_disturbance->Evaluate(t).value : x);
    const double theta_k = s.theta_hat, harmonic_p = s.harmonic.p[0], harmonic_q = s.harmonic.q[0];
    double u_cmd;
    if (closed_loop) {
      // Aligned delay compensation: the feedback terms see the reference at t_{k-d_c}.
      const SignalSample feedback =
          feedback_shift > 0.0 ? scenario.reference.Evaluate(t - feedback_shift) : r;
      u_cmd = internal::Command(loop, s, y, feedback, r);
    } else {
      u_cmd = scenario.input ? scenario.input->Evaluate(t).value : r.value * inv_model_dp;
    }
    if (!(std::abs(u_cmd) < kRunawayVoltage)) {
      result.diverged = true;
      break;
    }
    const double v = internal::Saturate(loop, u_cmd);
    const ObserverEstimate<double> obs_k = s.observer;
    const double h_k = s.plant.h;
    internal::Advance(loop, s, y, v);
    const double x_dot_mean = (s.plant.q[0] - x) / ts;
    metrics.Add(k, x, x_dot_mean, r.value, obs_k.x1_hat, obs_k.x2_hat, u_cmd, v);
    if (trace)
      trace->Append({t, r.value, x, y, obs_k.x1_hat, obs_k.x2_hat, x_dot, x_dot_mean, u_cmd, v, h_k,
                     theta_k, harmonic_p, harmonic_q});
    if (!(std::abs(s.plant.q[0]) < kDivergenceLimit) || !std::isfinite(s.observer.x2_hat)) {
      result.diverged = true;
      ++k;
      break;
    }
  }
  result.samples = k;
  result.metrics = metrics.Finish(k);
  if (result.diverged) {
    result.metrics.max_error = result.metrics.max_error_percent = kInf;
    result.metrics.rms_error = result.metrics.rms_error_percent = kInf;
  }
  return result;
}

}  // namespace piezotune
