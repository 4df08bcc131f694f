#pragma once
// A small tuning spec for fast tests: short runs (0.1 s at Ts = 0.2 ms, 500 samples),
// a robust set of the nominal plant and 3 box draws (no corners), tiny budgets, one
// worst-case analysis round and a 4-point sweep.

#include <nlohmann/json.hpp>
#include <string>

#include "piezotune/io/model_file.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune::testing_support {

inline nlohmann::json SmallSpecJson() {
  return nlohmann::json::parse(R"({
    "schema": "piezotune.spec", "version": 1,
    "sample_time": 2e-4, "saturation": 10.0,
    "measurement": {"quantization": 5e-8, "noise_std": 2e-8},
    "variant": {"control_law": "lyapunov", "nominal_term": "none", "hysteresis_feedforward": false,
                "observer_model": "paper", "discretization": "implicit", "substeps": 1},
    "references": [
      {"name": "30Hz", "reference": "sine:amplitude=5e-05,frequency=30,duration=0.1",
       "requirements": {"max_error_percent": 50}},
      {"name": "step", "reference": "step:height=5e-05,duration=0.05",
       "requirements": {"settling_time": 0.02},
       "objective": {"weights": {"error": 1, "settling_time": 1}}}
    ],
    "robustness": {"kind": "box", "percent": 10, "samples": 3, "noise_seeds": 1, "corners": false},
    "analysis": {"rounds": 1, "initial_plants": 1, "search_evaluations": 6},
    "objective": {"aggregate": "worst_case", "weights": {"error": 1}},
    "bounds": {"beta": [1, 1e5], "alpha": [10, 1e9], "lambda1": [1, 1e5], "lambda2": [1, 1e5],
               "gamma": [1e-4, 1e2]},
    "algorithm": {"global": "isres", "global_evaluations": 40, "population": 10,
                  "local": "cobyla", "local_evaluations": 20},
    "seed": 7,
    "sweep": "sweep:from=10,to=300,points=4,amplitude=5e-05",
    "step_test": "step:height=5e-05,duration=0.05"
  })");
}

inline TuningSpec SmallSpec() { return SpecFromJson(SmallSpecJson(), "small_spec.json"); }

inline ModelFile PaperModel() {
  ModelFile model;  // PlantParameters defaults are the seed paper's values
  return model;
}

}  // namespace piezotune::testing_support
