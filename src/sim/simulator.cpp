#include "piezotune/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "piezotune/control/bounded_backstepping.hpp"
#include "piezotune/model/discrete_plant.hpp"
#include "piezotune/observer/super_twisting.hpp"

namespace piezotune {

void Trace::Reserve(std::size_t n) {
  for (auto* v : {&t, &xd, &x, &y, &x1_hat, &x2_hat, &x_dot, &x_dot_mean, &u_cmd, &u_applied, &h, &theta_hat})
    v->reserve(n);
}

void Trace::Append(const TraceRow& r) {
  t.push_back(r.t); xd.push_back(r.xd); x.push_back(r.x); y.push_back(r.y);
  x1_hat.push_back(r.x1_hat); x2_hat.push_back(r.x2_hat); x_dot.push_back(r.x_dot);
  x_dot_mean.push_back(r.x_dot_mean); u_cmd.push_back(r.u_cmd); u_applied.push_back(r.u_applied);
  h.push_back(r.h); theta_hat.push_back(r.theta_hat);
}

TraceRow Trace::row(std::size_t k) const {
  return {t[k], xd[k], x[k], y[k], x1_hat[k], x2_hat[k], x_dot[k], x_dot_mean[k], u_cmd[k], u_applied[k], h[k],
          theta_hat[k]};
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kObserverPositionTolerance = 0.01;  // of the reference scale (docs/design.md section 6)
constexpr double kObserverVelocityTolerance = 0.02;  // of the peak reference rate (docs/design.md section 6)
constexpr double kSettlingBand = 0.02;                // 2% settling (docs/design.md section 6)
constexpr double kNonPeriodicWindow = 0.2;            // last 20% of a non-periodic run
constexpr double kRunawayVoltage = 1e12;              // |u_cmd| beyond this: diverged [V]

// Online metrics: everything is accumulated sample by sample, nothing is stored.
class MetricsAccumulator {
 public:
  MetricsAccumulator(const Scenario& s, std::int64_t n) : reference_(s.reference), n_(n), ts_(s.sample_time) {
    const double period = reference_.period();
    std::int64_t window = period > 0.0 ? std::llround(2.0 * period / ts_)
                                       : std::llround(kNonPeriodicWindow * static_cast<double>(n));
    window = std::clamp<std::int64_t>(window, 1, n);
    window_start_ = n - window;
    scale_ = reference_.scale();
    position_tolerance_ = kObserverPositionTolerance * scale_;
    peak_rate_ = reference_.peak_rate();
    velocity_tolerance_ = kObserverVelocityTolerance * peak_rate_;
    omega_ = 2.0 * 3.14159265358979323846 * reference_.frequency;
    u_limit_ = s.plant.U;
  }

  // x_dot_mean = (x_{k+1} - x_k)/Ts, the mean velocity over sample k: what the
  // observer's x2_hat is compared with (the sampled x'(t_k) carries the resonance's
  // ringing, which no observer at this Ts can or should follow; docs/design.md section 6).
  void Add(std::int64_t k, double x, double x_dot_mean, double xd, const ObserverState& obs,
           double u_cmd, double v) {
    const double t = static_cast<double>(k) * ts_;
    max_u_cmd_ = std::max(max_u_cmd_, std::abs(u_cmd));
    max_u_applied_ = std::max(max_u_applied_, std::abs(v));
    if (std::abs(u_cmd) > u_limit_) ++saturated_;
    const double position_error = obs.x1_hat - x, velocity_error = obs.x2_hat - x_dot_mean;
    if (std::abs(position_error) > position_tolerance_ || std::abs(velocity_error) > velocity_tolerance_)
      last_observer_violation_ = k;
    if (k >= window_start_) {
      const double e = x - xd;
      max_error_ = std::max(max_error_, std::abs(e));
      sum_squared_error_ += e * e;
      sum_squared_position_error_ += position_error * position_error;
      sum_squared_velocity_error_ += velocity_error * velocity_error;
      ++window_count_;
      if (reference_.kind == SignalKind::kSine) {
        const double s = std::sin(omega_ * t), c = std::cos(omega_ * t);
        const double basis[3] = {s, c, 1.0};
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) normal_[i][j] += basis[i] * basis[j];
          rhs_[i] += basis[i] * x;
        }
      }
    }
    if (reference_.kind == SignalKind::kStep && t >= reference_.step_time && reference_.height != 0.0) {
      const double fraction = x / reference_.height;
      if (t10_ < 0.0 && fraction >= 0.1) t10_ = t;
      if (t90_ < 0.0 && fraction >= 0.9) t90_ = t;
      peak_fraction_ = std::max(peak_fraction_, fraction);
      if (std::abs(fraction - 1.0) > kSettlingBand) last_unsettled_ = k;
      last_x_ = x;
    }
  }

  ScenarioMetrics Finish(std::int64_t samples_done) const {
    ScenarioMetrics m;
    m.max_abs_u_cmd = max_u_cmd_;
    m.max_abs_u_applied = max_u_applied_;
    m.saturated_fraction = samples_done > 0 ? static_cast<double>(saturated_) / static_cast<double>(samples_done) : 0.0;
    if (window_count_ > 0) {
      m.max_error = max_error_;
      m.rms_error = std::sqrt(sum_squared_error_ / static_cast<double>(window_count_));
      const double count = static_cast<double>(window_count_);
      if (scale_ > 0.0) {
        m.max_error_percent = 100.0 * m.max_error / scale_;
        m.rms_error_percent = 100.0 * m.rms_error / scale_;
        m.observer_position_rms_percent = 100.0 * std::sqrt(sum_squared_position_error_ / count) / scale_;
      }
      if (peak_rate_ > 0.0)
        m.observer_velocity_rms_percent = 100.0 * std::sqrt(sum_squared_velocity_error_ / count) / peak_rate_;
    }
    if (velocity_tolerance_ > 0.0) {
      if (last_observer_violation_ < 0) m.observer_convergence_time = 0.0;
      else if (last_observer_violation_ >= n_ - 1) m.observer_convergence_time = kInf;
      else m.observer_convergence_time = static_cast<double>(last_observer_violation_ + 1) * ts_;
    }
    if (reference_.kind == SignalKind::kStep && reference_.height != 0.0) {
      m.rise_time = (t10_ >= 0.0 && t90_ >= 0.0) ? t90_ - t10_ : kInf;
      if (last_unsettled_ < 0) m.settling_time = 0.0;
      else if (last_unsettled_ >= n_ - 1) m.settling_time = kInf;
      else m.settling_time = static_cast<double>(last_unsettled_ + 1) * ts_ - reference_.step_time;
      m.overshoot_percent = 100.0 * std::max(0.0, peak_fraction_ - 1.0);
      m.final_error = last_x_ - reference_.height;
    }
    if (reference_.kind == SignalKind::kSine && window_count_ >= 3 && reference_.amplitude != 0.0) {
      double coeff[3];
      if (Solve3(coeff)) {
        m.fundamental_gain = std::hypot(coeff[0], coeff[1]) / std::abs(reference_.amplitude);
        m.fundamental_phase = std::atan2(coeff[1], coeff[0]) - (reference_.amplitude < 0 ? 3.14159265358979323846 : 0.0);
      }
    }
    return m;
  }

 private:
  // Solves the 3x3 normal equations of the fundamental fit by Cramer's rule.
  bool Solve3(double out[3]) const {
    auto det = [](const double a[3][3]) {
      return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
             a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
             a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    };
    const double d = det(normal_);
    if (!(std::abs(d) > 0.0)) return false;
    for (int col = 0; col < 3; ++col) {
      double a[3][3];
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) a[i][j] = j == col ? rhs_[i] : normal_[i][j];
      out[col] = det(a) / d;
    }
    return true;
  }

  const Signal& reference_;
  std::int64_t n_;
  double ts_;
  std::int64_t window_start_ = 0;
  double scale_ = 0.0, peak_rate_ = 0.0, position_tolerance_ = 0.0, velocity_tolerance_ = 0.0, omega_ = 0.0, u_limit_ = 0.0;
  double max_u_cmd_ = 0.0, max_u_applied_ = 0.0;
  std::int64_t saturated_ = 0;
  std::int64_t last_observer_violation_ = -1;
  double max_error_ = 0.0, sum_squared_error_ = 0.0;
  double sum_squared_position_error_ = 0.0, sum_squared_velocity_error_ = 0.0;
  std::int64_t window_count_ = 0;
  double normal_[3][3] = {}, rhs_[3] = {};
  double t10_ = -1.0, t90_ = -1.0, peak_fraction_ = -kInf, last_x_ = 0.0;
  std::int64_t last_unsettled_ = -1;
};

}  // namespace

ScenarioResult SimulateScenario(const Scenario& scenario, TraceSink* trace) {
  scenario.Validate();
  const double ts = scenario.sample_time;
  const std::int64_t n = scenario.num_samples();
  const PlantParameters& model = scenario.model;
  const DiscretePlant<double> plant(PlantCoefficients<double>::FromParameters(scenario.plant), ts);
  // The controller's own model of hysteresis and creep, driven by the applied voltage.
  const DiscretePlant<double> model_plant(PlantCoefficients<double>::FromParameters(model), ts);
  const bool model_based = scenario.variant.observer_model == ObserverModel::kModelBased;
  const bool track_model = model_based || scenario.variant.hysteresis_feedforward;
  const SuperTwistingObserver observer(model.a, model.b, model.dp, scenario.gains,
                                       scenario.variant.discretization,
                                       scenario.variant.substeps, ts);
  const BoundedBackstepping controller(model.a, model.b, model.dp, scenario.gains,
                                       scenario.variant, ts);
  const bool closed_loop = scenario.mode == LoopMode::kClosedLoop;
  const double u_limit = scenario.plant.U;
  const double inv_model_dp = 1.0 / model.dp;

  PlantState<double> state, model_state;
  ObserverState obs;
  double theta_hat = 0.0;
  Sensor sensor(scenario.measurement, scenario.seed);
  MetricsAccumulator metrics(scenario, n);
  if (trace) trace->Begin(n);

  ScenarioResult result;
  result.seed = scenario.seed;
  const double feedback_shift = scenario.variant.feedback_shift() * ts;
  std::int64_t k = 0;
  for (; k < n; ++k) {
    const double t = static_cast<double>(k) * ts;
    const double x = state.q[0], x_dot = state.q[1];
    const SignalSample r = scenario.reference.Evaluate(t);
    const double y = sensor.Measure(x);
    double u_cmd;
    const double theta_k = theta_hat;
    if (closed_loop) {
      // Aligned delay compensation: the feedback terms see the reference at t_{k-d_c}.
      const SignalSample feedback = feedback_shift > 0.0 ? scenario.reference.Evaluate(t - feedback_shift) : r;
      const ControlOutput out = controller.Compute(y, obs.x2_hat, feedback, r, theta_hat, model_state.h);
      u_cmd = out.u_cmd;
      theta_hat = controller.UpdateTheta(theta_hat, out.z);
    } else {
      u_cmd = scenario.input ? scenario.input->Evaluate(t).value : r.value * inv_model_dp;
    }
    if (!(std::abs(u_cmd) < kRunawayVoltage)) {
      result.diverged = true;
      break;
    }
    const double v = std::clamp(u_cmd, -u_limit, u_limit);
    const ObserverState obs_k = obs;
    const double h_k = state.h;
    double m = 0.0;
    if (track_model) {
      double creep_hat = 0.0;  // the model's creep at t_k
      for (int i = 2; i < model_plant.num_linear_states(); ++i) creep_hat += model_state.q[i];
      model_plant.Step(model_state, v);  // h_hat now follows v_k
      m = -model_state.h + creep_hat;
    }
    observer.Step(obs, y, v, model_based ? m : 0.0);
    plant.Step(state, v);
    const double x_dot_mean = (state.q[0] - x) / ts;
    metrics.Add(k, x, x_dot_mean, r.value, obs_k, u_cmd, v);
    if (trace)
      trace->Append({t, r.value, x, y, obs_k.x1_hat, obs_k.x2_hat, x_dot, x_dot_mean, u_cmd, v, h_k, theta_k});
    if (!(std::abs(state.q[0]) < kDivergenceLimit) || !std::isfinite(obs.x2_hat)) {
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
