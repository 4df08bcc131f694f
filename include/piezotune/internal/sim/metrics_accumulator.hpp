#pragma once
// Internal: the online metrics of one run (docs/design.md "Scenarios and metrics"), shared by the
// scalar loop (SimulateScenario) and the lane path
// (include/piezotune/internal/sim/lanes_kernel.hpp), which runs the same AddMetrics on a batch of
// lanes and finishes each lane through Finish().

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "piezotune/model/scalar.hpp"
#include "piezotune/sim/metrics.hpp"
#include "piezotune/sim/scenario.hpp"

namespace piezotune::internal {

inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr double kObserverPositionTolerance =
    0.01;  // of the reference scale (docs/design.md "Scenarios and metrics")
inline constexpr double kObserverVelocityTolerance =
    0.02;  // of the peak reference rate (docs/design.md "Scenarios and metrics")
inline constexpr double kSettlingBand =
    0.02;  // 2% settling (docs/design.md "Scenarios and metrics")
inline constexpr double kNonPeriodicWindow = 0.2;   // last 20% of a non-periodic run
inline constexpr double kDisturbanceWindow = 0.25;  // an output disturbance's fit: last 25%
inline constexpr double kRunawayVoltage = 1e12;     // |u_cmd| beyond this: diverged [V]
inline constexpr double kPi = 3.14159265358979323846;

// What is accumulated over a run, sample by sample (nothing is stored), in the scalar
// type: double for SimulateScenario, a SIMD batch (one run per lane) for the lane path.
// Counts and sample indices are held as T too (exact to 2^53).
template <typename T>
struct MetricSums {
  T max_u_cmd = T(0.0), max_u_applied = T(0.0), saturated = T(0.0);  // max |u_cmd|, max |v|
  T lowest_u_cmd = T(kInf), highest_u_cmd = T(-kInf);                // signed extremes of u_cmd
  T last_observer_violation = T(-1.0);
  T max_error = T(0.0), sum_squared_error = T(0.0);
  T sum_squared_position_error = T(0.0), sum_squared_velocity_error = T(0.0);
  T window_count = T(0.0);
  T normal[3][3] = {}, rhs[3] = {};
  T t10 = T(-1.0), t90 = T(-1.0), peak_fraction = T(-kInf), last_x = T(0.0);
  T last_unsettled = T(-1.0);

  // f(this field, the same field of `to`) for every field: the lane path's per-lane copy.
  template <typename U, typename F>
  void Zip(MetricSums<U>& to, F f) const {
    f(max_u_cmd, to.max_u_cmd);
    f(max_u_applied, to.max_u_applied);
    f(saturated, to.saturated);
    f(lowest_u_cmd, to.lowest_u_cmd);
    f(highest_u_cmd, to.highest_u_cmd);
    f(last_observer_violation, to.last_observer_violation);
    f(max_error, to.max_error);
    f(sum_squared_error, to.sum_squared_error);
    f(sum_squared_position_error, to.sum_squared_position_error);
    f(sum_squared_velocity_error, to.sum_squared_velocity_error);
    f(window_count, to.window_count);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) f(normal[i][j], to.normal[i][j]);
      f(rhs[i], to.rhs[i]);
    }
    f(t10, to.t10);
    f(t90, to.t90);
    f(peak_fraction, to.peak_fraction);
    f(last_x, to.last_x);
    f(last_unsettled, to.last_unsettled);
  }
};

// What the metrics of sample k depend on besides the signals: the same for every lane of
// a group (reference, Ts, run length).
struct MetricWindow {
  std::int64_t window_start = 0;  // first sample of the steady-state window
  double ts = 0.0, position_tolerance = 0.0, velocity_tolerance = 0.0, omega = 0.0;
  bool sine = false, step = false;  // fundamental fit; step metrics (height != 0)
  double step_time = 0.0, height = 0.0;
};

// MetricsAccumulator::Add for a scalar or a batch of lanes. x_dot_mean = (x_{k+1} - x_k)/Ts,
// the mean velocity over sample k: what the observer's x2_hat is compared with (the
// sampled x'(t_k) carries the resonance's ringing, which no observer at this Ts can or
// should follow; docs/design.md "Scenarios and metrics"). basis: sin and cos(omega t_k) if
// tabulated, or null (computed here when the fit needs them).
template <typename T>
void AddMetrics(MetricSums<T>& a, const MetricWindow& w, std::int64_t k, const T& x,
                const T& x_dot_mean, double xd, const T& x1_hat, const T& x2_hat, const T& u_cmd,
                const T& v, const T& u_min, const T& u_max, const double* basis) {
  using O = Ops<T>;
  const T one(1.0), sample(static_cast<double>(k));
  const double t = static_cast<double>(k) * w.ts;
  const T abs_u = O::Abs(u_cmd);
  a.max_u_cmd = O::Max(a.max_u_cmd, abs_u);
  a.max_u_applied = O::Max(a.max_u_applied, O::Abs(v));
  a.lowest_u_cmd = O::Min(a.lowest_u_cmd, u_cmd);
  a.highest_u_cmd = O::Max(a.highest_u_cmd, u_cmd);
  a.saturated = O::Select((u_cmd > u_max) | (u_cmd < u_min), a.saturated + one, a.saturated);
  const T position_error = x1_hat - x, velocity_error = x2_hat - x_dot_mean;
  a.last_observer_violation = O::Select((O::Abs(position_error) > T(w.position_tolerance)) |
                                            (O::Abs(velocity_error) > T(w.velocity_tolerance)),
                                        sample, a.last_observer_violation);
  if (k >= w.window_start) {
    const T e = x - T(xd);
    a.max_error = O::Max(a.max_error, O::Abs(e));
    a.sum_squared_error += e * e;
    a.sum_squared_position_error += position_error * position_error;
    a.sum_squared_velocity_error += velocity_error * velocity_error;
    a.window_count += one;
    if (w.sine) {
      const double sn = basis ? basis[0] : std::sin(w.omega * t),
                   cs = basis ? basis[1] : std::cos(w.omega * t);
      const double b[3] = {sn, cs, 1.0};
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) a.normal[i][j] += T(b[i] * b[j]);
        a.rhs[i] += T(b[i]) * x;
      }
    }
  }
  if (w.step && t >= w.step_time) {
    const T fraction = x / T(w.height);
    a.t10 = O::Select((a.t10 < T(0.0)) & (fraction >= T(0.1)), T(t), a.t10);
    a.t90 = O::Select((a.t90 < T(0.0)) & (fraction >= T(0.9)), T(t), a.t90);
    a.peak_fraction = O::Max(a.peak_fraction, fraction);
    a.last_unsettled =
        O::Select(O::Abs(fraction - one) > T(kSettlingBand), sample, a.last_unsettled);
    a.last_x = x;
  }
}

// The online metrics of one run: the window and tolerances from the scenario, the sums
// (AddMetrics, per sample) and the metrics from them (Finish).
class MetricsAccumulator {
 public:
  using Sums = MetricSums<double>;

  MetricsAccumulator(const Scenario& s, std::int64_t n)
      : reference_(s.reference),
        fitted_(s.output_disturbance && s.output_disturbance->kind == SignalKind::kSine
                    ? *s.output_disturbance
                    : s.reference),
        n_(n),
        u_min_(s.plant.U.min),
        u_max_(s.plant.U.max) {
    const double period = reference_.period();
    const double ts = s.sample_time;
    std::int64_t window = period > 0.0 ? std::llround(2.0 * period / ts)
                                       : std::llround(kNonPeriodicWindow * static_cast<double>(n));
    if (&fitted_ != &reference_) {
      // A disturbance's fundamental: the whole periods of it in the run's last quarter (at
      // least two), so that its harmonics and the mean fall out of the fit.
      const double d_period = fitted_.period(), run = static_cast<double>(n) * ts;
      const double periods = std::max(2.0, std::floor(kDisturbanceWindow * run / d_period));
      window = std::llround(periods * d_period / ts);
    }
    window = std::clamp<std::int64_t>(window, 1, n);
    window_.window_start = n - window;
    window_.ts = ts;
    scale_ = reference_.scale();
    window_.position_tolerance = kObserverPositionTolerance * scale_;
    peak_rate_ = reference_.peak_rate();
    window_.velocity_tolerance = kObserverVelocityTolerance * peak_rate_;
    window_.omega = 2.0 * kPi * fitted_.frequency;
    window_.sine = fitted_.kind == SignalKind::kSine;
    window_.step = reference_.kind == SignalKind::kStep && reference_.height != 0.0;
    window_.step_time = reference_.step_time;
    window_.height = reference_.height;
  }

  const MetricWindow& window() const { return window_; }
  Sums& sums() { return sums_; }

  void Add(std::int64_t k, double x, double x_dot_mean, double xd, double x1_hat, double x2_hat,
           double u_cmd, double v) {
    AddMetrics(sums_, window_, k, x, x_dot_mean, xd, x1_hat, x2_hat, u_cmd, v, u_min_, u_max_,
               nullptr);
  }

  ScenarioMetrics Finish(std::int64_t samples_done) const {
    const Sums& a = sums_;
    ScenarioMetrics m;
    m.max_abs_u_cmd = a.max_u_cmd;
    m.max_abs_u_applied = a.max_u_applied;
    if (samples_done > 0) {
      m.min_u_cmd = a.lowest_u_cmd;
      m.max_u_cmd = a.highest_u_cmd;
    }
    m.saturated_fraction = samples_done > 0 ? a.saturated / static_cast<double>(samples_done) : 0.0;
    if (a.window_count > 0) {
      m.max_error = a.max_error;
      const double count = a.window_count;
      m.rms_error = std::sqrt(a.sum_squared_error / count);
      if (scale_ > 0.0) {
        m.max_error_percent = 100.0 * m.max_error / scale_;
        m.rms_error_percent = 100.0 * m.rms_error / scale_;
        m.observer_position_rms_percent =
            100.0 * std::sqrt(a.sum_squared_position_error / count) / scale_;
      }
      if (peak_rate_ > 0.0)
        m.observer_velocity_rms_percent =
            100.0 * std::sqrt(a.sum_squared_velocity_error / count) / peak_rate_;
    }
    const double last_sample = static_cast<double>(n_ - 1);
    if (window_.velocity_tolerance > 0.0) {
      if (a.last_observer_violation < 0)
        m.observer_convergence_time = 0.0;
      else if (a.last_observer_violation >= last_sample)
        m.observer_convergence_time = kInf;
      else
        m.observer_convergence_time = (a.last_observer_violation + 1.0) * window_.ts;
    }
    if (reference_.kind == SignalKind::kStep && reference_.height != 0.0) {
      m.rise_time = (a.t10 >= 0.0 && a.t90 >= 0.0) ? a.t90 - a.t10 : kInf;
      if (a.last_unsettled < 0)
        m.settling_time = 0.0;
      else if (a.last_unsettled >= last_sample)
        m.settling_time = kInf;
      else
        m.settling_time = (a.last_unsettled + 1.0) * window_.ts - reference_.step_time;
      m.overshoot_percent = 100.0 * std::max(0.0, a.peak_fraction - 1.0);
      m.final_error = a.last_x - reference_.height;
    }
    if (fitted_.kind == SignalKind::kSine && a.window_count >= 3 && fitted_.amplitude != 0.0) {
      double coeff[3];
      if (Solve3(coeff)) {
        m.fundamental_gain = std::hypot(coeff[0], coeff[1]) / std::abs(fitted_.amplitude);
        m.fundamental_phase = std::atan2(coeff[1], coeff[0]) - (fitted_.amplitude < 0 ? kPi : 0.0);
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
    const double d = det(sums_.normal);
    if (!(std::abs(d) > 0.0)) return false;
    for (int col = 0; col < 3; ++col) {
      double a[3][3];
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) a[i][j] = j == col ? sums_.rhs[i] : sums_.normal[i][j];
      out[col] = det(a) / d;
    }
    return true;
  }

  const Signal& reference_;
  const Signal& fitted_;  // the sine whose fundamental is fitted: the disturbance's, if any
  std::int64_t n_;
  double u_min_, u_max_;
  MetricWindow window_;
  double scale_ = 0.0, peak_rate_ = 0.0;
  Sums sums_;
};

}  // namespace piezotune::internal
