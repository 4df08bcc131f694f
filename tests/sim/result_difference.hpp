#pragma once
// Shared by the tests that hold two runs of one scenario to be the same (lanes against the
// scalar loop, a batch against each scenario alone): every field of the results, bit for bit.
#include <cstring>
#include <string>
#include <utility>

#include "piezotune/io/results_io.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune::testing_support {

inline bool BitIdentical(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

// Compares every field; returns "" or the first difference.
inline std::string Difference(const ScenarioResult& lane, const ScenarioResult& scalar) {
  if (lane.diverged != scalar.diverged) return "diverged";
  if (lane.samples != scalar.samples)
    return "samples " + std::to_string(lane.samples) + " vs " + std::to_string(scalar.samples);
  if (lane.seed != scalar.seed) return "seed";
  // kMetricFields: every metric, so a field added to ScenarioMetrics is compared too.
  for (const auto& [name, member] : kMetricFields) {
    const double a = lane.metrics.*member, b = scalar.metrics.*member;
    if (!BitIdentical(a, b))
      return std::string(name) + " " + std::to_string(a) + " vs " + std::to_string(b);
  }
  return "";
}

}  // namespace piezotune::testing_support
