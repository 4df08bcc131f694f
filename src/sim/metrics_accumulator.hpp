#pragma once
// Internal: the online metrics of one run (docs/design.md section 6), shared by the
// scalar loop (SimulateScenario) and the lane path (src/sim/lanes_kernel.hpp), which
// accumulates the same Sums per lane and finishes each lane through Finish() here.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "piezotune/sim/metrics.hpp"
#include "piezotune/sim/scenario.hpp"

namespace piezotune::internal {

inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr double kObserverPositionTolerance = 0.01;  // of the reference scale (docs/design.md section 6)
inline constexpr double kObserverVelocityTolerance = 0.02;  // of the peak reference rate (docs/design.md section 6)
inline constexpr double kSettlingBand = 0.02;                // 2% settling (docs/design.md section 6)
inline constexpr double kNonPeriodicWindow = 0.2;            // last 20% of a non-periodic run
inline constexpr double kRunawayVoltage = 1e12;              // |u_cmd| beyond this: diverged [V]
inline constexpr double kPi = 3.14159265358979323846;

// Online metrics: everything is accumulated sample by sample, nothing is stored.
class MetricsAccumulator {
 public:
  // What is accumulated over the run; the lane path fills it per lane.
  struct Sums {
    double max_u_cmd = 0.0, max_u_applied = 0.0;
    std::int64_t saturated = 0;
    std::int64_t last_observer_violation = -1;
    double max_error = 0.0, sum_squared_error = 0.0;
    double sum_squared_position_error = 0.0, sum_squared_velocity_error = 0.0;
    std::int64_t window_count = 0;
    double normal[3][3] = {}, rhs[3] = {};
    double t10 = -1.0, t90 = -1.0, peak_fraction = -kInf, last_x = 0.0;
    std::int64_t last_unsettled = -1;
  };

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
    omega_ = 2.0 * kPi * reference_.frequency;
    u_limit_ = s.plant.U;
  }

  std::int64_t window_start() const { return window_start_; }
  double position_tolerance() const { return position_tolerance_; }
  double velocity_tolerance() const { return velocity_tolerance_; }
  double omega() const { return omega_; }
  Sums& sums() { return sums_; }

  // x_dot_mean = (x_{k+1} - x_k)/Ts, the mean velocity over sample k: what the
  // observer's x2_hat is compared with (the sampled x'(t_k) carries the resonance's
  // ringing, which no observer at this Ts can or should follow; docs/design.md section 6).
  void Add(std::int64_t k, double x, double x_dot_mean, double xd, double x1_hat, double x2_hat,
           double u_cmd, double v) {
    Sums& a = sums_;
    const double t = static_cast<double>(k) * ts_;
    a.max_u_cmd = std::max(a.max_u_cmd, std::abs(u_cmd));
    a.max_u_applied = std::max(a.max_u_applied, std::abs(v));
    if (std::abs(u_cmd) > u_limit_) ++a.saturated;
    const double position_error = x1_hat - x, velocity_error = x2_hat - x_dot_mean;
    if (std::abs(position_error) > position_tolerance_ || std::abs(velocity_error) > velocity_tolerance_)
      a.last_observer_violation = k;
    if (k >= window_start_) {
      const double e = x - xd;
      a.max_error = std::max(a.max_error, std::abs(e));
      a.sum_squared_error += e * e;
      a.sum_squared_position_error += position_error * position_error;
      a.sum_squared_velocity_error += velocity_error * velocity_error;
      ++a.window_count;
      if (reference_.kind == SignalKind::kSine) {
        const double s = std::sin(omega_ * t), c = std::cos(omega_ * t);
        const double basis[3] = {s, c, 1.0};
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) a.normal[i][j] += basis[i] * basis[j];
          a.rhs[i] += basis[i] * x;
        }
      }
    }
    if (reference_.kind == SignalKind::kStep && t >= reference_.step_time && reference_.height != 0.0) {
      const double fraction = x / reference_.height;
      if (a.t10 < 0.0 && fraction >= 0.1) a.t10 = t;
      if (a.t90 < 0.0 && fraction >= 0.9) a.t90 = t;
      a.peak_fraction = std::max(a.peak_fraction, fraction);
      if (std::abs(fraction - 1.0) > kSettlingBand) a.last_unsettled = k;
      a.last_x = x;
    }
  }

  ScenarioMetrics Finish(std::int64_t samples_done) const {
    const Sums& a = sums_;
    ScenarioMetrics m;
    m.max_abs_u_cmd = a.max_u_cmd;
    m.max_abs_u_applied = a.max_u_applied;
    m.saturated_fraction = samples_done > 0 ? static_cast<double>(a.saturated) / static_cast<double>(samples_done) : 0.0;
    if (a.window_count > 0) {
      m.max_error = a.max_error;
      m.rms_error = std::sqrt(a.sum_squared_error / static_cast<double>(a.window_count));
      const double count = static_cast<double>(a.window_count);
      if (scale_ > 0.0) {
        m.max_error_percent = 100.0 * m.max_error / scale_;
        m.rms_error_percent = 100.0 * m.rms_error / scale_;
        m.observer_position_rms_percent = 100.0 * std::sqrt(a.sum_squared_position_error / count) / scale_;
      }
      if (peak_rate_ > 0.0)
        m.observer_velocity_rms_percent = 100.0 * std::sqrt(a.sum_squared_velocity_error / count) / peak_rate_;
    }
    if (velocity_tolerance_ > 0.0) {
      if (a.last_observer_violation < 0) m.observer_convergence_time = 0.0;
      else if (a.last_observer_violation >= n_ - 1) m.observer_convergence_time = kInf;
      else m.observer_convergence_time = static_cast<double>(a.last_observer_violation + 1) * ts_;
    }
    if (reference_.kind == SignalKind::kStep && reference_.height != 0.0) {
      m.rise_time = (a.t10 >= 0.0 && a.t90 >= 0.0) ? a.t90 - a.t10 : kInf;
      if (a.last_unsettled < 0) m.settling_time = 0.0;
      else if (a.last_unsettled >= n_ - 1) m.settling_time = kInf;
      else m.settling_time = static_cast<double>(a.last_unsettled + 1) * ts_ - reference_.step_time;
      m.overshoot_percent = 100.0 * std::max(0.0, a.peak_fraction - 1.0);
      m.final_error = a.last_x - reference_.height;
    }
    if (reference_.kind == SignalKind::kSine && a.window_count >= 3 && reference_.amplitude != 0.0) {
      double coeff[3];
      if (Solve3(coeff)) {
        m.fundamental_gain = std::hypot(coeff[0], coeff[1]) / std::abs(reference_.amplitude);
        m.fundamental_phase = std::atan2(coeff[1], coeff[0]) - (reference_.amplitude < 0 ? kPi : 0.0);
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
  std::int64_t n_;
  double ts_;
  std::int64_t window_start_ = 0;
  double scale_ = 0.0, peak_rate_ = 0.0, position_tolerance_ = 0.0, velocity_tolerance_ = 0.0, omega_ = 0.0, u_limit_ = 0.0;
  Sums sums_;
};

}  // namespace piezotune::internal
