#pragma once
// What `piezotune simulate` and piezotune.simulate() / batch() change in a gain-table
// column's scenario (ScenarioForColumn): each field given replaces the table's.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "piezotune/sim/scenario.hpp"

namespace piezotune {

struct ScenarioOverrides {
  std::optional<double> sample_time;   // controller sample time Ts [s]
  std::optional<double> quantization;  // sensor quantisation step [m]
  std::optional<double> noise_std;     // sensor noise standard deviation [m]
  std::optional<int> delay;            // measurement delay [controller samples]
  // A JSON object whose fields are merged over the scenario's variant (PatchedVariant),
  // as a spec's variant_candidates over its variant; `variant_name` names it in messages.
  std::optional<nlohmann::json> variant;
  std::string variant_name = "variant";
};

// Applies the overrides given to `scenario`; throws InputError for a bad variant field.
void ApplyOverrides(const ScenarioOverrides& overrides, Scenario& scenario);

}  // namespace piezotune
