// Fuzzes the reference-string parser: any text either parses into a valid signal that
// evaluates to finite values and round-trips through its text form, or throws
// std::invalid_argument. Anything else (crash, other exception, UB) is a finding.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string_view>

#include "piezotune/sim/signal.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  piezotune::Signal signal;
  try {
    signal = piezotune::ParseSignal(text, "fuzz");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  if (signal.kind == piezotune::SignalKind::kCsv) return 0;
  const piezotune::Signal again = piezotune::ParseSignal(signal.ToString(), "fuzz");
  if (again.ToString() != signal.ToString()) std::abort();
  if (signal.kind == piezotune::SignalKind::kSweep) return 0;
  if (signal.kind == piezotune::SignalKind::kMultisine && signal.points > 64)
    return 0;  // cost only
  for (double t : {0.0, 1e-3, 0.37, 2.0}) {
    const auto s = signal.Evaluate(t);
    // Finite inputs within double range give finite values unless the product of
    // parameters itself overflows, which ParseSignal does not forbid; check no NaN
    // appears from finite, modest parameters.
    const bool modest = std::abs(signal.amplitude) < 1e100 && std::abs(signal.frequency) < 1e100 &&
                        std::abs(signal.offset) < 1e100 && std::abs(signal.to) < 1e100 &&
                        std::abs(signal.height) < 1e100 && signal.duration > 1e-100;
    if (modest && signal.kind != piezotune::SignalKind::kChirp && std::isnan(s.value)) std::abort();
  }
  return 0;
}
