#pragma once
// The one simulation loop of piezotune. Tuning, verify, report, generate and the
// benchmarks all run scenarios through SimulateScenario.
//
// Order within sample k (docs/design.md "Scenarios and metrics"): measure y_k; compute u_k from
// y_k, the observer state at t_k and theta_hat_k; theta_hat_k+1 = theta_hat_k + Ts*gamma*z_k;
// integrate the observer from t_k to t_k+1 with y_k and v_k = sat(u_k) held; propagate
// the plant exactly with v_k. Metrics use the samples x_k.

#include <cstdint>
#include <vector>

#include "piezotune/sim/metrics.hpp"
#include "piezotune/sim/scenario.hpp"

namespace piezotune {

// The signals of sample k of one run. x_dot is the sampled x'(t_k); x_dot_mean =
// (x_{k+1} - x_k)/Ts, the mean velocity over sample k.
struct TraceRow {
  double t, xd, x, y, x1_hat, x2_hat, x_dot, x_dot_mean, u_cmd, u_applied, h, theta_hat;
  // The internal model of the period: its first harmonic's p_1, q_1 at t_k [m] (0 without it).
  double harmonic_p = 0.0, harmonic_q = 0.0;
};

// Where a run's rows go, one Append per simulated sample, in order: memory (Trace) or a
// file streamed as it is written (io's CsvTraceWriter), so a long run holds no trace.
class TraceSink {
 public:
  virtual ~TraceSink() = default;
  // Once, before the first row: the samples planned (a diverging run stops early).
  virtual void Begin(std::int64_t planned_samples) { (void)planned_samples; }
  virtual void Append(const TraceRow& row) = 0;
};

// Per-sample signals of one run in memory, filled only when asked for.
struct Trace final : TraceSink {
  std::vector<double> t, xd, x, y, x1_hat, x2_hat, x_dot, x_dot_mean, u_cmd, u_applied, h,
      theta_hat, harmonic_p, harmonic_q;
  void Reserve(std::size_t n);
  void Begin(std::int64_t planned_samples) override {
    Reserve(static_cast<std::size_t>(planned_samples));
  }
  void Append(const TraceRow& row) override;
  std::size_t size() const { return t.size(); }
  TraceRow row(std::size_t k) const;
};

// Deflection beyond which a run counts as diverged [m]; far outside any piezocantilever.
inline constexpr double kDivergenceLimit = 1.0;

// Runs one scenario. A diverging run returns diverged = true (not an exception); only
// an invalid scenario throws (InputError, from Scenario::Validate).
ScenarioResult SimulateScenario(const Scenario& scenario, TraceSink* trace = nullptr);

}  // namespace piezotune
