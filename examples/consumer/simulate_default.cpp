// One closed-loop run of the default plant (PlantParameters{}, the paper's) tracking a
// 50 um, 10 Hz sine with the paper's published Table 2 gains; prints the steady-state
// error. Those gains chatter at Ts = 0.2 ms (about 225 %, docs/design.md "Reference numbers"): a
// baseline that `piezotune tune` improves on.
#include <cstdio>

#include "piezotune/sim/simulator.hpp"

int main() {
  piezotune::Scenario scenario;  // plant and model: PlantParameters{}
  scenario.reference = piezotune::ParseSignal("sine:amplitude=50e-6,frequency=10", "reference");
  // beta, alpha, lambda1, lambda2, gamma: Table 2, 10 Hz column.
  scenario.gains = {2.0e3, 9e5, 3.0e3, 3.0e3, 0.3};

  const piezotune::ScenarioResult result = piezotune::SimulateScenario(scenario);
  std::printf("samples %lld, diverged %s, max error %.3f %%, rms error %.3f %%\n",
              static_cast<long long>(result.samples), result.diverged ? "yes" : "no",
              result.metrics.max_error_percent, result.metrics.rms_error_percent);
  return result.diverged ? 1 : 0;
}
