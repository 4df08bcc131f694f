#include "piezotune/io/scenario_overrides.hpp"

#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/json_util.hpp"

namespace piezotune {

void ApplyOverrides(const ScenarioOverrides& o, Scenario& s) {
  if (o.sample_time) s.sample_time = *o.sample_time;
  if (o.quantization) s.measurement.quantization = *o.quantization;
  if (o.noise_std) s.measurement.noise_std = *o.noise_std;
  if (o.delay) s.measurement.delay = *o.delay;
  if (o.variant)
    s.variant = PatchedVariant(VariantToJson(s.variant), JsonView(*o.variant, o.variant_name));
}

}  // namespace piezotune
